//! `datagrace export`: one fold of a release in the format a researcher's code reads. The
//! classification set is streamed batch by batch from the labels with arrow-rs, normalized
//! ([`normalized`]) or wide (`wide.rs`), and so are the frames
//! and scores views. Every file read is first checked against the manifest's SHA-256; the
//! output appears only when complete.

pub mod arrow;
pub mod bids;
mod format;
pub(crate) mod mcap;
pub mod normalized;
mod tally;
mod wide;

use arrow_array::StringArray;
pub use format::{Format, View};
use normalized::{write_normalized, ExportedUser};
use release_reader::read::Release;
use release_reader::scan::{batches, column};
use release_reader::splits::{Role, Scheme};
use release_views::folds::scheme_folds;
use release_views::ResearchError;
use schema::output::StagedDir;
use schema::tables::USER_ID;
use schema::Table;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use wide::{write_user_table, write_wide};

/// How the classification view is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// A directory of users.parquet, points.parquet and labels.parquet (see
    /// [`normalized`]): σ and θ once, not on every row.
    Normalized,
    /// One table, `user_id, role, grid_id, sigma_<item>…, θ…, label`.
    Wide,
}

impl Layout {
    pub const ALL: [Layout; 2] = [Layout::Normalized, Layout::Wide];

    pub fn name(self) -> &'static str {
        match self {
            Layout::Normalized => "normalized",
            Layout::Wide => "wide",
        }
    }
}

pub struct ExportRequest<'a> {
    pub release: &'a Path,
    pub scheme: Scheme,
    pub fold: u32,
    /// Required by schemes that draw at random (`benchmark`).
    pub seed: Option<u32>,
    /// Only this side of the fold; both when `None`.
    pub role: Option<Role>,
    pub view: View,
    /// The classification view's layout; the other views are one table.
    pub layout: Layout,
    pub format: Format,
    pub out: &'a Path,
    /// Replace an existing output.
    pub force: bool,
}

#[derive(Debug, Clone)]
pub struct ExportSummary {
    pub out: PathBuf,
    pub rows: u64,
    /// The fold's users that were exported, with their role.
    pub users: Vec<(String, Role)>,
}

/// An export checked and sized, not yet written.
pub struct ExportPlan<'a> {
    req: &'a ExportRequest<'a>,
    release: Release,
    users: Vec<ExportedUser>,
    /// Rows of the main table (labels, frames or scores) the export will hold.
    pub rows: u64,
    /// What the output will take on disk, roughly.
    pub estimated_bytes: u64,
}

/// Checks the request and the release, counts the rows and estimates the size; refuses
/// an export the disk has no room for.
pub fn plan<'a>(req: &'a ExportRequest<'a>) -> Result<ExportPlan<'a>, ResearchError> {
    check_request(req)?;
    let release = Release::open(req.release)?;
    for table in needed_tables(req) {
        release.checked_path(table)?;
    }
    let users = fold_users(&release, req)?;
    let pairs = roles(&users);
    let rows = count_rows(&release, main_table(req.view), &pairs)?;
    let estimated_bytes = rows.saturating_mul(bytes_per_row(req));
    let parent = schema::output::existing_parent(req.out)?;
    let free = fs4::available_space(parent).map_err(|e| ResearchError::io(parent, e))?;
    if estimated_bytes > free {
        return Err(ResearchError::refused(
            req.out,
            format!(
                "the export needs about {} and the disk has {} free; choose another \
                 --out, a narrower --role, or --layout normalized / --format parquet",
                human_bytes(estimated_bytes),
                human_bytes(free)
            ),
        ));
    }
    Ok(ExportPlan {
        req,
        release,
        users,
        rows,
        estimated_bytes,
    })
}

pub fn export(req: &ExportRequest) -> Result<ExportSummary, ResearchError> {
    plan(req)?.write()
}

impl ExportPlan<'_> {
    pub fn write(self) -> Result<ExportSummary, ResearchError> {
        let (req, release) = (self.req, &self.release);
        let pairs = roles(&self.users);
        if req.format == Format::Mcap {
            export_mcap(release, req, &pairs)?;
        } else if req.view == View::Classification && req.layout == Layout::Normalized {
            let staging = StagedDir::beside(req.out)?;
            write_normalized(
                release,
                &self.users,
                &provenance(req, release),
                staging.path(),
            )?;
            publish_dir(staging, req)?;
        } else if req.view == View::Classification {
            let provenance = provenance(req, release);
            write_wide(release, &self.users, &provenance, req.format, req.out)?;
        } else {
            let (table, provenance) = (main_table(req.view), provenance(req, release));
            write_user_table(
                release,
                table,
                &self.users,
                &provenance,
                req.format,
                req.out,
            )?;
        }
        Ok(ExportSummary {
            out: req.out.to_path_buf(),
            rows: self.rows,
            users: pairs,
        })
    }
}

/// Requests that no release could satisfy: usage errors.
fn check_request(req: &ExportRequest) -> Result<(), ResearchError> {
    if let Some(problem) = req.scheme.seed_problem(req.seed) {
        return Err(ResearchError::Usage(problem));
    }
    let out = req.out.display();
    let usage = |m: String| Err(ResearchError::Usage(m));
    match (req.format, req.view) {
        (Format::Mcap, View::Frames) => {}
        (Format::Mcap, view) => {
            return usage(format!(
                "--format mcap writes each user's frames (angles, arm, fROM decision); \
                 --view {} cannot be written as MCAP — use --view frames",
                view.name()
            ))
        }
        _ => {}
    }
    let writes_directory = req.format == Format::Mcap
        || (req.view == View::Classification && req.layout == Layout::Normalized);
    if req.view == View::Classification
        && req.layout == Layout::Normalized
        && req.format != Format::Parquet
    {
        return usage(format!(
            "--layout normalized is written as Parquet; use --format parquet, or --layout \
             wide for {}",
            req.format.name()
        ));
    }
    let extension = req
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let known = [
        "parquet", "csv", "arrow", "ipc", "feather", "jsonl", "ndjson", "mcap",
    ];
    if writes_directory {
        if let Some(e) = extension.as_deref().filter(|e| known.contains(e)) {
            return usage(format!(
                "--out {out}: this export writes a directory, and `.{e}` names a file; give a \
                 directory name (or --layout wide for one file)"
            ));
        }
    } else {
        let fits = match req.format {
            Format::Parquet => &["parquet"][..],
            Format::Csv => &["csv"],
            Format::Arrow => &["arrow", "ipc", "feather"],
            Format::Jsonl => &["jsonl", "ndjson"],
            Format::Mcap => &[],
        };
        if !extension.as_deref().is_some_and(|e| fits.contains(&e)) {
            return usage(format!(
                "--out {out}: --format {} writes a .{} file",
                req.format.name(),
                fits.join(" / .")
            ));
        }
    }
    release_views::check_out(req.out, req.force)
}

fn needed_tables(req: &ExportRequest) -> Vec<Table> {
    match (req.format, req.view) {
        (Format::Mcap, _) => vec![Table::Splits, Table::Frames, Table::FromModels],
        (_, View::Classification) => vec![
            Table::Splits,
            Table::Labels,
            Table::Grid,
            Table::ScoreVectors,
        ],
        (_, View::Frames) => vec![Table::Splits, Table::Frames],
        (_, View::Scores) => vec![Table::Splits, Table::Scores],
    }
}

fn main_table(view: View) -> Table {
    match view {
        View::Classification => Table::Labels,
        View::Frames => Table::Frames,
        View::Scores => Table::Scores,
    }
}

/// Rough bytes per exported row of the main table, measured on the demo release: enough
/// to warn before a 68 GB JSONL file, not a promise.
fn bytes_per_row(req: &ExportRequest) -> u64 {
    match (req.view, req.layout, req.format) {
        (View::Classification, Layout::Normalized, _) => 3,
        (View::Classification, _, Format::Parquet) => 4,
        (View::Classification, _, Format::Csv) => 420,
        (View::Classification, _, Format::Arrow) => 460,
        (View::Classification, _, Format::Jsonl) => 1650,
        (_, _, Format::Parquet) => 12,
        (_, _, Format::Csv) => 110,
        (_, _, Format::Arrow) => 90,
        (_, _, Format::Jsonl) => 260,
        (_, _, Format::Mcap) => 900,
    }
}

pub fn human_bytes(n: u64) -> String {
    match n {
        n if n >= 1 << 30 => format!("{:.1} GB", n as f64 / 1e9),
        n if n >= 1 << 20 => format!("{:.0} MB", n as f64 / 1e6),
        n => format!("{:.0} kB", (n as f64 / 1e3).max(1.0)),
    }
}

/// What every exported file says about where it comes from.
fn provenance(req: &ExportRequest, release: &Release) -> Vec<(String, String)> {
    let mut m: Vec<(String, String)> = release
        .identity
        .metadata()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    let seed = req.seed.map_or("none".to_string(), |s| s.to_string());
    let role = req.role.map_or("train and test", Role::name);
    for (k, v) in [
        ("scheme", req.scheme.name().to_string()),
        ("seed", seed),
        ("fold", req.fold.to_string()),
        ("role", role.to_string()),
        ("view", req.view.name().to_string()),
        ("layout", req.layout.name().to_string()),
    ] {
        m.push((format!("datagrace.export.{k}"), v));
    }
    m
}

/// Publishes a directory export, replacing an existing one only with --force.
fn publish_dir(staging: StagedDir, req: &ExportRequest) -> Result<(), ResearchError> {
    if req.force && req.out.exists() {
        Ok(staging.publish_replacing()?)
    } else {
        Ok(staging.publish()?)
    }
}

fn roles(users: &[ExportedUser]) -> Vec<(String, Role)> {
    users.iter().map(|u| (u.user_id.clone(), u.role)).collect()
}

/// The users of the requested fold and side, train users first.
fn fold_users(release: &Release, req: &ExportRequest) -> Result<Vec<ExportedUser>, ResearchError> {
    let folds = scheme_folds(release, req.scheme, req.seed)?;
    let Some(fold) = folds.iter().find(|f| f.fold == req.fold) else {
        let last = folds.iter().map(|f| f.fold).max();
        return Err(ResearchError::Usage(match last {
            Some(last) => format!(
                "{} has no fold {} (folds 0–{last})",
                req.scheme.name(),
                req.fold
            ),
            None => format!("the release has no folds of {}", req.scheme.name()),
        }));
    };
    let sides = match req.role {
        Some(role) => vec![role],
        None => Role::ALL.to_vec(),
    };
    Ok(sides
        .into_iter()
        .flat_map(|role| {
            fold.users(role).iter().map(move |u| ExportedUser {
                user: u.clone(),
                user_id: u.to_string(),
                role,
            })
        })
        .collect())
}

/// Rows of `table` that belong to the fold's users: what an export of it holds.
fn count_rows(
    release: &Release,
    table: Table,
    users: &[(String, Role)],
) -> Result<u64, ResearchError> {
    if table == Table::Labels {
        // Every user has one label per Θ_union point: the manifest's row counts suffice,
        // and scanning 42 M labels to count them would cost more than the export.
        let rows = |t: Table| {
            let file = t.file_name();
            release
                .manifest
                .files
                .iter()
                .find(|f| f.path == file)
                .and_then(|f| f.rows)
        };
        if let (Some(labels), Some(takes)) = (rows(Table::Labels), rows(Table::Takes)) {
            if takes > 0 && labels % takes == 0 {
                return Ok(labels / takes * users.len() as u64);
            }
        }
    }
    let path = release.dir.join(table.file_name());
    let wanted: BTreeSet<&str> = users.iter().map(|(u, _)| u.as_str()).collect();
    let mut rows = 0;
    for batch in batches(&path, &[USER_ID])? {
        let batch = batch?;
        let ids = column::<StringArray>(&path, &batch, USER_ID)?;
        rows += ids.iter().flatten().filter(|u| wanted.contains(u)).count() as u64;
    }
    Ok(rows)
}

/// One `<user_id>.mcap` per user of the fold in the directory `req.out`, built in a hidden
/// sibling and renamed into place.
fn export_mcap(
    release: &Release,
    req: &ExportRequest,
    users: &[(String, Role)],
) -> Result<(), ResearchError> {
    let staging = StagedDir::beside(req.out)?;
    let ids: Vec<&str> = users.iter().map(|(u, _)| u.as_str()).collect();
    for take in release_views::takes::read_takes(release, &ids)? {
        let path = staging.path().join(format!("{}.mcap", take.user_id));
        let file = std::fs::File::create(&path).map_err(|e| ResearchError::io(&path, e))?;
        mcap::write_user_mcap(&take, file).map_err(|e| ResearchError::io(&path, e))?;
    }
    publish_dir(staging, req)
}
