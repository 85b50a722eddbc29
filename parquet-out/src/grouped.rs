//! Parquet written row group by row group, where a column that holds one value over the
//! whole row group is built whole — a one-entry dictionary and one RLE run
//! ([`crate::chunks`]) — instead of each of its rows being encoded and hashed, and the
//! other columns go through parquet's Arrow column writers. The wide export's σ, user and
//! role columns are such columns: 49 of its 54, once its row groups follow its users.
//! Row groups are encoded side by side, one per thread, and appended in order, so the
//! bytes do not depend on the thread count.

use crate::chunks::{constant_f64_chunk, dictionary_chunk, EncodedChunk};
use crate::writer::properties;
use arrow_array::ArrayRef;
use arrow_schema::{ArrowError, Schema};
use parquet::arrow::arrow_writer::{compute_leaves, ArrowColumnChunk, ArrowRowGroupWriterFactory};
use parquet::arrow::ArrowWriter;
use parquet::errors::{ParquetError, Result};
use parquet::schema::types::SchemaDescriptor;
use rayon::prelude::*;
use schema::error::FileError;
use std::path::Path;
use std::sync::Arc;

/// One column of a row group.
pub enum GroupColumn {
    /// Its values, in slices that follow one another.
    Values(Vec<ArrayRef>),
    /// One text value on every row (a required column).
    Text(String),
    /// One number, or a null, on every row (a nullable DOUBLE column).
    Number(Option<f64>),
}

/// The rows of one row group, column by column in schema order.
pub struct RowGroup {
    pub rows: usize,
    pub columns: Vec<GroupColumn>,
}

/// Writes the row groups `next_group` yields (until `None`) to `path` with the
/// properties every datagrace table has ([`properties`]), or leaves no file.
pub fn write_row_groups(
    path: &Path,
    schema: Arc<Schema>,
    unique_columns: &[&str],
    mut next_group: impl FnMut() -> Option<std::result::Result<RowGroup, ArrowError>> + Send,
) -> std::result::Result<(), FileError> {
    let props = properties(&schema, unique_columns);
    schema::output::write_atomically(path, |w| {
        let writer = ArrowWriter::try_new(w, schema.clone(), Some(props)).map_err(io_error)?;
        let (mut file, factory) = writer.into_serialized_writer().map_err(io_error)?;
        let together = rayon::current_num_threads().max(1);
        loop {
            let mut groups = Vec::with_capacity(together);
            while groups.len() < together {
                match next_group() {
                    Some(group) => groups.push(group.map_err(std::io::Error::other)?),
                    None => break,
                }
            }
            if groups.is_empty() {
                break;
            }
            let first = file.flushed_row_groups().len();
            let descriptor = file.schema_descr();
            let encoded: Vec<Result<Vec<Chunk>>> = groups
                .par_iter()
                .enumerate()
                .map(|(k, group)| encode(&factory, &schema, descriptor, first + k, group))
                .collect();
            for chunks in encoded {
                let mut row_group = file.next_row_group().map_err(io_error)?;
                for chunk in chunks.map_err(io_error)? {
                    match chunk {
                        Chunk::Whole(c) => c.append_to(&mut row_group),
                        Chunk::Arrow(c) => c.append_to_row_group(&mut row_group),
                    }
                    .map_err(io_error)?;
                }
                row_group.close().map_err(io_error)?;
            }
        }
        file.close().map_err(io_error)?;
        Ok(())
    })?;
    Ok(())
}

enum Chunk {
    Whole(EncodedChunk),
    Arrow(ArrowColumnChunk),
}

fn encode(
    factory: &ArrowRowGroupWriterFactory,
    schema: &Schema,
    descriptor: &SchemaDescriptor,
    index: usize,
    group: &RowGroup,
) -> Result<Vec<Chunk>> {
    if group.columns.len() != schema.fields().len()
        || descriptor.num_columns() != schema.fields().len()
    {
        return Err(ParquetError::General(format!(
            "a row group of {} columns for a table of {} flat columns",
            group.columns.len(),
            schema.fields().len()
        )));
    }
    let writers = factory.create_column_writers(index)?;
    let columns = group.columns.iter().zip(schema.fields()).zip(writers);
    let mut chunks = Vec::with_capacity(group.columns.len());
    for (c, ((column, field), mut writer)) in columns.enumerate() {
        let descr = descriptor.column(c);
        chunks.push(match column {
            GroupColumn::Values(slices) => {
                for slice in slices {
                    for leaf in compute_leaves(field, slice)? {
                        writer.write(&leaf)?;
                    }
                }
                Chunk::Arrow(writer.close()?)
            }
            GroupColumn::Text(value) => {
                if descr.max_def_level() != 0 {
                    return Err(ParquetError::General(format!(
                        "column {} is nullable: a constant text column is required",
                        field.name()
                    )));
                }
                Chunk::Whole(dictionary_chunk(&descr, &[(value, group.rows)])?)
            }
            GroupColumn::Number(value) => {
                Chunk::Whole(constant_f64_chunk(&descr, *value, group.rows)?)
            }
        });
    }
    Ok(chunks)
}

fn io_error(e: ParquetError) -> std::io::Error {
    std::io::Error::other(e)
}
