//! A fold's classification set read straight from the release as Arrow record batches,
//! for a caller that takes tables as Arrow (the Python package, over the Arrow C stream
//! interface): nothing is written. The users and points tables are those of the normalized
//! export; the labels come as [`LabelIndices`], each label row's position in those two
//! tables, read from labels.parquet's per-user row groups (release formats 3 and later)
//! without decoding a user id.

use super::normalized::{points_batches, users_batch, Batches, ExportedUser};
use super::wide::user_rows;
use super::{fold_users, needed_tables, provenance, ExportRequest};
use arrow_array::{Array, ArrayRef, BooleanArray, Int32Array, RecordBatch, UInt32Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use parquet::arrow::ProjectionMask;
use parquet::file::statistics::Statistics;
use release_reader::read::Release;
use release_views::release_schema::{with_provenance, ReleaseSchema};
use release_views::ResearchError;
use schema::tables::{GRID_ID, LABEL, USER_ID};
use schema::Table;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Label rows per batch.
const LABEL_BATCH_ROWS: usize = 1 << 20;

/// A fold of a verified release, its users in export order (train, then test).
pub struct FoldSource {
    release: Release,
    schema: ReleaseSchema,
    users: Vec<ExportedUser>,
    provenance: Vec<(String, String)>,
}

impl FoldSource {
    /// The fold `req` names, for its view (its layout, format and out are not used).
    pub fn open(req: &ExportRequest) -> Result<FoldSource, ResearchError> {
        if let Some(problem) = req.scheme.seed_problem(req.seed) {
            return Err(ResearchError::Usage(problem));
        }
        let release = Release::open(req.release)?;
        for table in needed_tables(req) {
            release.checked_path(table)?;
        }
        let users = fold_users(&release, req)?;
        Ok(FoldSource {
            schema: ReleaseSchema::read(&release)?,
            provenance: provenance(req, &release),
            release,
            users,
        })
    }

    /// The fold's users' rows of frames.parquet or scores.parquet (`table`), each with its
    /// user's role: the file `datagrace export --view frames|scores` writes.
    pub fn rows(&self, table: Table) -> Result<(Arc<Schema>, Batches), ResearchError> {
        user_rows(&self.release, table, &self.users, &self.provenance)
    }

    /// user_id, role, participant_id, condition_id and σ of every user of the fold.
    pub fn users(&self) -> Result<RecordBatch, ResearchError> {
        users_batch(&self.release, &self.schema, &self.users, &self.provenance).map(|(b, _)| b)
    }

    /// grid_id and the four angles of every Θ_union point, in grid_id order.
    pub fn points(&self) -> Result<(Arc<Schema>, Batches), ResearchError> {
        points_batches(&self.release, &self.schema, &self.provenance)
    }

    /// The fold's users' rows of labels.parquet (user_id, grid_id, label), in the
    /// release's order: the normalized export's labels.parquet.
    pub fn labels(&self) -> Result<(Arc<Schema>, Batches), ResearchError> {
        let mut fields = Vec::new();
        for name in LABEL_COLUMNS {
            fields.push(self.schema.field(Table::Labels, name)?);
        }
        let schema = with_provenance(fields, &self.provenance);
        let groups = self.user_groups(&LABEL_COLUMNS)?;
        let (source, out) = (groups.source.clone(), schema.clone());
        let batches = groups.flat_map(move |group| -> Batches {
            let (source, out) = (source.clone(), out.clone());
            match group {
                Err(e) => Box::new(std::iter::once(Err(e))),
                Ok((_, reader)) => Box::new(reader.map(move |b| {
                    let b = b.map_err(|e| unreadable(&source, &e))?;
                    RecordBatch::try_new(out.clone(), b.columns().to_vec())
                        .map_err(|e| ResearchError::refused(&source, e.to_string()))
                })),
            }
        });
        Ok((schema, Box::new(batches)))
    }

    /// Every label row of the fold's users, in the release's order, as (user_index,
    /// point_index, label): positions in [`FoldSource::users`] and in `points` (its grid
    /// ids, ascending).
    pub fn label_indices(&self, points: Vec<u32>) -> Result<LabelIndices, ResearchError> {
        let groups = self.user_groups(&[GRID_ID, LABEL])?;
        Ok(LabelIndices {
            rows: groups.rows,
            groups,
            points: Arc::new(points),
            current: None,
        })
    }

    /// The row groups of labels.parquet that are the fold's users'.
    fn user_groups(&self, columns: &'static [&'static str]) -> Result<UserGroups, ResearchError> {
        let source = self.release.checked_path(Table::Labels)?;
        let (file, _) = release_reader::files::open_regular(&source)?;
        let builder =
            ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| unreadable(&source, &e))?;
        let position: HashMap<&str, usize> = self
            .users
            .iter()
            .enumerate()
            .map(|(k, u)| (u.user_id.as_str(), k))
            .collect();
        let mut groups: Vec<(usize, usize)> = Vec::new();
        for (g, group) in builder.metadata().row_groups().iter().enumerate() {
            let user = group_user(&source, g, group)?;
            if let Some(&k) = position.get(user.as_str()) {
                groups.push((k, g));
            }
        }
        let rows = groups
            .iter()
            .map(|&(_, g)| builder.metadata().row_group(g).num_rows() as u64)
            .sum();
        Ok(UserGroups {
            source,
            columns,
            groups: groups.into_iter(),
            rows,
        })
    }
}

const LABEL_COLUMNS: [&str; 3] = [USER_ID, GRID_ID, LABEL];

/// Row groups of labels.parquet, each one user's, read one after another.
struct UserGroups {
    source: PathBuf,
    columns: &'static [&'static str],
    /// (user index, row group) still to read.
    groups: std::vec::IntoIter<(usize, usize)>,
    rows: u64,
}

impl Iterator for UserGroups {
    /// The user's index and a reader of its row group, or why it cannot be read.
    type Item = Result<(usize, ParquetRecordBatchReader), ResearchError>;

    fn next(&mut self) -> Option<Self::Item> {
        let (user, group) = self.groups.next()?;
        Some(open_group(&self.source, self.columns, group).map(|r| (user, r)))
    }
}

fn unreadable(path: &Path, e: &dyn std::fmt::Display) -> ResearchError {
    ResearchError::refused(path, format!("not a readable Parquet table: {e}"))
}

/// The one user of row group `g` of labels.parquet, from its `user_id` statistics.
fn group_user(
    source: &Path,
    g: usize,
    group: &parquet::file::metadata::RowGroupMetaData,
) -> Result<String, ResearchError> {
    let stats = group
        .columns()
        .iter()
        .find(|c| c.column_path().string() == USER_ID)
        .and_then(|c| c.statistics());
    match stats {
        Some(Statistics::ByteArray(s)) if s.min_opt().is_some() && s.min_opt() == s.max_opt() => {
            let user = s.min_opt().and_then(|v| v.as_utf8().ok());
            user.map(str::to_string).ok_or_else(|| {
                ResearchError::refused(source, format!("row group {g}: user_id is not UTF-8"))
            })
        }
        _ => Err(ResearchError::refused(
            source,
            format!(
                "row group {g} is not one user's (release format 3 and later keep one user \
                 per row group, with user_id statistics): read the release with the \
                 datagrace that wrote it"
            ),
        )),
    }
}

/// The schema of [`LabelIndices`]' batches.
pub fn label_indices_schema() -> Arc<Schema> {
    Arc::new(Schema::new(vec![
        Field::new("user_index", DataType::Int32, false),
        Field::new("point_index", DataType::Int32, false),
        Field::new(LABEL, DataType::Boolean, false),
    ]))
}

/// The label rows of a fold's users, one user's row group after another.
pub struct LabelIndices {
    groups: UserGroups,
    points: Arc<Vec<u32>>,
    current: Option<UserLabels>,
    /// Rows over every group.
    pub rows: u64,
}

/// The row group of one user being read, and where its grid ids are in the points.
struct UserLabels {
    user: i32,
    reader: ParquetRecordBatchReader,
    cursor: usize,
}

/// A reader of `columns` of row group `group` of labels.parquet, in the file's column
/// order.
fn open_group(
    source: &Path,
    columns: &[&str],
    group: usize,
) -> Result<ParquetRecordBatchReader, ResearchError> {
    let (file, _) = release_reader::files::open_regular(source)?;
    let builder =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| unreadable(source, &e))?;
    let mask = ProjectionMask::columns(builder.parquet_schema(), columns.iter().copied());
    builder
        .with_projection(mask)
        .with_row_groups(vec![group])
        .with_batch_size(LABEL_BATCH_ROWS)
        .build()
        .map_err(|e| unreadable(source, &e))
}

impl LabelIndices {
    fn next_batch(&mut self) -> Result<Option<RecordBatch>, ResearchError> {
        loop {
            if self.current.is_none() {
                let Some(group) = self.groups.next() else {
                    return Ok(None);
                };
                let (user, reader) = group?;
                self.current = Some(UserLabels {
                    user: user as i32,
                    reader,
                    cursor: 0,
                });
            }
            let current = self.current.as_mut().expect("opened above");
            let Some(batch) = current.reader.next() else {
                self.current = None;
                continue;
            };
            let source = &self.groups.source;
            let batch = batch.map_err(|e| unreadable(source, &e))?;
            return indices(source, &batch, current, &self.points).map(Some);
        }
    }
}

/// A batch of (grid_id, label) as (user_index, point_index, label).
fn indices(
    source: &Path,
    batch: &RecordBatch,
    user: &mut UserLabels,
    points: &[u32],
) -> Result<RecordBatch, ResearchError> {
    let cast = |name: &str| {
        ResearchError::refused(
            source,
            format!("labels.parquet's `{name}` has another type"),
        )
    };
    let grid = batch
        .column(0)
        .as_any()
        .downcast_ref::<UInt32Array>()
        .ok_or_else(|| cast(GRID_ID))?;
    let label = batch
        .column(1)
        .as_any()
        .downcast_ref::<BooleanArray>()
        .ok_or_else(|| cast(LABEL))?;
    let mut point = Vec::with_capacity(grid.len());
    for &id in grid.values() {
        // Both ascend: the next point is at or after the cursor.
        while points.get(user.cursor).is_some_and(|&p| p < id) {
            user.cursor += 1;
        }
        if points.get(user.cursor) != Some(&id) {
            return Err(ResearchError::refused(
                source,
                format!("grid_id {id} of a label is no Θ_union point of grid.parquet"),
            ));
        }
        point.push(user.cursor as i32);
    }
    let columns: Vec<ArrayRef> = vec![
        Arc::new(Int32Array::from(vec![user.user; grid.len()])),
        Arc::new(Int32Array::from(point)),
        Arc::new(label.clone()),
    ];
    RecordBatch::try_new(label_indices_schema(), columns)
        .map_err(|e| ResearchError::refused(source, e.to_string()))
}

impl Iterator for LabelIndices {
    type Item = Result<RecordBatch, ResearchError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_batch().transpose()
    }
}
