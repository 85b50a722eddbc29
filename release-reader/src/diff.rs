//! What changed between two releases by their manifests — tables added, removed or with
//! another schema, tables whose bytes differ, users added or removed — and the
//! semantic-version bump that change requires: the table half of `datagrace diff` (the
//! rows are `research::diff`) and what `release --previous` checks a version against.

use crate::read::Facts;
use schema::version::Bump;
use serde::Serialize;
use std::fmt;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReleaseDiff {
    pub old_version: String,
    pub new_version: String,
    pub format_changed: bool,
    pub source_changed: bool,
    pub tables_added: Vec<String>,
    pub tables_removed: Vec<String>,
    /// Tables in both whose schema fingerprint differs.
    pub schema_changed: Vec<String>,
    /// Tables in both with the same schema whose bytes differ.
    pub data_changed: Vec<TableChange>,
    pub users_added: Vec<String>,
    pub users_removed: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableChange {
    pub table: String,
    pub old_rows: u64,
    pub new_rows: u64,
}

fn table_name(path: &str) -> String {
    path.trim_end_matches(".parquet").to_string()
}

pub fn diff(old: &Facts, new: &Facts) -> ReleaseDiff {
    let find = |facts: &Facts, path: &str| facts.tables.iter().find(|t| t.path == path).cloned();
    let mut d = ReleaseDiff {
        old_version: old.version.clone(),
        new_version: new.version.clone(),
        format_changed: old.format_version != new.format_version,
        source_changed: old.source_digest != new.source_digest,
        tables_added: vec![],
        tables_removed: vec![],
        schema_changed: vec![],
        data_changed: vec![],
        users_added: new.users.difference(&old.users).cloned().collect(),
        users_removed: old.users.difference(&new.users).cloned().collect(),
    };
    for o in &old.tables {
        let Some(n) = find(new, &o.path) else {
            d.tables_removed.push(table_name(&o.path));
            continue;
        };
        if o.schema_fingerprint != n.schema_fingerprint {
            d.schema_changed.push(table_name(&o.path));
        } else if o.sha256 != n.sha256 {
            d.data_changed.push(TableChange {
                table: table_name(&o.path),
                old_rows: o.rows.unwrap_or(0),
                new_rows: n.rows.unwrap_or(0),
            });
        }
    }
    d.tables_added = new
        .tables
        .iter()
        .filter(|n| find(old, &n.path).is_none())
        .map(|n| table_name(&n.path))
        .collect();
    d
}

/// The bump `diff` requires; `None` when nothing changed.
pub fn required_bump(diff: &ReleaseDiff) -> Option<Bump> {
    if diff.format_changed
        || !diff.tables_removed.is_empty()
        || !diff.schema_changed.is_empty()
        || !diff.users_removed.is_empty()
    {
        Some(Bump::Major)
    } else if !diff.tables_added.is_empty() || !diff.users_added.is_empty() {
        Some(Bump::Minor)
    } else if diff.is_empty() {
        None
    } else {
        Some(Bump::Patch)
    }
}

impl ReleaseDiff {
    pub fn is_empty(&self) -> bool {
        !self.format_changed
            && !self.source_changed
            && self.tables_added.is_empty()
            && self.tables_removed.is_empty()
            && self.schema_changed.is_empty()
            && self.data_changed.is_empty()
            && self.users_added.is_empty()
            && self.users_removed.is_empty()
    }
}

impl fmt::Display for ReleaseDiff {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} → {}", self.old_version, self.new_version)?;
        if self.is_empty() {
            return write!(f, "no change in the tables or their sources");
        }
        let list = |f: &mut fmt::Formatter<'_>, what: &str, items: &[String]| {
            if items.is_empty() {
                Ok(())
            } else {
                writeln!(f, "- {what}: {}", items.join(", "))
            }
        };
        if self.format_changed {
            writeln!(f, "- release format version changed")?;
        }
        list(f, "tables removed", &self.tables_removed)?;
        list(f, "tables with a new schema", &self.schema_changed)?;
        list(f, "tables added", &self.tables_added)?;
        list(f, "users removed", &self.users_removed)?;
        list(f, "users added", &self.users_added)?;
        for c in &self.data_changed {
            writeln!(
                f,
                "- {} changed: {} → {} rows",
                c.table, c.old_rows, c.new_rows
            )?;
        }
        if self.source_changed {
            writeln!(f, "- raw study files changed (source digest)")?;
        }
        Ok(())
    }
}
