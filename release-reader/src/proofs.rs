//! The checks `verify` runs on a release's content, beyond its bytes: the splits are free
//! of leakage against the release's own users, and croissant.json describes exactly the
//! files of the manifest with the same SHA-256.

use crate::problem::{Problem, ProblemKind};
use crate::scan::WholeTable;
use crate::splits::{leakage_problems, Assignment, Scheme};
use schema::manifest::Manifest;
use schema::tables::{CONDITION_ID, FOLD, PARTICIPANT_ID, SCHEME, SEED, USER_ID};
use schema::{ConditionId, ParticipantId, UserId};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

const TAKES: &str = "takes.parquet";
const SPLITS: &str = "splits.parquet";
const SESSIONS: &str = "sessions.parquet";

/// A table the splits proof reads, named as the release names it.
struct ProofTable {
    name: &'static str,
    table: WholeTable,
}

impl ProofTable {
    fn read(dir: &Path, name: &'static str) -> Result<ProofTable, Problem> {
        let table = WholeTable::read(&dir.join(name)).map_err(|e| leak(name, e.rule()))?;
        Ok(ProofTable { name, table })
    }

    fn text(&self, column: &str) -> Result<Vec<String>, Problem> {
        self.table
            .strings(column)
            .map_err(|e| leak(self.name, e.rule()))
    }

    fn number(&self, column: &str) -> Result<Vec<Option<u32>>, Problem> {
        self.table
            .u32s(column)
            .map_err(|e| leak(self.name, e.rule()))
    }

    fn has(&self, column: &str) -> bool {
        self.table.has(column)
    }

    /// Users as listed in the table's participant and condition columns, checked against
    /// its `user_id` column.
    fn users(&self) -> Result<Vec<UserId>, Problem> {
        let (ids, participants, conditions) = (
            self.text(USER_ID)?,
            self.text(PARTICIPANT_ID)?,
            self.text(CONDITION_ID)?,
        );
        let mut users = Vec::with_capacity(ids.len());
        for (row, ((id, p), c)) in ids.iter().zip(participants).zip(conditions).enumerate() {
            let user = UserId {
                participant: ParticipantId(p),
                condition: ConditionId(c),
            };
            if user.to_string() != *id {
                let message = format!(
                    "row {row}: user_id `{id}` does not match participant and condition `{user}`"
                );
                return Err(leak(self.name, message));
            }
            users.push(user);
        }
        Ok(users)
    }
}

fn leak(table: &str, message: impl Into<String>) -> Problem {
    Problem::new(table, ProblemKind::Leakage, message)
}

/// Users whose takes have the same SHA-256 in `takes.parquet` and whose sessions do not
/// declare the duplicate: one recording under two users leaks whatever the splits say.
fn shared_digests(takes: &ProofTable, dir: &Path) -> Result<Vec<Problem>, Problem> {
    let (users, digests) = (takes.text(USER_ID)?, takes.text("sha256")?);
    let declared = declared_duplicates(dir)?;
    let mut first: BTreeMap<&str, &str> = BTreeMap::new();
    let mut problems = Vec::new();
    for (user, digest) in users.iter().zip(&digests) {
        let Some(other) = first.insert(digest, user) else {
            continue;
        };
        let pair = |a: &str, b: &str| declared.contains(&(a.to_string(), b.to_string()));
        if !pair(user, other) && !pair(other, user) {
            let message = format!(
                "users {other} and {user} share the take with SHA-256 {digest}: one recording \
                 under two users leaks between train and test"
            );
            problems.push(leak(TAKES, message));
        }
    }
    Ok(problems)
}

/// (user, the user whose take it duplicates) as sessions.parquet declares them; none in a
/// release from before the `duplicate_of` column.
fn declared_duplicates(dir: &Path) -> Result<BTreeSet<(String, String)>, Problem> {
    let sessions = ProofTable::read(dir, SESSIONS)?;
    if !sessions.has("duplicate_of") {
        return Ok(BTreeSet::new());
    }
    let (users, of) = (sessions.text(USER_ID)?, sessions.text("duplicate_of")?);
    Ok(users
        .into_iter()
        .zip(of)
        .filter(|(_, of)| !of.is_empty())
        .collect())
}

/// Leakage problems of `splits.parquet` against the users of `takes.parquet`, and takes
/// shared between users.
pub fn split_problems(dir: &Path) -> Vec<Problem> {
    let run = || -> Result<Vec<Problem>, Problem> {
        let takes = ProofTable::read(dir, TAKES)?;
        let splits = ProofTable::read(dir, SPLITS)?;
        let (users, split_users) = (takes.users()?, splits.users()?);
        let schemes = splits.text(SCHEME)?;
        let (seeds, folds) = (splits.number(SEED)?, splits.number(FOLD)?);
        let mut rows = Vec::with_capacity(schemes.len());
        let mut problems = Vec::new();
        for (k, user) in split_users.into_iter().enumerate() {
            let (Some(scheme), Some(fold)) = (Scheme::parse(&schemes[k]), folds[k]) else {
                let message = format!("row {k}: unknown scheme `{}`, or no fold", schemes[k]);
                problems.push(leak(SPLITS, message));
                continue;
            };
            rows.push(Assignment {
                scheme,
                seed: seeds[k],
                fold,
                user,
            });
        }
        let leaks = leakage_problems(&users, &rows);
        problems.extend(leaks.into_iter().map(|p| leak(SPLITS, p)));
        problems.extend(shared_digests(&takes, dir)?);
        Ok(problems)
    };
    run().unwrap_or_else(|problem| vec![problem])
}

/// How croissant.json disagrees with the manifest.
pub fn croissant_problems(dir: &Path, manifest: &Manifest, croissant: &str) -> Vec<Problem> {
    let bytes = manifest
        .files
        .iter()
        .find(|f| f.path == croissant)
        .map_or(0, |f| f.bytes);
    let problem = |message: String| Problem::new(croissant, ProblemKind::Croissant, message);
    let text = match crate::files::read_text(dir, croissant, bytes) {
        Ok(t) => t,
        Err(e) => return vec![problem(e.rule())],
    };
    let doc: serde_json::Value = match serde_json::from_str(&text) {
        Ok(v) => v,
        Err(e) => return vec![problem(format!("line {}: not JSON: {e}", e.line()))],
    };
    let mut problems = Vec::new();
    let objects = doc["distribution"].as_array().cloned().unwrap_or_default();
    for o in &objects {
        let url = o["contentUrl"].as_str().unwrap_or("");
        match manifest.files.iter().find(|f| f.path == url) {
            None => problems.push(problem(format!(
                "distribution `{url}` is not a file of the manifest"
            ))),
            Some(f) if o["sha256"].as_str() != Some(f.sha256.as_str()) => problems.push(problem(
                format!("sha256 of `{url}` differs from the manifest's"),
            )),
            Some(_) => {}
        }
    }
    for f in manifest.files.iter().filter(|f| f.rows.is_some()) {
        if !objects
            .iter()
            .any(|o| o["contentUrl"].as_str() == Some(f.path.as_str()))
        {
            problems.push(problem(format!(
                "table `{}` has no FileObject in the distribution",
                f.path
            )));
        }
    }
    problems
}
