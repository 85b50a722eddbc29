//! What the release report shows, read from a verified release in one pass per table.
//! The labels table (tens of millions of rows) streams into per-user occupancy counts,
//! 6 × 40² numbers per user, and is never held.

use super::agreement::{Agreement, Confusion, KappaRow};
use super::qc::{QcMark, QcTake};
use arrow_array::{
    Array, BooleanArray, Float64Array, Int64Array, StringArray, UInt32Array, UInt64Array,
    UInt8Array,
};
use release_reader::info::{release_info, ReleaseInfo};
use release_reader::read::Release;
use release_reader::scan::{cell_at, column, nullable_column, numbered};
use release_reader::splits::Scheme;
use release_reader::verify::{verify_release, VerifyReport};
use release_views::folds::{scheme_folds, Fold};
use release_views::takes::{read_takes, UserTake};
use release_views::ResearchError;
use schema::agreement::{Scope, Severity};
use schema::tables::{
    BAND, CHECK, CONDITION_ID, FRAMES, GRID_ID, INSTRUMENT, IN_UNION, ITEM_ID, KAPPA, KAPPA_LINEAR,
    KAPPA_QUADRATIC, LABEL, PAIRED_RATINGS, POSITION, RATER, RATE_HZ, SCOPE, SCOPE_ID, SCORE,
    SEVERITY, SIGMA, USER_ID,
};
use schema::{Rater, Table};
use std::collections::BTreeMap;
use std::path::Path;

/// Releases with more users get no split grids (their size grows with users²).
pub const MAX_GRID_USERS: usize = 400;

/// The six pairs of the four DOFs a 4-D fROM is projected on, as indices into the DOFs.
pub const PAIRS: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

/// Per pair of DOFs, how many mesh points of a set lie over each cell of the pair's
/// steps × steps plane (cell `a · steps + b`).
#[derive(Debug, Clone, PartialEq)]
pub struct Projections {
    pub steps: usize,
    pub counts: Vec<Vec<u32>>,
}

impl Projections {
    fn new(steps: usize) -> Projections {
        Projections {
            steps,
            counts: vec![vec![0; steps * steps]; PAIRS.len()],
        }
    }

    fn add(&mut self, index: [usize; 4]) {
        for (counts, (a, b)) in self.counts.iter_mut().zip(PAIRS) {
            counts[index[a] * self.steps + index[b]] += 1;
        }
    }

    /// Mesh points counted (each is in every pair's plane once).
    pub fn total(&self) -> u64 {
        self.counts[0].iter().map(|&c| u64::from(c)).sum()
    }
}

/// The Θ_bound mesh: its DOFs, their ranges, steps per DOF, and Θ_union's projections.
pub struct MeshView {
    pub dofs: Vec<String>,
    pub bounds: Vec<(f64, f64)>,
    pub steps: usize,
    pub union: Projections,
}

impl MeshView {
    /// The per-DOF indices of mesh point `grid_id` (the last DOF runs fastest).
    fn index(&self, grid_id: u32) -> [usize; 4] {
        let (s, id) = (self.steps, grid_id as usize);
        [id / (s * s * s), id / (s * s) % s, id / s % s, id % s]
    }
}

pub struct UserView {
    pub user_id: String,
    pub condition_id: String,
    pub take: UserTake,
    /// The mesh points inside the user's fROM.
    pub from: Projections,
    pub qc: QcTake,
}

/// σ of every user (rows, release order) at every item (columns, σ order).
pub struct ScoreMatrix {
    pub items: Vec<String>,
    pub users: Vec<String>,
    pub sigma: Vec<Vec<Option<f64>>>,
}

/// What croissant.json says about the release, for the overview.
#[derive(Default)]
pub struct Card {
    pub licence: String,
    pub published: String,
    pub cite_as: String,
    pub description: String,
    pub use_cases: String,
    pub limitations: String,
}

pub struct ReleaseView {
    pub info: ReleaseInfo,
    pub card: Card,
    pub mesh: MeshView,
    pub users: Vec<UserView>,
    pub agreement: Agreement,
    pub scores: ScoreMatrix,
    pub splits: Vec<(Scheme, Vec<Fold>)>,
    /// `verify`'s report, leakage proof included; a release that fails it is refused.
    pub verify: VerifyReport,
}

impl ReleaseView {
    pub fn read(dir: &Path) -> Result<ReleaseView, ResearchError> {
        let verify = verify_release(dir)?;
        if let Some(first) = verify.problems.first() {
            return Err(ResearchError::refused(
                dir,
                format!(
                    "the release fails verify ({}, first: {first}); a report shows a sound release",
                    schema::counted(verify.problems.len(), "problem")
                ),
            ));
        }
        let release = Release::open(dir)?;
        let info = release_info(dir)?;
        let card = Card::read(&release)?;
        let mesh = read_mesh(&release, info.mesh_points)?;
        let takes = read_take_rows(&release)?;
        let ids: Vec<String> = takes.iter().map(|t| t.user.clone()).collect();
        let names: Vec<&str> = ids.iter().map(String::as_str).collect();
        let froms = read_froms(&release, &mesh, &names)?;
        let qc = read_qc(&release, &takes)?;
        let users: Vec<UserView> = read_takes(&release, &names)?
            .into_iter()
            .zip(takes)
            .zip(froms.into_iter().zip(qc))
            .map(|((take, row), (from, qc))| UserView {
                user_id: row.user,
                condition_id: row.condition,
                from,
                qc,
                take,
            })
            .collect();
        // A fold lists its train users, so the grids are users × folds: drawn for a
        // study's cohort, not for thousands of users (docs/report.md).
        let splits = if users.len() <= MAX_GRID_USERS {
            Scheme::ALL
                .iter()
                .map(|&s| Ok((s, scheme_folds(&release, s, None)?)))
                .collect::<Result<Vec<_>, ResearchError>>()?
        } else {
            Vec::new()
        };
        Ok(ReleaseView {
            verify,
            agreement: Agreement {
                rows: read_kappas(&release)?,
                confusion: read_confusion(&release)?,
            },
            scores: read_scores(&release, &ids)?,
            info,
            card,
            mesh,
            users,
            splits,
        })
    }
}

impl Card {
    fn read(release: &Release) -> Result<Card, ResearchError> {
        let path = release.dir.join("croissant.json");
        let text = std::fs::read_to_string(&path).map_err(|e| ResearchError::io(&path, e))?;
        let json: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| ResearchError::refused(&path, format!("not JSON: {e}")))?;
        let field = |k: &str| json[k].as_str().unwrap_or_default().to_string();
        Ok(Card {
            licence: field("license"),
            published: field("datePublished"),
            cite_as: field("citeAs"),
            description: field("description"),
            use_cases: field("rai:dataUseCases"),
            limitations: field("rai:dataLimitations"),
        })
    }
}

fn read_mesh(release: &Release, mesh_points: u64) -> Result<MeshView, ResearchError> {
    let dofs = release_views::release_schema::ReleaseSchema::read(release)?.dofs;
    let steps = (mesh_points as f64).powf(0.25).round() as usize;
    let (path, batches) = release.checked_batches(Table::Grid, &[GRID_ID, IN_UNION])?;
    if dofs.len() != 4 || (steps as u64).pow(4) != mesh_points {
        return Err(ResearchError::refused(
            &path,
            format!(
                "a report needs a mesh of steps⁴ points over 4 DOFs; this one has {mesh_points} \
                 points over {} DOFs",
                dofs.len()
            ),
        ));
    }
    let mut mesh = MeshView {
        bounds: crate::plot::theta_bound(release, &dofs)?,
        dofs,
        steps,
        union: Projections::new(steps),
    };
    for batch in batches {
        let batch = batch?;
        let ids = column::<UInt32Array>(&path, &batch, GRID_ID)?;
        let inside = column::<BooleanArray>(&path, &batch, IN_UNION)?;
        for (id, inside) in ids.values().iter().zip(inside.iter()) {
            if inside == Some(true) {
                let index = checked_index(&mesh, *id, &path)?;
                mesh.union.add(index);
            }
        }
    }
    Ok(mesh)
}

fn checked_index(mesh: &MeshView, id: u32, path: &Path) -> Result<[usize; 4], ResearchError> {
    if (id as usize) < mesh.steps.pow(4) {
        Ok(mesh.index(id))
    } else {
        Err(ResearchError::refused(
            path,
            format!("grid_id {id} is outside the {}⁴ mesh", mesh.steps),
        ))
    }
}

/// Each user's fROM projections, streamed from labels.parquet.
fn read_froms(
    release: &Release,
    mesh: &MeshView,
    users: &[&str],
) -> Result<Vec<Projections>, ResearchError> {
    let at: BTreeMap<&str, usize> = users.iter().enumerate().map(|(k, u)| (*u, k)).collect();
    let mut froms = vec![Projections::new(mesh.steps); users.len()];
    let (path, batches) = release.checked_batches(Table::Labels, &[USER_ID, GRID_ID, LABEL])?;
    for batch in numbered(batches) {
        let (first_row, batch) = batch?;
        let names = column::<StringArray>(&path, &batch, USER_ID)?;
        let ids = column::<UInt32Array>(&path, &batch, GRID_ID)?;
        let labels = column::<BooleanArray>(&path, &batch, LABEL)?;
        let mut current: Option<(&str, usize)> = None;
        for row in 0..batch.num_rows() {
            if !labels.value(row) {
                continue;
            }
            let name = names.value(row);
            let u = match current {
                Some((n, u)) if n == name => u,
                _ => *at.get(name).ok_or_else(|| {
                    let rule = format!("user `{name}` has no take");
                    ResearchError::invalid(&path, cell_at(first_row, row, USER_ID), rule)
                })?,
            };
            current = Some((name, u));
            froms[u].add(checked_index(mesh, ids.value(row), &path)?);
        }
    }
    Ok(froms)
}

/// A row of takes.parquet, as the report uses it.
struct TakeRow {
    user: String,
    condition: String,
    frames: u64,
    rate_hz: f64,
}

fn read_take_rows(release: &Release) -> Result<Vec<TakeRow>, ResearchError> {
    let columns = [USER_ID, CONDITION_ID, FRAMES, RATE_HZ];
    let (path, batches) = release.checked_batches(Table::Takes, &columns)?;
    let mut rows = Vec::new();
    for batch in batches {
        let batch = batch?;
        let users = column::<StringArray>(&path, &batch, USER_ID)?;
        let conditions = column::<StringArray>(&path, &batch, CONDITION_ID)?;
        let frames = column::<UInt64Array>(&path, &batch, FRAMES)?;
        let rates = column::<Float64Array>(&path, &batch, RATE_HZ)?;
        rows.extend((0..batch.num_rows()).map(|k| TakeRow {
            user: users.value(k).to_string(),
            condition: conditions.value(k).to_string(),
            frames: frames.value(k),
            rate_hz: rates.value(k),
        }));
    }
    Ok(rows)
}

/// Every take's QC findings, in takes order.
fn read_qc(release: &Release, takes: &[TakeRow]) -> Result<Vec<QcTake>, ResearchError> {
    let at: BTreeMap<&str, usize> = takes
        .iter()
        .enumerate()
        .map(|(k, t)| (t.user.as_str(), k))
        .collect();
    let mut out: Vec<QcTake> = takes
        .iter()
        .map(|t| QcTake {
            user: t.user.clone(),
            frames: t.frames,
            rate_hz: Some(t.rate_hz),
            marks: vec![],
        })
        .collect();
    let columns = [
        USER_ID,
        SEVERITY,
        CHECK,
        "marker",
        "first_frame",
        "last_frame",
        "message",
    ];
    let (path, batches) = release.checked_batches(Table::MarkerQc, &columns)?;
    for batch in numbered(batches) {
        let (first_row, batch) = batch?;
        let text = |name| nullable_column::<StringArray>(&path, &batch, name);
        let (users, severities, checks) = (text(USER_ID)?, text(SEVERITY)?, text(CHECK)?);
        let (markers, messages) = (text("marker")?, text("message")?);
        let first = nullable_column::<Int64Array>(&path, &batch, "first_frame")?;
        let last = nullable_column::<Int64Array>(&path, &batch, "last_frame")?;
        for k in 0..batch.num_rows() {
            let severity = Severity::parse(severities.value(k)).ok_or_else(|| {
                let rule = format!("severity `{}` is not error or warning", severities.value(k));
                ResearchError::invalid(&path, cell_at(first_row, k, SEVERITY), rule)
            })?;
            let Some(take) = at.get(users.value(k)).map(|&t| &mut out[t]) else {
                let rule = format!("user `{}` has no take", users.value(k));
                return Err(ResearchError::invalid(
                    &path,
                    cell_at(first_row, k, USER_ID),
                    rule,
                ));
            };
            let frames =
                (first.is_valid(k) && last.is_valid(k)).then(|| (first.value(k), last.value(k)));
            take.marks.push(QcMark {
                severity,
                check: checks.value(k).to_string(),
                marker: if markers.is_valid(k) {
                    markers.value(k).to_string()
                } else {
                    String::new()
                },
                frames,
                message: messages.value(k).to_string(),
            });
        }
    }
    Ok(out)
}

fn read_kappas(release: &Release) -> Result<Vec<KappaRow>, ResearchError> {
    let columns = [
        SCOPE,
        SCOPE_ID,
        PAIRED_RATINGS,
        KAPPA,
        KAPPA_LINEAR,
        KAPPA_QUADRATIC,
        BAND,
    ];
    let (path, batches) = release.checked_batches(Table::Agreement, &columns)?;
    let mut rows = Vec::new();
    for batch in numbered(batches) {
        let (first_row, batch) = batch?;
        let text = |name| nullable_column::<StringArray>(&path, &batch, name);
        let float = |name| nullable_column::<Float64Array>(&path, &batch, name);
        let (scopes, ids, bands) = (text(SCOPE)?, text(SCOPE_ID)?, text(BAND)?);
        let n = column::<UInt64Array>(&path, &batch, PAIRED_RATINGS)?;
        let (k0, k1, k2) = (float(KAPPA)?, float(KAPPA_LINEAR)?, float(KAPPA_QUADRATIC)?);
        let value = |a: &Float64Array, k: usize| a.is_valid(k).then(|| a.value(k));
        for k in 0..batch.num_rows() {
            let scope = Scope::parse(scopes.value(k), ids.value(k)).ok_or_else(|| {
                let rule = format!("unknown scope `{}`", scopes.value(k));
                ResearchError::invalid(&path, cell_at(first_row, k, SCOPE), rule)
            })?;
            rows.push(KappaRow {
                scope,
                n: n.value(k),
                kappa: value(k0, k),
                kappa_linear: value(k1, k),
                kappa_quadratic: value(k2, k),
                band: bands.is_valid(k).then(|| bands.value(k).to_string()),
            });
        }
    }
    Ok(rows)
}

/// Live and video scores of the same user and item, paired, per instrument.
fn read_confusion(release: &Release) -> Result<Vec<Confusion>, ResearchError> {
    let columns = [USER_ID, RATER, INSTRUMENT, ITEM_ID, SCORE];
    let (path, batches) = release.checked_batches(Table::Scores, &columns)?;
    type Pair = (String, Option<u8>, Option<u8>);
    let mut pairs: BTreeMap<(String, String), Pair> = BTreeMap::new();
    for batch in numbered(batches) {
        let (first_row, batch) = batch?;
        let text = |name| column::<StringArray>(&path, &batch, name);
        let (users, raters, instruments, items) = (
            text(USER_ID)?,
            text(RATER)?,
            text(INSTRUMENT)?,
            text(ITEM_ID)?,
        );
        let scores = column::<UInt8Array>(&path, &batch, SCORE)?;
        for k in 0..batch.num_rows() {
            let key = (users.value(k).to_string(), items.value(k).to_string());
            let entry = pairs
                .entry(key)
                .or_insert_with(|| (instruments.value(k).to_string(), None, None));
            match Rater::parse(raters.value(k)) {
                Some(Rater::Live) => entry.1 = Some(scores.value(k)),
                Some(Rater::Video) => entry.2 = Some(scores.value(k)),
                None => {
                    let rule = format!("rater `{}` is not live or video", raters.value(k));
                    return Err(ResearchError::invalid(
                        &path,
                        cell_at(first_row, k, RATER),
                        rule,
                    ));
                }
            }
        }
    }
    Ok(Confusion::tally(pairs.into_values().filter_map(
        |(instrument, live, video)| Some((instrument, live?, video?)),
    )))
}

fn read_scores(release: &Release, users: &[String]) -> Result<ScoreMatrix, ResearchError> {
    let columns = [USER_ID, ITEM_ID, POSITION, SIGMA];
    let (path, batches) = release.checked_batches(Table::ScoreVectors, &columns)?;
    let row_of: BTreeMap<&str, usize> = users
        .iter()
        .enumerate()
        .map(|(k, u)| (u.as_str(), k))
        .collect();
    let mut items: BTreeMap<u32, String> = BTreeMap::new();
    let mut cells: Vec<(usize, u32, Option<f64>)> = Vec::new();
    for batch in numbered(batches) {
        let (first_row, batch) = batch?;
        let names = column::<StringArray>(&path, &batch, USER_ID)?;
        let item_ids = column::<StringArray>(&path, &batch, ITEM_ID)?;
        let positions = column::<UInt32Array>(&path, &batch, POSITION)?;
        let sigma = nullable_column::<Float64Array>(&path, &batch, SIGMA)?;
        for k in 0..batch.num_rows() {
            let Some(&row) = row_of.get(names.value(k)) else {
                let rule = format!("user `{}` has no take", names.value(k));
                return Err(ResearchError::invalid(
                    &path,
                    cell_at(first_row, k, USER_ID),
                    rule,
                ));
            };
            items
                .entry(positions.value(k))
                .or_insert_with(|| item_ids.value(k).to_string());
            cells.push((
                row,
                positions.value(k),
                sigma.is_valid(k).then(|| sigma.value(k)),
            ));
        }
    }
    let column_of: BTreeMap<u32, usize> = items.keys().enumerate().map(|(k, &p)| (p, k)).collect();
    let mut sigma = vec![vec![None; items.len()]; users.len()];
    for (row, position, value) in cells {
        sigma[row][column_of[&position]] = value;
    }
    Ok(ScoreMatrix {
        items: items.into_values().collect(),
        users: users.to_vec(),
        sigma,
    })
}
