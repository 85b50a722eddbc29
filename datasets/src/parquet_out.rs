//! Writing Parquet the way every datagrace table is written: each field with `unit` and
//! `description` metadata, zstd, bounded row groups, a pinned `created_by` (so the same
//! rows give the same bytes), and an atomic rename into place.

use crate::DatasetsError;
use arrow_array::RecordBatch;
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::arrow_writer::{compute_leaves, ArrowColumnChunk, ArrowRowGroupWriterFactory};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

pub const ROWS_PER_GROUP: usize = 1 << 18;

pub fn field(name: &str, ty: DataType, nullable: bool, unit: &str, description: &str) -> Field {
    Field::new(name, ty, nullable).with_metadata(HashMap::from([
        ("unit".to_string(), unit.to_string()),
        ("description".to_string(), description.to_string()),
    ]))
}

/// `unique_columns` hold (nearly) distinct values, where dictionary encoding only costs
/// time; it stays on for the others. Those of integer type are ids in ascending runs
/// (`grid_id`, `frame`), which delta encoding stores in a few bits each: labels.parquet
/// falls from 2.8 to 0.13 bytes per label (docs/performance.md), with the same schema.
fn properties(schema: &Schema, unique_columns: &[&str]) -> WriterProperties {
    let level = ZstdLevel::try_new(3).expect("3 is a valid zstd level");
    let mut builder = WriterProperties::builder()
        .set_compression(Compression::ZSTD(level))
        .set_created_by(format!("datagrace {}", env!("CARGO_PKG_VERSION")))
        .set_max_row_group_row_count(Some(ROWS_PER_GROUP));
    for column in unique_columns {
        let path = ColumnPath::from(*column);
        builder = builder.set_column_dictionary_enabled(path.clone(), false);
        let integer = schema
            .field_with_name(column)
            .is_ok_and(|f| f.data_type().is_integer());
        if integer {
            builder = builder.set_column_encoding(path, Encoding::DELTA_BINARY_PACKED);
        }
    }
    builder.build()
}

/// Writes the batches `next_batch` yields (until `None`) to `path`, or leaves no file.
/// The bytes are `ArrowWriter`'s (the same row groups, each column written the same
/// slices in the same order), but row groups are encoded several at a time on all
/// threads: labels.parquet's 160 row groups were a release's one-core tail.
pub fn write_parquet(
    path: &Path,
    schema: Arc<Schema>,
    unique_columns: &[&str],
    mut next_batch: impl FnMut() -> Option<Result<RecordBatch, arrow_schema::ArrowError>>,
) -> Result<(), DatasetsError> {
    let props = properties(&schema, unique_columns);
    schema::output::write_atomically(path, |w| {
        let writer = ArrowWriter::try_new(w, schema.clone(), Some(props)).map_err(io_error)?;
        let (mut file, factory) = writer.into_serialized_writer().map_err(io_error)?;
        let mut groups = RowGroups::default();
        let window = rayon::current_num_threads();
        loop {
            let batch = next_batch().transpose().map_err(std::io::Error::other)?;
            let end = batch.is_none();
            groups.push(batch, ROWS_PER_GROUP);
            if end || groups.full.len() >= window {
                let first = file.flushed_row_groups().len();
                let encoded: Vec<_> = groups
                    .full
                    .par_iter()
                    .enumerate()
                    .map(|(k, slices)| encode_row_group(&factory, first + k, &schema, slices))
                    .collect();
                groups.full.clear();
                for chunks in encoded {
                    let mut row_group = file.next_row_group().map_err(io_error)?;
                    for chunk in chunks.map_err(io_error)? {
                        chunk
                            .append_to_row_group(&mut row_group)
                            .map_err(io_error)?;
                    }
                    row_group.close().map_err(io_error)?;
                }
            }
            if end {
                break;
            }
        }
        file.close().map_err(io_error)?;
        Ok(())
    })?;
    Ok(())
}

fn io_error(e: parquet::errors::ParquetError) -> std::io::Error {
    std::io::Error::other(e)
}

/// Batches cut into row groups of `ROWS_PER_GROUP` rows where `ArrowWriter` cuts them:
/// a group takes rows until it is full, the last one what is left.
#[derive(Default)]
struct RowGroups {
    /// Complete groups, as the slices written to each.
    full: Vec<Vec<RecordBatch>>,
    filling: Vec<RecordBatch>,
    filling_rows: usize,
}

impl RowGroups {
    /// Adds a batch; `None` ends the stream and closes the group being filled.
    fn push(&mut self, batch: Option<RecordBatch>, rows_per_group: usize) {
        let Some(mut rest) = batch else {
            if self.filling_rows > 0 {
                self.full.push(std::mem::take(&mut self.filling));
                self.filling_rows = 0;
            }
            return;
        };
        while rest.num_rows() > 0 {
            let take = rest.num_rows().min(rows_per_group - self.filling_rows);
            self.filling.push(rest.slice(0, take));
            self.filling_rows += take;
            rest = rest.slice(take, rest.num_rows() - take);
            if self.filling_rows == rows_per_group {
                self.full.push(std::mem::take(&mut self.filling));
                self.filling_rows = 0;
            }
        }
    }
}

/// One row group's column chunks: each column written the group's slices in order.
fn encode_row_group(
    factory: &ArrowRowGroupWriterFactory,
    index: usize,
    schema: &Schema,
    slices: &[RecordBatch],
) -> parquet::errors::Result<Vec<ArrowColumnChunk>> {
    let mut writers = factory.create_column_writers(index)?;
    for batch in slices {
        if batch.num_columns() != schema.fields().len() {
            return Err(parquet::errors::ParquetError::General(format!(
                "a batch of {} columns for a table of {}",
                batch.num_columns(),
                schema.fields().len()
            )));
        }
        let mut leaves = writers.iter_mut();
        for (field, column) in schema.fields().iter().zip(batch.columns()) {
            for leaf in compute_leaves(field, column)? {
                let writer = leaves.next().ok_or_else(|| {
                    parquet::errors::ParquetError::General("more leaves than columns".into())
                })?;
                writer.write(&leaf)?;
            }
        }
    }
    writers.into_iter().map(|w| w.close()).collect()
}
