//! `datagrace diff`: what changed between two releases. The tables and users by their
//! manifests, with the version bump that requires ([`release_reader::diff`]); then the
//! content: rows added, removed and changed per table, matched on each table's key
//! (`schema::tables::key`); label flips per user; and the drift of the angle statistics,
//! Θ_union and kappa.

use crate::labels::{LabelBook, Union};
use crate::release_schema::ReleaseSchema;
use crate::ResearchError;
use arrow_array::{Array, BooleanArray, Float64Array, RecordBatch, StringArray};
use release_reader::diff::{required_bump, ReleaseDiff};
use release_reader::info::grid_points;
use release_reader::read::Release;
use release_reader::scan::{all_batches, cell_text, column, encode_cell, nullable_column};
use schema::agreement::Scope;
use schema::tables::{KAPPA, SCOPE};
use schema::version::Bump;
use schema::Table;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::fmt;
use std::path::Path;

/// Everything `datagrace diff` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Diff {
    pub content: ContentDiff,
    /// By the manifests: tables, schemas, users, sources.
    pub diff: ReleaseDiff,
    pub required_bump: Option<Bump>,
}

/// The difference from `old` to `new`, by their manifests and by their rows.
pub fn diff(old: &Release, new: &Release) -> Result<Diff, ResearchError> {
    let tables = release_reader::diff::diff(&old.facts()?, &new.facts()?);
    Ok(Diff {
        content: compare(old, new)?,
        required_bump: required_bump(&tables),
        diff: tables,
    })
}

impl fmt::Display for Diff {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let bump = self
            .required_bump
            .map_or("none".to_string(), |b| b.to_string());
        writeln!(f, "{}", self.diff.to_string().trim_end())?;
        write!(
            f,
            "required bump: {bump}\n\n{}",
            self.content.to_string().trim_end()
        )
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct ContentDiff {
    pub tables: Vec<RowChanges>,
    /// Per user in both releases: points of Θ_union whose label differs. Empty when the
    /// grids differ (grid ids then name other joint angles).
    pub label_flips: Vec<LabelFlips>,
    pub grid_comparable: bool,
    pub drift: Vec<Drift>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RowChanges {
    pub table: String,
    pub added: u64,
    pub removed: u64,
    pub changed: u64,
    /// The keys of the first rows added, removed or changed (up to ten), as
    /// `column=value` pairs: which scores, which users.
    pub examples: Vec<String>,
}

/// How many changed keys a diff names per table.
const EXAMPLES: usize = 10;

#[derive(Debug, Clone, Serialize)]
pub struct LabelFlips {
    pub user_id: String,
    pub points: u64,
    pub flips: u64,
}

/// A statistic in the old and the new release.
#[derive(Debug, Clone, Serialize)]
pub struct Drift {
    pub statistic: String,
    pub old: Option<f64>,
    pub new: Option<f64>,
}

/// Compares the tables both releases have with the same schema.
pub fn compare(old: &Release, new: &Release) -> Result<ContentDiff, ResearchError> {
    let mut tables = Vec::new();
    for table in Table::ALL {
        let file = table.file_name();
        let entry = |r: &Release| r.manifest.files.iter().find(|f| f.path == file).cloned();
        let (Some(a), Some(b)) = (entry(old), entry(new)) else {
            continue;
        };
        if a.schema_fingerprint != b.schema_fingerprint || table == Table::Labels {
            continue;
        }
        let changes = if a.sha256 == b.sha256 {
            RowChanges {
                table: table.to_string(),
                added: 0,
                removed: 0,
                changed: 0,
                examples: vec![],
            }
        } else {
            row_changes(old, new, table)?
        };
        tables.push(changes);
    }
    let grid_comparable = same_file(old, new, Table::Grid);
    let label_flips = if grid_comparable {
        label_flips(old, new)?
    } else {
        vec![]
    };
    Ok(ContentDiff {
        tables,
        label_flips,
        grid_comparable,
        drift: drift(old, new)?,
    })
}

fn same_file(old: &Release, new: &Release, table: Table) -> bool {
    let file = table.file_name();
    let sha = |r: &Release| {
        r.manifest
            .files
            .iter()
            .find(|f| f.path == file)
            .map(|f| f.sha256.clone())
    };
    sha(old).is_some() && sha(old) == sha(new)
}

fn row_changes(old: &Release, new: &Release, table: Table) -> Result<RowChanges, ResearchError> {
    let (old_path, new_path) = (old.checked_path(table)?, new.checked_path(table)?);
    let (a, b) = (digests(&old_path, table)?, digests(&new_path, table)?);
    // Built in key order, so it stays sorted for the binary searches of `examples_of`.
    let mut touched: Vec<(u128, Status)> = Vec::new();
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let (x, y) = (a.get(i), b.get(j));
        match (x, y) {
            (Some(x), Some(y)) if x.key == y.key => {
                if x.values != y.values {
                    touched.push((x.key, Status::Changed));
                }
                (i, j) = (i + 1, j + 1);
            }
            (Some(x), Some(y)) if x.key < y.key => {
                touched.push((x.key, Status::Removed));
                i += 1;
            }
            (Some(x), None) => {
                touched.push((x.key, Status::Removed));
                i += 1;
            }
            (_, Some(y)) => {
                touched.push((y.key, Status::Added));
                j += 1;
            }
            (None, None) => unreachable!("the loop runs while either side has rows"),
        }
    }
    let count = |status: Status| touched.iter().filter(|(_, s)| *s == status).count() as u64;
    let mut examples = examples_of(
        &new_path,
        table,
        &touched,
        &[Status::Added, Status::Changed],
    )?;
    if examples.len() < EXAMPLES {
        examples.extend(examples_of(&old_path, table, &touched, &[Status::Removed])?);
    }
    examples.truncate(EXAMPLES);
    Ok(RowChanges {
        table: table.to_string(),
        added: count(Status::Added),
        removed: count(Status::Removed),
        changed: count(Status::Changed),
        examples,
    })
}

/// What happened to a key between two releases.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    Added,
    Removed,
    Changed,
}

impl Status {
    fn name(self) -> &'static str {
        match self {
            Status::Added => "added",
            Status::Removed => "removed",
            Status::Changed => "changed",
        }
    }
}

/// A row as digests of its key cells and of its other cells: two rows match when their
/// keys' digests do, and differ when their values' digests do (128-bit truncated SHA-256,
/// so a collision among a release's rows is out of reach).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct RowDigest {
    key: u128,
    values: u128,
}

fn digest(bytes: &[u8]) -> u128 {
    let hash = Sha256::digest(bytes);
    u128::from_le_bytes(hash[..16].try_into().expect("SHA-256 has 32 bytes"))
}

/// The rows of a table as digests, visited in file order with each row's key columns.
fn each_row(
    path: &Path,
    table: Table,
    mut visit: impl FnMut(RowDigest, &RecordBatch, &[usize], usize) -> Result<bool, ResearchError>,
) -> Result<(), ResearchError> {
    let (mut key, mut values) = (Vec::new(), Vec::new());
    for batch in all_batches(path)? {
        let batch = batch?;
        let keys: Vec<usize> = table
            .key()
            .iter()
            .map(|k| {
                batch
                    .schema()
                    .index_of(k)
                    .map_err(|_| ResearchError::refused(path, format!("no key column `{k}`")))
            })
            .collect::<Result<_, _>>()?;
        for row in 0..batch.num_rows() {
            key.clear();
            values.clear();
            for (c, array) in batch.columns().iter().enumerate() {
                let out = if keys.contains(&c) {
                    &mut key
                } else {
                    &mut values
                };
                encode_cell(array, row, out).ok_or_else(|| {
                    let name = batch.schema().field(c).name().clone();
                    ResearchError::refused(
                        path,
                        format!("column `{name}` has a type no release table has"),
                    )
                })?;
            }
            let d = RowDigest {
                key: digest(&key),
                values: digest(&values),
            };
            if !visit(d, &batch, &keys, row)? {
                return Ok(());
            }
        }
    }
    Ok(())
}

/// Every row's digests, sorted by key; refuses a table whose key repeats.
fn digests(path: &Path, table: Table) -> Result<Vec<RowDigest>, ResearchError> {
    let mut rows = Vec::new();
    each_row(path, table, |d, _, _, _| {
        rows.push(d);
        Ok(true)
    })?;
    rows.sort_unstable();
    if let Some(w) = rows.windows(2).find(|w| w[0].key == w[1].key) {
        let mut named = String::new();
        each_row(path, table, |d, batch, keys, row| {
            if d.key == w[0].key {
                named = describe_key(batch, keys, row);
            }
            Ok(named.is_empty())
        })?;
        return Err(ResearchError::refused(
            path,
            format!(
                "two rows have the key {named}: a table's key ({}) is unique",
                table.key().join(", ")
            ),
        ));
    }
    Ok(rows)
}

/// `status key=value, …` for the first rows of the file whose status is one of `wanted`.
fn examples_of(
    path: &Path,
    table: Table,
    touched: &[(u128, Status)],
    wanted: &[Status],
) -> Result<Vec<String>, ResearchError> {
    let mut out = Vec::new();
    if !touched.iter().any(|(_, s)| wanted.contains(s)) {
        return Ok(out);
    }
    each_row(path, table, |d, batch, keys, row| {
        let found = touched.binary_search_by_key(&d.key, |(k, _)| *k);
        if let Some((_, status)) = found
            .ok()
            .map(|i| touched[i])
            .filter(|(_, s)| wanted.contains(s))
        {
            out.push(format!(
                "{} {}",
                status.name(),
                describe_key(batch, keys, row)
            ));
        }
        Ok(out.len() < EXAMPLES)
    })?;
    Ok(out)
}

fn describe_key(batch: &RecordBatch, keys: &[usize], row: usize) -> String {
    let schema = batch.schema();
    keys.iter()
        .map(|c| {
            format!(
                "{}={}",
                schema.field(*c).name(),
                cell_text(batch.column(*c), row)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Label flips per user in both releases, from the releases' label bitsets; only called
/// when both have the same grid, so Θ_union positions name the same points.
fn label_flips(old: &Release, new: &Release) -> Result<Vec<LabelFlips>, ResearchError> {
    let union = Union::read(old)?;
    let (a, b) = (LabelBook::read(old, &union)?, LabelBook::read(new, &union)?);
    let mut flips: Vec<LabelFlips> = a
        .users
        .iter()
        .enumerate()
        .filter_map(|(i, user)| {
            let j = b.user(user)?;
            let (x, y) = (&a.truth[i], &b.truth[j]);
            Some(LabelFlips {
                user_id: user.clone(),
                points: x.len() as u64,
                flips: x.count() + y.count() - 2 * x.count_and(y),
            })
        })
        .collect();
    flips.sort_by(|p, q| p.user_id.cmp(&q.user_id));
    Ok(flips)
}

/// Mean and standard deviation of every angle over usable frames, Θ_union size, kappa.
fn statistics(r: &Release) -> Result<Vec<(String, Option<f64>)>, ResearchError> {
    let dofs = ReleaseSchema::read(r)?.dofs;
    let mut moments = vec![Moments::default(); dofs.len()];
    let mut columns = vec!["usable"];
    columns.extend(dofs.iter().map(String::as_str));
    let (path, batches) = r.checked_batches(Table::Frames, &columns)?;
    for batch in batches {
        let batch = batch?;
        let usable = column::<BooleanArray>(&path, &batch, "usable")?;
        for (d, name) in dofs.iter().enumerate() {
            let angles = nullable_column::<Float64Array>(&path, &batch, name)?;
            for k in (0..batch.num_rows()).filter(|k| usable.value(*k) && angles.is_valid(*k)) {
                moments[d].add(angles.value(k));
            }
        }
    }
    let mut out = Vec::new();
    for (name, m) in dofs.iter().zip(&moments) {
        out.push((format!("mean {name}"), m.mean()));
        out.push((format!("sd {name}"), m.sample_sd()));
    }
    let (_, union) = grid_points(r)?;
    out.push(("Θ_union points".into(), Some(union as f64)));
    out.push(("kappa, all items".into(), overall_kappa(r)?));
    Ok(out)
}

/// Running mean and sum of squared deviations (Welford), so the moments of millions of
/// angles keep their digits.
#[derive(Debug, Clone, Default)]
struct Moments {
    n: u64,
    mean: f64,
    m2: f64,
}

impl Moments {
    fn add(&mut self, x: f64) {
        self.n += 1;
        let delta = x - self.mean;
        self.mean += delta / self.n as f64;
        self.m2 += delta * (x - self.mean);
    }

    fn mean(&self) -> Option<f64> {
        (self.n > 0).then_some(self.mean)
    }

    fn sample_sd(&self) -> Option<f64> {
        (self.n > 1).then(|| (self.m2 / (self.n - 1) as f64).sqrt())
    }
}

fn overall_kappa(r: &Release) -> Result<Option<f64>, ResearchError> {
    let (path, batches) = r.checked_batches(Table::Agreement, &[SCOPE, KAPPA])?;
    for batch in batches {
        let batch = batch?;
        let scope = column::<StringArray>(&path, &batch, SCOPE)?;
        let kappa = nullable_column::<Float64Array>(&path, &batch, KAPPA)?;
        if let Some(k) = (0..batch.num_rows()).find(|k| scope.value(*k) == Scope::Overall.kind()) {
            return Ok(kappa.is_valid(k).then(|| kappa.value(k)));
        }
    }
    Ok(None)
}

fn drift(old: &Release, new: &Release) -> Result<Vec<Drift>, ResearchError> {
    let (a, b) = (statistics(old)?, statistics(new)?);
    let mut out: Vec<Drift> = a
        .iter()
        .map(|(name, v)| Drift {
            statistic: name.clone(),
            old: *v,
            new: b.iter().find(|(n, _)| n == name).and_then(|(_, v)| *v),
        })
        .collect();
    out.extend(
        b.iter()
            .filter(|(n, _)| !a.iter().any(|(m, _)| m == n))
            .map(|(name, v)| Drift {
                statistic: name.clone(),
                old: None,
                new: *v,
            }),
    );
    Ok(out)
}

impl fmt::Display for ContentDiff {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "| table | added | removed | changed |")?;
        writeln!(f, "|---|---|---|---|")?;
        for t in &self.tables {
            writeln!(
                f,
                "| {} | {} | {} | {} |",
                t.table, t.added, t.removed, t.changed
            )?;
        }
        for t in self.tables.iter().filter(|t| !t.examples.is_empty()) {
            writeln!(f, "{}: {}", t.table, t.examples.join("; "))?;
        }
        if self.grid_comparable {
            let flipped: Vec<String> = self
                .label_flips
                .iter()
                .filter(|l| l.flips > 0)
                .map(|l| format!("{} {}/{}", l.user_id, l.flips, l.points))
                .collect();
            if flipped.is_empty() {
                writeln!(f, "label flips: none")?;
            } else {
                writeln!(f, "label flips: {}", flipped.join(", "))?;
            }
        } else {
            writeln!(f, "label flips: not comparable, the Θ_bound grid differs")?;
        }
        writeln!(f, "| statistic | old | new |")?;
        writeln!(f, "|---|---|---|")?;
        let show = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.4}"));
        for d in &self.drift {
            writeln!(f, "| {} | {} | {} |", d.statistic, show(d.old), show(d.new))?;
        }
        Ok(())
    }
}
