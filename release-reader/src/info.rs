//! `datagrace info`: what a release holds, at a glance — version, tables with rows and
//! sizes, users by condition, frames, QC and kappa headlines, Θ_union, split schemes.

use crate::read::Release;
use crate::scan::{cell_at, column, nullable_column, numbered};
use crate::splits::Scheme;
use crate::ReaderError;
use arrow_array::{Array, BooleanArray, Float64Array, StringArray, UInt32Array, UInt64Array};
use schema::agreement::{Scope, Severity};
use schema::tables::{
    BAND, CONDITION_ID, FOLD, FRAMES, IN_UNION, KAPPA, PAIRED_RATINGS, PARTICIPANT_ID, SCHEME,
    SCOPE, SCOPE_ID, SEED, SEVERITY, USABLE_FRAMES,
};
use schema::Table;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::Path;

#[derive(Debug, Clone, Serialize)]
pub struct ReleaseInfo {
    pub dataset_id: String,
    pub version: String,
    pub tool_version: String,
    /// SHA-256 of manifest.json: what `verify --expect-manifest` pins.
    pub manifest_sha256: String,
    /// The study says its data was generated, not recorded.
    pub synthetic: bool,
    pub tables: Vec<TableInfo>,
    pub bytes: u64,
    pub users: u64,
    pub users_by_condition: BTreeMap<String, u64>,
    pub participants: u64,
    pub frames: u64,
    pub usable_frames: u64,
    /// QC findings by severity.
    pub qc: BTreeMap<Severity, u64>,
    pub kappa: Vec<KappaHeadline>,
    pub mesh_points: u64,
    pub union_points: u64,
    /// Folds per split scheme (seeds × folds for seeded schemes).
    pub splits: BTreeMap<Scheme, u64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct TableInfo {
    pub table: String,
    pub rows: u64,
    pub bytes: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct KappaHeadline {
    /// Overall or one instrument's.
    #[serde(serialize_with = "scope_label")]
    pub scope: Scope,
    pub kappa: Option<f64>,
    pub band: Option<String>,
    pub n: u64,
}

pub fn release_info(dir: &Path) -> Result<ReleaseInfo, ReaderError> {
    let release = Release::open(dir)?;
    let m = &release.manifest;
    let takes = TakeTotals::read(&release)?;
    let (mesh_points, union_points) = grid_points(&release)?;
    Ok(ReleaseInfo {
        dataset_id: m.dataset_id.clone(),
        version: m.version.clone(),
        tool_version: m.tool_version.clone(),
        manifest_sha256: release.identity.manifest_sha256.clone(),
        synthetic: m.synthetic,
        tables: m
            .files
            .iter()
            .filter_map(|f| {
                Some(TableInfo {
                    table: f.path.strip_suffix(".parquet")?.to_string(),
                    rows: f.rows?,
                    bytes: f.bytes,
                })
            })
            .collect(),
        bytes: m.files.iter().map(|f| f.bytes).sum(),
        users: takes.users,
        users_by_condition: takes.by_condition,
        participants: takes.participants.len() as u64,
        frames: takes.frames,
        usable_frames: takes.usable_frames,
        qc: qc_by_severity(&release)?,
        kappa: kappa_headlines(&release)?,
        mesh_points,
        union_points,
        splits: folds_by_scheme(&release)?,
    })
}

#[derive(Default)]
struct TakeTotals {
    users: u64,
    by_condition: BTreeMap<String, u64>,
    participants: BTreeSet<String>,
    frames: u64,
    usable_frames: u64,
}

impl TakeTotals {
    fn read(release: &Release) -> Result<TakeTotals, ReaderError> {
        let columns = [CONDITION_ID, PARTICIPANT_ID, FRAMES, USABLE_FRAMES];
        let mut t = TakeTotals::default();
        let (path, batches) = release.checked_batches(Table::Takes, &columns)?;
        for batch in batches {
            let batch = batch?;
            let conditions = column::<StringArray>(&path, &batch, CONDITION_ID)?;
            let participants = column::<StringArray>(&path, &batch, PARTICIPANT_ID)?;
            let frames = column::<UInt64Array>(&path, &batch, FRAMES)?;
            let usable = column::<UInt64Array>(&path, &batch, USABLE_FRAMES)?;
            for k in 0..batch.num_rows() {
                t.users += 1;
                *t.by_condition
                    .entry(conditions.value(k).to_string())
                    .or_default() += 1;
                t.participants.insert(participants.value(k).to_string());
                t.frames += frames.value(k);
                t.usable_frames += usable.value(k);
            }
        }
        Ok(t)
    }
}

fn qc_by_severity(release: &Release) -> Result<BTreeMap<Severity, u64>, ReaderError> {
    let mut out = BTreeMap::new();
    let (path, batches) = release.checked_batches(Table::MarkerQc, &[SEVERITY])?;
    for batch in numbered(batches) {
        let (first_row, batch) = batch?;
        let severities = column::<StringArray>(&path, &batch, SEVERITY)?;
        for (k, name) in severities.iter().enumerate() {
            let Some(name) = name else { continue };
            let severity = Severity::parse(name).ok_or_else(|| {
                let rule = format!("severity `{name}` is not a QC severity");
                ReaderError::invalid(&path, cell_at(first_row, k, SEVERITY), rule)
            })?;
            *out.entry(severity).or_default() += 1;
        }
    }
    Ok(out)
}

/// Points of the Θ_bound mesh and of Θ_union.
pub fn grid_points(release: &Release) -> Result<(u64, u64), ReaderError> {
    let (mut mesh, mut union) = (0, 0);
    let (path, batches) = release.checked_batches(Table::Grid, &[IN_UNION])?;
    for batch in batches {
        let batch = batch?;
        mesh += batch.num_rows() as u64;
        union += column::<BooleanArray>(&path, &batch, IN_UNION)?.true_count() as u64;
    }
    Ok((mesh, union))
}

/// Distinct (seed, fold) pairs per split scheme.
fn folds_by_scheme(release: &Release) -> Result<BTreeMap<Scheme, u64>, ReaderError> {
    let mut folds = BTreeSet::new();
    let (path, batches) = release.checked_batches(Table::Splits, &[SCHEME, SEED, FOLD])?;
    for batch in numbered(batches) {
        let (first_row, batch) = batch?;
        let schemes = column::<StringArray>(&path, &batch, SCHEME)?;
        let seeds = nullable_column::<UInt32Array>(&path, &batch, SEED)?;
        let fold = column::<UInt32Array>(&path, &batch, FOLD)?;
        for k in 0..batch.num_rows() {
            let name = schemes.value(k);
            let scheme = Scheme::parse(name).ok_or_else(|| {
                let rule = format!("scheme `{name}` is not a split scheme");
                ReaderError::invalid(&path, cell_at(first_row, k, SCHEME), rule)
            })?;
            let seed = seeds.is_valid(k).then(|| seeds.value(k));
            folds.insert((scheme, seed, fold.value(k)));
        }
    }
    let mut out = BTreeMap::new();
    for (scheme, _, _) in folds {
        *out.entry(scheme).or_default() += 1;
    }
    Ok(out)
}

/// The agreement rows a summary shows, in the table's order: over all items and per
/// instrument.
fn kappa_headlines(release: &Release) -> Result<Vec<KappaHeadline>, ReaderError> {
    let mut out = Vec::new();
    let columns = [SCOPE, SCOPE_ID, KAPPA, BAND, PAIRED_RATINGS];
    let (path, batches) = release.checked_batches(Table::Agreement, &columns)?;
    for batch in batches {
        let batch = batch?;
        let scope = column::<StringArray>(&path, &batch, SCOPE)?;
        let id = column::<StringArray>(&path, &batch, SCOPE_ID)?;
        let kappa = nullable_column::<Float64Array>(&path, &batch, KAPPA)?;
        let band = nullable_column::<StringArray>(&path, &batch, BAND)?;
        let n = column::<UInt64Array>(&path, &batch, PAIRED_RATINGS)?;
        for k in 0..batch.num_rows() {
            let scope = match Scope::parse(scope.value(k), id.value(k)) {
                Some(s @ (Scope::Overall | Scope::Instrument(_))) => s,
                _ => continue,
            };
            out.push(KappaHeadline {
                scope,
                kappa: kappa.is_valid(k).then(|| kappa.value(k)),
                band: band.is_valid(k).then(|| band.value(k).to_string()),
                n: n.value(k),
            });
        }
    }
    Ok(out)
}

/// A headline's scope as a summary names it: `all items`, or the instrument.
fn scope_label<S: serde::Serializer>(scope: &Scope, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(scope.label())
}

impl fmt::Display for ReleaseInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.synthetic {
            writeln!(
                f,
                "SYNTHETIC data: generated, not recorded; no person took part (datasheet.md)"
            )?;
        }
        writeln!(
            f,
            "{} {} (datagrace {}), {:.1} MB",
            self.dataset_id,
            self.version,
            self.tool_version,
            self.bytes as f64 / 1e6
        )?;
        writeln!(f, "manifest.json SHA-256 {}", self.manifest_sha256)?;
        let by: Vec<String> = self
            .users_by_condition
            .iter()
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        writeln!(
            f,
            "users: {} from {} participants ({}); frames {}, {} usable",
            self.users,
            self.participants,
            by.join(", "),
            self.frames,
            self.usable_frames
        )?;
        let qc: Vec<String> = self
            .qc
            .iter()
            .map(|(s, n)| format!("{n} {}s", s.name()))
            .collect();
        writeln!(
            f,
            "marker QC: {}",
            if qc.is_empty() {
                "no findings".into()
            } else {
                qc.join(", ")
            }
        )?;
        for k in &self.kappa {
            writeln!(
                f,
                "kappa {}: {} ({}), n {}",
                k.scope.label(),
                k.kappa.map_or("undefined".into(), |v| format!("{v:.3}")),
                k.band.as_deref().unwrap_or("-"),
                k.n
            )?;
        }
        writeln!(
            f,
            "Θ_union: {} of {} mesh points",
            self.union_points, self.mesh_points
        )?;
        let splits: Vec<String> = self
            .splits
            .iter()
            .map(|(s, n)| format!("{} {n}", s.name()))
            .collect();
        writeln!(f, "split folds: {}", splits.join(", "))?;
        writeln!(f, "| table | rows | MB |")?;
        writeln!(f, "|---|---|---|")?;
        for t in &self.tables {
            writeln!(
                f,
                "| {} | {} | {:.2} |",
                t.table,
                t.rows,
                t.bytes as f64 / 1e6
            )?;
        }
        Ok(())
    }
}
