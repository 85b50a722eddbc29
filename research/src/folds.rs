//! The folds of a split scheme, read from splits.parquet: each fold's train and test users.

use crate::ResearchError;
use datasets::splits::{Role, Scheme};
use release_reader::read::Release;
use release_reader::scan::WholeTable;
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
) -> Result<Vec<Fold>, ResearchError> {
    let path = release.checked_path(Table::Splits)?;
    let splits = WholeTable::read(&path)?;
    let bad = |m: String| ResearchError::refused(&path, m);
    let (schemes, roles) = (splits.strings("scheme")?, splits.strings("role")?);
    let (seeds, numbers) = (splits.u32s("seed")?, splits.u32s("fold")?);
    let users = splits.strings("user_id")?;
    let participants = splits.strings("participant_id")?;
    let conditions = splits.strings("condition_id")?;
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
