//! The classification set of one fold as one wide table — `user_id, role, grid_id,
//! sigma_<item>…, θ…, label` — built batch by batch from the release's labels: σ looked up
//! per user, θ per Θ_union point, so memory holds one batch and the θ of Θ_union, never
//! the fold. Parquet and Arrow IPC keep the release's field metadata and the export's
//! provenance; CSV and JSONL hold the same values as text.

use super::format::Format;
use super::normalized::{of_users, ExportedUser};
use super::tally::Tally;
use arrow_array::builder::{Float64Builder, StringBuilder};
use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array,
};
use arrow_schema::{DataType, Schema};
use parquet_out::grouped::{write_row_groups, GroupColumn, RowGroup};
use parquet_out::{field, write_parquet, ROWS_PER_GROUP};
use release_reader::read::Release;
use release_reader::scan::{batches, column, BatchStream};
use release_reader::splits::Role;
use release_reader::ReaderError;
use release_views::labels::Union;
use release_views::release_schema::{with_provenance, ReleaseSchema};
use release_views::sigma::Sigma;
use release_views::ResearchError;
use schema::tables::{GRID_ID, LABEL, USER_ID};
use schema::Table;
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// Writes the wide table of `users` to `out` (through a staged file); returns its rows.
pub fn write_wide(
    release: &Release,
    users: &[ExportedUser],
    provenance: &[(String, String)],
    format: Format,
    out: &Path,
) -> Result<u64, ResearchError> {
    let mut rows = WideRows::new(release, users, provenance)?;
    match format {
        Format::Parquet => into_row_groups(&mut rows, out),
        _ => write_batches(&mut rows, &[GRID_ID], format, out),
    }
}

/// The wide table as Parquet, a row group per run of one user's rows
/// (`parquet_out::grouped`): its σ, user and role columns built whole.
fn into_row_groups(rows: &mut WideRows, out: &Path) -> Result<u64, ResearchError> {
    let mut tally = Tally::default();
    write_row_groups(out, rows.schema.clone(), &[GRID_ID], || {
        tally.pass(rows.next_group(), |g| g.rows)
    })?;
    tally.finish()
}

/// Writes the frames or scores of `users` (with their role) to `out`; returns its rows.
pub fn write_user_table(
    release: &Release,
    table: Table,
    users: &[ExportedUser],
    provenance: &[(String, String)],
    format: Format,
    out: &Path,
) -> Result<u64, ResearchError> {
    let mut rows = UserRows::new(release, table, users, provenance)?;
    write_batches(&mut rows, table.unique_columns(), format, out)
}

/// Batches of one exported table, all of one schema.
trait Batches: Send {
    fn schema(&self) -> Arc<Schema>;
    /// The next non-empty batch, or `None` at the end.
    fn next_batch(&mut self) -> Option<Result<RecordBatch, ResearchError>>;
}

fn write_batches(
    rows: &mut dyn Batches,
    unique_columns: &[&str],
    format: Format,
    out: &Path,
) -> Result<u64, ResearchError> {
    match format {
        Format::Parquet => into_parquet(rows, unique_columns, out),
        Format::Arrow => into_ipc(rows, out),
        Format::Csv | Format::Jsonl => into_text(rows, out, format == Format::Jsonl),
        Format::Mcap => Err(ResearchError::Usage(
            "only --view frames can be written as MCAP".into(),
        )),
    }
}

/// The frames or scores of `users`, each row with its user's role, batch by batch.
pub(crate) fn user_rows(
    release: &Release,
    table: Table,
    users: &[ExportedUser],
    provenance: &[(String, String)],
) -> Result<(Arc<Schema>, super::normalized::Batches), ResearchError> {
    let mut rows = UserRows::new(release, table, users, provenance)?;
    let schema = rows.schema.clone();
    Ok((
        schema,
        Box::new(std::iter::from_fn(move || rows.next_batch())),
    ))
}

/// A release table's rows of the fold's users, with a `role` column appended.
struct UserRows {
    source: std::path::PathBuf,
    schema: Arc<Schema>,
    roles: HashMap<String, Role>,
    input: BatchStream,
}

impl UserRows {
    fn new(
        release: &Release,
        table: Table,
        users: &[ExportedUser],
        provenance: &[(String, String)],
    ) -> Result<UserRows, ResearchError> {
        let source = release.checked_path(table)?;
        // The release's own fields, with their units and descriptions, then the role.
        let mut fields: Vec<arrow_schema::Field> = ReleaseSchema::read(release)?
            .table(table)
            .fields()
            .iter()
            .map(|f| f.as_ref().clone())
            .collect();
        let names: Vec<String> = fields.iter().map(|f| f.name().clone()).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let input = batches(&source, &names)?;
        fields.push(field(
            "role",
            DataType::Utf8,
            false,
            "",
            "train or test in the exported fold",
        ));
        Ok(UserRows {
            source,
            schema: with_provenance(fields, provenance),
            roles: users.iter().map(|u| (u.user_id.clone(), u.role)).collect(),
            input,
        })
    }

    fn with_role(&self, kept: RecordBatch) -> Result<RecordBatch, ResearchError> {
        let users = column::<StringArray>(&self.source, &kept, USER_ID)?;
        let roles =
            (0..users.len()).map(|i| self.roles.get(users.value(i)).map_or("", |r| r.name()));
        let mut columns = kept.columns().to_vec();
        columns.push(Arc::new(StringArray::from_iter_values(roles)));
        RecordBatch::try_new(self.schema.clone(), columns)
            .map_err(|e| ResearchError::refused(&self.source, e.to_string()))
    }
}

impl Batches for UserRows {
    fn schema(&self) -> Arc<Schema> {
        self.schema.clone()
    }

    fn next_batch(&mut self) -> Option<Result<RecordBatch, ResearchError>> {
        let kept = next_of_users(self.input.as_mut(), &self.source, &self.roles)?;
        Some(kept.and_then(|b| self.with_role(b)))
    }
}

/// The source of wide batches: the fold's label rows joined with σ and θ.
struct WideRows {
    source: std::path::PathBuf,
    schema: Arc<Schema>,
    sigma: Sigma,
    union: Union,
    /// θ of every Θ_union point, per DOF, by union position.
    theta: [Vec<f64>; 4],
    roles: HashMap<String, Role>,
    input: BatchStream,
    /// A batch of the fold's labels rows only partly put in a row group, and its first row
    /// not yet put.
    pending: Option<(RecordBatch, usize)>,
}

impl WideRows {
    fn new(
        release: &Release,
        users: &[ExportedUser],
        provenance: &[(String, String)],
    ) -> Result<WideRows, ResearchError> {
        let sigma = Sigma::read(release)?;
        let union = Union::read(release)?;
        let schema = ReleaseSchema::read(release)?;
        let dofs = &schema.dofs;
        let theta = read_theta(release, &union, dofs)?;
        let mut fields = vec![
            schema.field(Table::Labels, USER_ID)?,
            field(
                "role",
                DataType::Utf8,
                false,
                "",
                "train or test in the exported fold",
            ),
            schema.field(Table::Labels, GRID_ID)?,
        ];
        fields.extend(sigma.fields());
        for d in dofs {
            fields.push(schema.field(Table::Grid, d)?);
        }
        fields.push(schema.field(Table::Labels, LABEL)?);
        let source = release.checked_path(Table::Labels)?;
        let input = batches(&source, &[USER_ID, GRID_ID, LABEL])?;
        Ok(WideRows {
            source,
            schema: with_provenance(fields, provenance),
            sigma,
            union,
            theta,
            roles: users.iter().map(|u| (u.user_id.clone(), u.role)).collect(),
            input,
            pending: None,
        })
    }

    /// The next row group of the wide table: up to [`ROWS_PER_GROUP`] consecutive rows of
    /// one user. `None` at the end.
    fn next_group(&mut self) -> Option<Result<RowGroup, ResearchError>> {
        let (mut user, mut slices, mut rows) = (None::<String>, Vec::new(), 0usize);
        while rows < ROWS_PER_GROUP {
            let (batch, start) = match self.pending.take() {
                Some(pending) => pending,
                None => match next_of_users(self.input.as_mut(), &self.source, &self.roles) {
                    None => break,
                    Some(Err(e)) => return Some(Err(e)),
                    Some(Ok(batch)) => (batch, 0),
                },
            };
            let users = match column::<StringArray>(&self.source, &batch, USER_ID) {
                Ok(users) => users,
                Err(e) => return Some(Err(e.into())),
            };
            let this = users.value(start);
            if user.as_deref().is_some_and(|u| u != this) {
                self.pending = Some((batch, start));
                break;
            }
            let room = ROWS_PER_GROUP - rows;
            let run = (start..batch.num_rows())
                .take(room)
                .take_while(|&r| users.value(r) == this)
                .count();
            user.get_or_insert_with(|| this.to_string());
            slices.push(batch.slice(start, run));
            rows += run;
            if start + run < batch.num_rows() {
                self.pending = Some((batch, start + run));
                if rows < ROWS_PER_GROUP {
                    break;
                }
            }
        }
        let user = user?;
        Some(self.row_group(&user, rows, &slices))
    }

    /// The row group of `rows` rows of `user`, its labels in `slices`.
    fn row_group(
        &self,
        user: &str,
        rows: usize,
        slices: &[RecordBatch],
    ) -> Result<RowGroup, ResearchError> {
        let path = &self.source;
        let role = self.roles.get(user).map_or("", |r| r.name());
        let mut ids = Vec::with_capacity(slices.len());
        let mut labels = Vec::with_capacity(slices.len());
        let mut positions = Vec::with_capacity(slices.len());
        for slice in slices {
            let id = column::<UInt32Array>(path, slice, GRID_ID)?;
            positions.push(self.union_positions(id)?);
            ids.push(Arc::new(id.clone()) as ArrayRef);
            labels.push(Arc::new(column::<BooleanArray>(path, slice, LABEL)?.clone()) as ArrayRef);
        }
        let mut columns = vec![
            GroupColumn::Text(user.to_string()),
            GroupColumn::Text(role.to_string()),
            GroupColumn::Values(ids),
        ];
        let sigma = self.sigma.by_user.get(user);
        for k in 0..self.sigma.items.len() {
            columns.push(GroupColumn::Number(sigma.and_then(|v| v[k])));
        }
        for theta in &self.theta {
            let values = positions.iter().map(|p| {
                Arc::new(Float64Array::from_iter_values(p.iter().map(|&p| theta[p]))) as ArrayRef
            });
            columns.push(GroupColumn::Values(values.collect()));
        }
        columns.push(GroupColumn::Values(labels));
        Ok(RowGroup { rows, columns })
    }

    /// Each grid id's position in Θ_union, or a refusal naming the first that is not in it.
    fn union_positions(&self, ids: &UInt32Array) -> Result<Vec<usize>, ResearchError> {
        ids.values()
            .iter()
            .map(|&g| {
                self.union.position(u64::from(g)).ok_or_else(|| {
                    ResearchError::refused(&self.source, format!("grid_id {g} is not in Θ_union"))
                })
            })
            .collect()
    }

    /// σ and the role are the same on every row of a run of one user's rows (labels are
    /// stored user by user), so their columns are filled run by run, not cell by cell.
    fn widen(&self, labels: &RecordBatch) -> Result<RecordBatch, ResearchError> {
        let path = &self.source;
        let users = column::<StringArray>(path, labels, USER_ID)?;
        let ids = column::<UInt32Array>(path, labels, GRID_ID)?;
        let missing = vec![None; self.sigma.items.len()];
        let runs: Vec<UserRun> = user_runs(users)
            .into_iter()
            .map(|(user, rows)| UserRun {
                rows,
                role: self.roles.get(user).map_or("", |r| r.name()),
                sigma: self
                    .sigma
                    .by_user
                    .get(user)
                    .map_or(&missing[..], |v| &v[..]),
            })
            .collect();
        let mut role = StringBuilder::with_capacity(labels.num_rows(), labels.num_rows() * 5);
        for run in &runs {
            role.append_value_n(run.role, run.rows);
        }
        let mut columns: Vec<ArrayRef> = vec![
            labels
                .column_by_name(USER_ID)
                .cloned()
                .unwrap_or_else(|| Arc::new(users.clone())),
            Arc::new(role.finish()),
            Arc::new(ids.clone()),
        ];
        for k in 0..self.sigma.items.len() {
            let mut sigma = Float64Builder::with_capacity(labels.num_rows());
            for run in &runs {
                match run.sigma[k] {
                    Some(v) => sigma.append_value_n(v, run.rows),
                    None => sigma.append_nulls(run.rows),
                }
            }
            columns.push(Arc::new(sigma.finish()));
        }
        let positions = self.union_positions(ids)?;
        for theta in &self.theta {
            let values = positions.iter().map(|&p| theta[p]);
            columns.push(Arc::new(Float64Array::from_iter_values(values)));
        }
        columns.push(Arc::new(
            column::<BooleanArray>(path, labels, LABEL)?.clone(),
        ));
        RecordBatch::try_new(self.schema.clone(), columns)
            .map_err(|e| ResearchError::refused(path, e.to_string()))
    }
}

/// Consecutive rows of one user in a batch of labels.
struct UserRun<'a> {
    rows: usize,
    role: &'a str,
    sigma: &'a [Option<f64>],
}

/// Each user of `users` in order with the number of consecutive rows it has.
fn user_runs(users: &StringArray) -> Vec<(&str, usize)> {
    let mut runs: Vec<(&str, usize)> = Vec::new();
    for user in (0..users.len()).map(|i| users.value(i)) {
        match runs.last_mut() {
            Some((last, rows)) if *last == user => *rows += 1,
            _ => runs.push((user, 1)),
        }
    }
    runs
}

impl Batches for WideRows {
    fn schema(&self) -> Arc<Schema> {
        self.schema.clone()
    }

    fn next_batch(&mut self) -> Option<Result<RecordBatch, ResearchError>> {
        let kept = next_of_users(self.input.as_mut(), &self.source, &self.roles)?;
        Some(kept.and_then(|b| self.widen(&b)))
    }
}

/// The rows of `roles`' users in the next batch of `input` that has any; `None` at the end.
fn next_of_users(
    input: &mut dyn Iterator<Item = Result<RecordBatch, ReaderError>>,
    source: &Path,
    roles: &HashMap<String, Role>,
) -> Option<Result<RecordBatch, ResearchError>> {
    loop {
        let batch = match input.next()? {
            Ok(b) => b,
            Err(e) => return Some(Err(e.into())),
        };
        match of_users(source, &batch, roles) {
            Ok(b) if b.num_rows() == 0 => continue,
            Ok(b) => return Some(Ok(b)),
            Err(e) => return Some(Err(e)),
        }
    }
}

fn into_parquet(
    input: &mut dyn Batches,
    unique_columns: &[&str],
    out: &Path,
) -> Result<u64, ResearchError> {
    let mut tally = Tally::default();
    write_parquet(out, input.schema(), unique_columns, || {
        tally.pass(input.next_batch(), RecordBatch::num_rows)
    })?;
    tally.finish()
}

fn into_ipc(input: &mut dyn Batches, out: &Path) -> Result<u64, ResearchError> {
    let mut rows = 0u64;
    let mut failure = None;
    let schema = input.schema();
    schema::output::write_atomically(out, |w| {
        let mut writer =
            arrow_ipc::writer::FileWriter::try_new(w, &schema).map_err(std::io::Error::other)?;
        while let Some(batch) = input.next_batch() {
            match batch {
                Ok(b) => {
                    rows += b.num_rows() as u64;
                    writer.write(&b).map_err(std::io::Error::other)?;
                }
                Err(e) => {
                    failure = Some(e);
                    return Err(std::io::Error::other("export stopped"));
                }
            }
        }
        writer.finish().map_err(std::io::Error::other)
    })
    .map_err(|e| failure.take().map_or(ResearchError::from(e), |f| f))?;
    Ok(rows)
}

fn into_text(input: &mut dyn Batches, out: &Path, jsonl: bool) -> Result<u64, ResearchError> {
    let names: Vec<String> = input
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect();
    let mut rows = 0u64;
    let mut failure = None;
    schema::output::write_atomically(out, |w| {
        if !jsonl {
            writeln!(w, "{}", names.join(","))?;
        }
        while let Some(batch) = input.next_batch() {
            let b = match batch {
                Ok(b) => b,
                Err(e) => {
                    failure = Some(e);
                    return Err(std::io::Error::other("export stopped"));
                }
            };
            rows += b.num_rows() as u64;
            write_text_rows(w, &b, &names, jsonl)?;
        }
        Ok(())
    })
    .map_err(|e| failure.take().map_or(ResearchError::from(e), |f| f))?;
    Ok(rows)
}

/// θ of every Θ_union point, per DOF, by union position.
fn read_theta(
    release: &Release,
    union: &Union,
    dofs: &[String],
) -> Result<[Vec<f64>; 4], ResearchError> {
    let source = release.checked_path(Table::Grid)?;
    let mut theta: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; union.len()]);
    let mut names: Vec<&str> = vec![GRID_ID];
    names.extend(dofs.iter().map(String::as_str));
    for batch in batches(&source, &names)? {
        let batch = batch?;
        let ids = column::<UInt32Array>(&source, &batch, GRID_ID)?;
        for (d, dof) in dofs.iter().enumerate() {
            let values = column::<Float64Array>(&source, &batch, dof)?;
            for (i, &g) in ids.values().iter().enumerate() {
                if let Some(p) = union.position(u64::from(g)) {
                    theta[d][p] = values.value(i);
                }
            }
        }
    }
    Ok(theta)
}

/// A batch's rows as CSV lines or JSON objects, one per line.
fn write_text_rows(
    w: &mut impl Write,
    batch: &RecordBatch,
    names: &[String],
    jsonl: bool,
) -> std::io::Result<()> {
    let cells: Vec<Cell> = batch.columns().iter().map(Cell::of).collect();
    let keys: Vec<String> = names
        .iter()
        .map(|n| serde_json::to_string(n).unwrap_or_default())
        .collect();
    let mut line = String::with_capacity(1024);
    for row in 0..batch.num_rows() {
        line.clear();
        if jsonl {
            line.push('{');
        }
        for (c, cell) in cells.iter().enumerate() {
            if c > 0 {
                line.push(',');
            }
            if jsonl {
                line.push_str(&keys[c]);
                line.push(':');
            }
            cell.push(&mut line, row, jsonl);
        }
        if jsonl {
            line.push('}');
        }
        line.push('\n');
        w.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// A column of a wide batch, as its cells are written in text.
enum Cell<'a> {
    Text(&'a StringArray),
    Id(&'a UInt32Array),
    Number(&'a Float64Array),
    Flag(&'a BooleanArray),
    Other,
}

impl<'a> Cell<'a> {
    fn of(array: &'a ArrayRef) -> Cell<'a> {
        let any = array.as_any();
        if let Some(a) = any.downcast_ref::<StringArray>() {
            Cell::Text(a)
        } else if let Some(a) = any.downcast_ref::<UInt32Array>() {
            Cell::Id(a)
        } else if let Some(a) = any.downcast_ref::<Float64Array>() {
            Cell::Number(a)
        } else if let Some(a) = any.downcast_ref::<BooleanArray>() {
            Cell::Flag(a)
        } else {
            Cell::Other
        }
    }

    fn push(&self, line: &mut String, row: usize, jsonl: bool) {
        use std::fmt::Write as _;
        let null = if jsonl { "null" } else { "" };
        match self {
            Cell::Text(a) if a.is_valid(row) => {
                if jsonl {
                    line.push_str(&serde_json::to_string(a.value(row)).unwrap_or_default());
                } else {
                    push_csv_text(line, a.value(row));
                }
            }
            Cell::Id(a) if a.is_valid(row) => {
                let _ = write!(line, "{}", a.value(row));
            }
            // `{:?}` writes a whole number as `1.0`, not `1`: a reader that infers types
            // from the first rows (polars, duckdb) reads the column as floats, not integers.
            Cell::Number(a) if a.is_valid(row) && a.value(row).is_finite() => {
                let _ = write!(line, "{:?}", a.value(row));
            }
            Cell::Flag(a) if a.is_valid(row) => {
                line.push_str(if a.value(row) { "true" } else { "false" });
            }
            _ => line.push_str(null),
        }
    }
}

/// A CSV cell, quoted only when it must be.
fn push_csv_text(line: &mut String, text: &str) {
    if text.contains([',', '"', '\n', '\r']) {
        line.push('"');
        line.push_str(&text.replace('"', "\"\""));
        line.push('"');
    } else {
        line.push_str(text);
    }
}
