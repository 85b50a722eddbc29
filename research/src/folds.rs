//! The folds of a split scheme, read from splits.parquet: each fold's train and test users.

use crate::ToolsError;
use datasets::splits::{Role, Scheme};
use release_reader::read::{read_table, string_column, u32_column, Release};
use schema::Table;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fold {
    pub seed: Option<u32>,
    pub fold: u32,
    /// Users with their condition, in splits order.
    pub train: Vec<FoldUser>,
    pub test: Vec<FoldUser>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FoldUser {
    pub user_id: String,
    pub participant_id: String,
    pub condition_id: String,
}

impl Fold {
    pub fn users(&self, role: Role) -> &[FoldUser] {
        match role {
            Role::Train => &self.train,
            Role::Test => &self.test,
        }
    }
}

/// Every fold of `scheme` (of one seed, or all seeds when `None`), in splits order.
pub fn scheme_folds(
    release: &Release,
    scheme: Scheme,
    seed: Option<u32>,
) -> Result<Vec<Fold>, ToolsError> {
    let path = release.checked_path(Table::Splits)?;
    let batches = read_table(&path)?;
    let bad = |m: String| ToolsError::refused(&path, m);
    let schemes = string_column(&batches, "scheme").map_err(bad)?;
    let seeds = u32_column(&batches, "seed").map_err(bad)?;
    let numbers = u32_column(&batches, "fold").map_err(bad)?;
    let users = string_column(&batches, "user_id").map_err(bad)?;
    let participants = string_column(&batches, "participant_id").map_err(bad)?;
    let conditions = string_column(&batches, "condition_id").map_err(bad)?;
    let roles = string_column(&batches, "role").map_err(bad)?;
    let mut folds: Vec<Fold> = Vec::new();
    for k in 0..schemes.len() {
        if schemes[k] != scheme.name() || seed.is_some_and(|s| seeds[k] != Some(s)) {
            continue;
        }
        let Some(fold) = numbers[k] else {
            return Err(bad(format!("row {}: the fold is null", k + 1)));
        };
        let Some(role) = Role::parse(&roles[k]) else {
            return Err(bad(format!(
                "row {}: role `{}` is not train or test",
                k + 1,
                roles[k]
            )));
        };
        let at = match folds
            .iter()
            .position(|f| f.seed == seeds[k] && f.fold == fold)
        {
            Some(at) => at,
            None => {
                folds.push(Fold {
                    seed: seeds[k],
                    fold,
                    train: vec![],
                    test: vec![],
                });
                folds.len() - 1
            }
        };
        let user = FoldUser {
            user_id: users[k].clone(),
            participant_id: participants[k].clone(),
            condition_id: conditions[k].clone(),
        };
        match role {
            Role::Train => folds[at].train.push(user),
            Role::Test => folds[at].test.push(user),
        }
    }
    Ok(folds)
}
