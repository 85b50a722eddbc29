//! The checks `verify` runs on a release's content, beyond its bytes: the splits are free
//! of leakage against the release's own users, and croissant.json describes exactly the
//! files of the manifest with the same SHA-256.

use crate::read::{read_table, string_column, u32_column};
use crate::splits::{leakage_problems, Assignment, Role, Scheme};
use arrow_array::RecordBatch;
use schema::manifest::Manifest;
use schema::{ConditionId, ParticipantId, UserId};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Users as listed in a table's participant and condition columns, checked against its
/// `user_id` column.
fn users_of(batches: &[RecordBatch], table: &str) -> Result<Vec<UserId>, String> {
    let column = |name| string_column(batches, name).map_err(|e| format!("{table}: {e}"));
    let (ids, participants, conditions) = (
        column("user_id")?,
        column("participant_id")?,
        column("condition_id")?,
    );
    let mut users = Vec::with_capacity(ids.len());
    for (row, ((id, p), c)) in ids.iter().zip(participants).zip(conditions).enumerate() {
        let user = UserId {
            participant: ParticipantId(p),
            condition: ConditionId(c),
        };
        if user.to_string() != *id {
            return Err(format!(
                "{table}: row {row}: user_id `{id}` does not match participant and condition \
                 `{user}`"
            ));
        }
        users.push(user);
    }
    Ok(users)
}

/// Users whose takes have the same SHA-256 in `takes.parquet` and whose sessions do not
/// declare the duplicate: one recording under two users leaks whatever the splits say.
fn shared_digests(takes: &[RecordBatch], dir: &Path) -> Result<Vec<String>, String> {
    let column = |name| string_column(takes, name).map_err(|e| format!("takes.parquet: {e}"));
    let (users, digests) = (column("user_id")?, column("sha256")?);
    let declared = declared_duplicates(dir)?;
    let mut first: BTreeMap<&str, &str> = BTreeMap::new();
    let mut problems = Vec::new();
    for (user, digest) in users.iter().zip(&digests) {
        let Some(other) = first.insert(digest, user) else {
            continue;
        };
        let pair = |a: &str, b: &str| declared.contains(&(a.to_string(), b.to_string()));
        if !pair(user, other) && !pair(other, user) {
            problems.push(format!(
                "takes.parquet: users {other} and {user} share the take with SHA-256 {digest}: \
                 one recording under two users leaks between train and test"
            ));
        }
    }
    Ok(problems)
}

/// (user, the user whose take it duplicates) as sessions.parquet declares them; none in a
/// release from before the `duplicate_of` column.
fn declared_duplicates(dir: &Path) -> Result<BTreeSet<(String, String)>, String> {
    let batches = read_table(&dir.join("sessions.parquet")).map_err(|e| e.to_string())?;
    if batches
        .first()
        .and_then(|b| b.column_by_name("duplicate_of"))
        .is_none()
    {
        return Ok(BTreeSet::new());
    }
    let column = |name| string_column(&batches, name).map_err(|e| format!("sessions.parquet: {e}"));
    let (users, of) = (column("user_id")?, column("duplicate_of")?);
    Ok(users
        .into_iter()
        .zip(of)
        .filter(|(_, of)| !of.is_empty())
        .collect())
}

/// Leakage problems of `splits.parquet` against the users of `takes.parquet`, and takes
/// shared between users.
pub fn split_problems(dir: &Path) -> Vec<String> {
    let run = || -> Result<Vec<String>, String> {
        let read = |table: &str| read_table(&dir.join(table)).map_err(|e| e.to_string());
        let (takes, batches) = (read("takes.parquet")?, read("splits.parquet")?);
        let users = users_of(&takes, "takes.parquet")?;
        let split_users = users_of(&batches, "splits.parquet")?;
        let text = |name| string_column(&batches, name).map_err(|e| format!("splits.parquet: {e}"));
        let number = |name| u32_column(&batches, name).map_err(|e| format!("splits.parquet: {e}"));
        let (schemes, roles, seeds, folds) = (
            text("scheme")?,
            text("role")?,
            number("seed")?,
            number("fold")?,
        );
        let mut rows = Vec::with_capacity(schemes.len());
        let mut problems = Vec::new();
        for (k, user) in split_users.into_iter().enumerate() {
            let (Some(scheme), Some(role), Some(fold)) =
                (Scheme::parse(&schemes[k]), Role::parse(&roles[k]), folds[k])
            else {
                problems.push(format!(
                    "splits.parquet: row {k}: unknown scheme `{}` or role `{}`, or no fold",
                    schemes[k], roles[k]
                ));
                continue;
            };
            rows.push(Assignment {
                scheme,
                seed: seeds[k],
                fold,
                user,
                role,
            });
        }
        problems.extend(
            leakage_problems(&users, &rows)
                .into_iter()
                .map(|p| format!("splits.parquet: {p}")),
        );
        problems.extend(shared_digests(&takes, dir)?);
        Ok(problems)
    };
    run().unwrap_or_else(|e| vec![e])
}

/// How croissant.json disagrees with the manifest.
pub fn croissant_problems(dir: &Path, manifest: &Manifest, croissant: &str) -> Vec<String> {
    let bytes = manifest
        .files
        .iter()
        .find(|f| f.path == croissant)
        .map_or(0, |f| f.bytes);
    let text = match crate::files::read_text(dir, croissant, bytes) {
        Ok(t) => t,
        Err(e) => return vec![format!("{croissant}: {}", e.rule())],
    };
    let doc: serde_json::Value = match serde_json::from_str(&text) {
        Ok(v) => v,
        Err(e) => return vec![format!("{croissant}: line {}: not JSON: {e}", e.line())],
    };
    let mut problems = Vec::new();
    let objects = doc["distribution"].as_array().cloned().unwrap_or_default();
    for o in &objects {
        let url = o["contentUrl"].as_str().unwrap_or("");
        match manifest.files.iter().find(|f| f.path == url) {
            None => problems.push(format!(
                "{croissant}: distribution `{url}` is not a file of the manifest"
            )),
            Some(f) if o["sha256"].as_str() != Some(f.sha256.as_str()) => problems.push(format!(
                "{croissant}: sha256 of `{url}` differs from the manifest's"
            )),
            Some(_) => {}
        }
    }
    for f in manifest.files.iter().filter(|f| f.rows.is_some()) {
        if !objects
            .iter()
            .any(|o| o["contentUrl"].as_str() == Some(f.path.as_str()))
        {
            problems.push(format!(
                "{croissant}: table `{}` has no FileObject in the distribution",
                f.path
            ));
        }
    }
    problems
}
