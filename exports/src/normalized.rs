//! The classification set of one fold, normalized: what the wide table repeats on every
//! row is written once. `users.parquet` holds each user's role and σ, `points.parquet`
//! each Θ_union point's angles, `labels.parquet` one row per (user, point) with the label;
//! they join on `user_id` and `grid_id` (README.md in the directory says how). Tables are
//! streamed batch by batch from the release, so memory does not grow with the fold.

use crate::tally::Tally;
use arrow_array::{Array, ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Schema};
use parquet_out::{field, write_parquet};
use release_reader::read::Release;
use release_reader::scan::{batches, column};
use release_reader::splits::Role;
use release_views::release_schema::{with_provenance, ReleaseSchema};
use release_views::sigma::Sigma;
use release_views::ResearchError;
use schema::tables::{CONDITION_ID, GRID_ID, IN_UNION, LABEL, PARTICIPANT_ID, USER_ID};
use schema::{Table, UserId};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// A user of the exported fold.
pub struct ExportedUser {
    pub user: UserId,
    /// `user` as the tables' `user_id` column writes it.
    pub user_id: String,
    pub role: Role,
}

pub const USERS: &str = "users.parquet";
pub const POINTS: &str = "points.parquet";
pub const LABELS: &str = "labels.parquet";
pub const README: &str = "README.md";

/// Writes the three tables and README.md into `dir` (a staging directory); returns the
/// number of label rows.
pub fn write_normalized(
    release: &Release,
    users: &[ExportedUser],
    provenance: &[(String, String)],
    dir: &Path,
) -> Result<u64, ResearchError> {
    let schema = ReleaseSchema::read(release)?;
    let items = write_users(release, &schema, users, provenance, &dir.join(USERS))?;
    let points = write_points(release, &schema, provenance, &dir.join(POINTS))?;
    let rows = write_labels(release, &schema, users, provenance, &dir.join(LABELS))?;
    let readme = readme(users, &items, points, rows, provenance);
    std::fs::write(dir.join(README), readme).map_err(|e| ResearchError::io(dir.join(README), e))?;
    Ok(rows)
}

/// users.parquet; returns the σ item ids in σ order.
fn write_users(
    release: &Release,
    schema: &ReleaseSchema,
    users: &[ExportedUser],
    provenance: &[(String, String)],
    path: &Path,
) -> Result<Vec<String>, ResearchError> {
    let (batch, items) = users_batch(release, schema, users, provenance)?;
    let mut once = Some(Ok(batch.clone()));
    write_parquet(path, batch.schema(), &[], || once.take())?;
    Ok(items)
}

/// The users table of a fold — user_id, role, participant_id, condition_id, σ… — and the σ
/// item ids in σ order.
pub(crate) fn users_batch(
    release: &Release,
    schema: &ReleaseSchema,
    users: &[ExportedUser],
    provenance: &[(String, String)],
) -> Result<(RecordBatch, Vec<String>), ResearchError> {
    let sigma = Sigma::read(release)?;
    let text = |name: &str, description: &str| field(name, DataType::Utf8, false, "", description);
    let mut fields = vec![
        schema.field(Table::Takes, USER_ID)?,
        text("role", "train or test in the exported fold"),
        schema.field(Table::Takes, PARTICIPANT_ID)?,
        schema.field(Table::Takes, CONDITION_ID)?,
    ];
    fields.extend(sigma.fields());
    let mut columns: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from_iter_values(
            users.iter().map(|u| &u.user_id),
        )),
        Arc::new(StringArray::from_iter_values(
            users.iter().map(|u| u.role.name()),
        )),
        Arc::new(StringArray::from_iter_values(
            users.iter().map(|u| &u.user.participant.0),
        )),
        Arc::new(StringArray::from_iter_values(
            users.iter().map(|u| &u.user.condition.0),
        )),
    ];
    for k in 0..sigma.items.len() {
        let values = users.iter().map(|u| sigma.of(&u.user_id, k));
        columns.push(Arc::new(Float64Array::from_iter(values)));
    }
    let schema = with_provenance(fields, provenance);
    let batch = RecordBatch::try_new(schema, columns)
        .map_err(|e| ResearchError::refused(&release.dir, e.to_string()))?;
    Ok((batch, sigma.items))
}

/// points.parquet: the Θ_union points of the grid; returns how many.
fn write_points(
    release: &Release,
    schema: &ReleaseSchema,
    provenance: &[(String, String)],
    path: &Path,
) -> Result<u64, ResearchError> {
    let (schema, mut input) = points_batches(release, schema, provenance)?;
    let mut tally = Tally::default();
    write_parquet(path, schema, &[GRID_ID], || {
        tally.pass(input.next(), RecordBatch::num_rows)
    })?;
    tally.finish()
}

pub(crate) type Batches = Box<dyn Iterator<Item = Result<RecordBatch, ResearchError>> + Send>;

/// The Θ_union points of the grid, grid_id and the four angles, batch by batch.
pub(crate) fn points_batches(
    release: &Release,
    schema: &ReleaseSchema,
    provenance: &[(String, String)],
) -> Result<(Arc<Schema>, Batches), ResearchError> {
    let source = release.checked_path(Table::Grid)?;
    let mut names: Vec<String> = vec![GRID_ID.to_string()];
    names.extend(schema.dofs.iter().cloned());
    let mut fields = Vec::new();
    for name in &names {
        fields.push(schema.field(Table::Grid, name)?);
    }
    let schema = with_provenance(fields, provenance);
    let mut wanted: Vec<&str> = names.iter().map(String::as_str).collect();
    wanted.push(IN_UNION);
    let input = batches(&source, &wanted)?;
    let out = schema.clone();
    let batches = input.map(move |b| {
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let kept = inside_union(&source, &b?, &names)?;
        RecordBatch::try_new(out.clone(), kept.columns().to_vec())
            .map_err(|e| ResearchError::refused(&source, e.to_string()))
    });
    Ok((schema, Box::new(batches)))
}

/// The rows of a grid batch inside Θ_union, with the `names` columns.
fn inside_union(
    source: &Path,
    batch: &RecordBatch,
    names: &[&str],
) -> Result<RecordBatch, ResearchError> {
    let inside = column::<BooleanArray>(source, batch, IN_UNION)?;
    let kept = arrow_select::filter::filter_record_batch(batch, inside)
        .map_err(|e| ResearchError::refused(source, e.to_string()))?;
    let indices: Vec<usize> = names
        .iter()
        .map(|n| kept.schema().index_of(n))
        .collect::<Result<_, _>>()
        .map_err(|e| ResearchError::refused(source, e.to_string()))?;
    kept.project(&indices)
        .map_err(|e| ResearchError::refused(source, e.to_string()))
}

/// labels.parquet: the release's label rows of the fold's users.
fn write_labels(
    release: &Release,
    schema: &ReleaseSchema,
    users: &[ExportedUser],
    provenance: &[(String, String)],
    path: &Path,
) -> Result<u64, ResearchError> {
    let source = release.checked_path(Table::Labels)?;
    let names = [USER_ID, GRID_ID, LABEL];
    let mut fields = Vec::new();
    for name in names {
        fields.push(schema.field(Table::Labels, name)?);
    }
    let schema = with_provenance(fields, provenance);
    let wanted: HashMap<String, Role> = users.iter().map(|u| (u.user_id.clone(), u.role)).collect();
    let mut input = batches(&source, &names)?;
    let mut rows = 0u64;
    let mut failure = None;
    write_parquet(path, schema.clone(), &[GRID_ID], || loop {
        let batch = match input
            .next()?
            .map_err(ResearchError::from)
            .and_then(|b| of_users(&source, &b, &wanted))
        {
            Ok(b) => b,
            Err(e) => {
                failure = Some(e);
                return None;
            }
        };
        if batch.num_rows() == 0 {
            continue;
        }
        rows += batch.num_rows() as u64;
        return Some(RecordBatch::try_new(
            schema.clone(),
            batch.columns().to_vec(),
        ));
    })?;
    failure.map_or(Ok(rows), Err)
}

/// The rows of a labels batch whose user is `wanted`.
pub(crate) fn of_users(
    source: &Path,
    batch: &RecordBatch,
    wanted: &HashMap<String, Role>,
) -> Result<RecordBatch, ResearchError> {
    let users = column::<StringArray>(source, batch, USER_ID)?;
    let mut last: Option<(&str, bool)> = None;
    let keep = BooleanArray::from_iter((0..users.len()).map(|i| {
        let user = users.value(i);
        let keep = match last {
            Some((name, keep)) if name == user => keep,
            _ => wanted.contains_key(user),
        };
        last = Some((user, keep));
        Some(keep)
    }));
    arrow_select::filter::filter_record_batch(batch, &keep)
        .map_err(|e| ResearchError::refused(source, e.to_string()))
}

fn readme(
    users: &[ExportedUser],
    items: &[String],
    points: u64,
    rows: u64,
    provenance: &[(String, String)],
) -> String {
    let count = |role: Role| users.iter().filter(|u| u.role == role).count();
    let lines: Vec<String> = provenance
        .iter()
        .map(|(k, v)| format!("- `{k}`: {v}"))
        .collect();
    format!(
        "# One fold of a datagrace release, normalized\n\n\
         {}\n\n\
         | file | rows | what |\n|---|---|---|\n\
         | `{USERS}` | {} ({} train, {} test) | `user_id`, `role`, `participant_id`, `condition_id`, then σ: `sigma_<item>` for {} items |\n\
         | `{POINTS}` | {points} | the Θ_union points: `grid_id` and the four joint angles (deg) |\n\
         | `{LABELS}` | {rows} | `user_id`, `grid_id`, `label`: whether the point is in the user's fROM |\n\n\
         The classification set is `labels` joined to `users` on `user_id` and to `points` on\n\
         `grid_id`: one example [σ_u; θ] → label per row of `labels`. Every column carries its\n\
         unit and description in the Arrow field metadata; every file carries the provenance\n\
         above in its schema metadata. Loading it in Python: docs/researchers.md.\n",
        lines.join("\n"),
        users.len(),
        count(Role::Train),
        count(Role::Test),
        items.len(),
    )
}
