//! Writing Parquet the way every datagrace table is written: each field with `unit` and
//! `description` metadata, zstd, bounded row groups, a pinned `created_by` (so the same
//! rows give the same bytes), and an atomic rename into place.

use crate::row_groups::RowGroupWriter;
use arrow_array::RecordBatch;
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;
use schema::error::FileError;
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
/// falls from 2.8 to 0.13 bytes per label (docs/release.md), with the same schema.
pub fn properties(schema: &Schema, unique_columns: &[&str]) -> WriterProperties {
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
/// The bytes are `ArrowWriter`'s; the encoding runs on all threads
/// ([`crate::row_groups`]), each batch while `next_batch` makes the next.
pub fn write_parquet(
    path: &Path,
    schema: Arc<Schema>,
    unique_columns: &[&str],
    mut next_batch: impl FnMut() -> Option<Result<RecordBatch, arrow_schema::ArrowError>> + Send,
) -> Result<(), FileError> {
    let props = properties(&schema, unique_columns);
    schema::output::write_atomically(path, |w| {
        let writer = ArrowWriter::try_new(w, schema.clone(), Some(props)).map_err(io_error)?;
        let (file, factory) = writer.into_serialized_writer().map_err(io_error)?;
        let mut groups = RowGroupWriter::new(file, factory, &schema, ROWS_PER_GROUP);
        // Each batch is encoded while the next one is made.
        let mut next = next_batch();
        while let Some(batch) = next {
            let batch = batch.map_err(std::io::Error::other)?;
            let (written, following) = rayon::join(|| groups.write(batch), &mut next_batch);
            written.map_err(io_error)?;
            next = following;
        }
        groups.close().map_err(io_error)?;
        Ok(())
    })?;
    Ok(())
}

fn io_error(e: parquet::errors::ParquetError) -> std::io::Error {
    std::io::Error::other(e)
}
