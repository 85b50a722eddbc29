//! The folds of a split scheme, read from splits.parquet: each fold's train and test users.

use crate::ResearchError;
use release_reader::read::Release;
use release_reader::scan::WholeTable;
use release_reader::splits::{train_users, Role, Scheme};
use schema::error::Location;
use schema::tables::{CONDITION_ID, FOLD, PARTICIPANT_ID, SCHEME, SEED, USER_ID};
use schema::{ConditionId, ParticipantId, Table, UserId};
use std::collections::BTreeMap;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fold {
    pub seed: Option<u32>,
    pub fold: u32,
    /// Users, in release order.
    pub train: Vec<UserId>,
    pub test: Vec<UserId>,
}

impl Fold {
    pub fn users(&self, role: Role) -> &[UserId] {
        match role {
            Role::Train => &self.train,
            Role::Test => &self.test,
        }
    }
}

/// Every fold of `scheme` (of one seed, or all seeds when `None`), by seed and fold. The
/// release lists each fold's test users; its train users are the rest of the fold's pool
/// among takes.parquet's users, in release order.
pub fn scheme_folds(
    release: &Release,
    scheme: Scheme,
    seed: Option<u32>,
) -> Result<Vec<Fold>, ResearchError> {
    let users = release_users(release)?;
    let path = release.checked_path(Table::Splits)?;
    let splits = WholeTable::read(&path)?;
    let cell = |k: usize, column: &str| Location::cell(k as u64 + 1, column);
    let schemes = splits.strings(SCHEME)?;
    let (seeds, numbers) = (splits.u32s(SEED)?, splits.u32s(FOLD)?);
    let tested = splits.strings(USER_ID)?;
    let index: BTreeMap<String, usize> = users
        .iter()
        .enumerate()
        .map(|(k, u)| (u.to_string(), k))
        .collect();
    let mut folds: BTreeMap<(Option<u32>, u32), Vec<UserId>> = BTreeMap::new();
    for k in 0..schemes.len() {
        if schemes[k] != scheme.name() || seed.is_some_and(|s| seeds[k] != Some(s)) {
            continue;
        }
        let Some(fold) = numbers[k] else {
            let rule = "null: every split row names its fold";
            return Err(ResearchError::invalid(&path, cell(k, FOLD), rule));
        };
        let Some(&at) = index.get(&tested[k]) else {
            let rule = format!("user `{}` is not a user of takes.parquet", tested[k]);
            return Err(ResearchError::invalid(&path, cell(k, USER_ID), rule));
        };
        folds
            .entry((seeds[k], fold))
            .or_default()
            .push(users[at].clone());
    }
    Ok(folds
        .into_iter()
        .map(|((seed, fold), test)| Fold {
            seed,
            fold,
            train: train_users(scheme, &test, &users)
                .into_iter()
                .cloned()
                .collect(),
            test,
        })
        .collect())
}

/// takes.parquet's users, in release order.
fn release_users(release: &Release) -> Result<Vec<UserId>, ResearchError> {
    let takes = release.table(Table::Takes)?;
    let participants = takes.strings(PARTICIPANT_ID)?;
    let conditions = takes.strings(CONDITION_ID)?;
    Ok(participants
        .into_iter()
        .zip(conditions)
        .map(|(p, c)| UserId {
            participant: ParticipantId(p),
            condition: ConditionId(c),
        })
        .collect())
}
