//! grid.parquet as the release lays it out: the mesh points in id order, in row groups of
//! [`ROWS_PER_GROUP`], each row group encoded on its own by `ArrowWriter` (dictionaries,
//! statistics and page index included) and spliced into the table. Row group `g` depends
//! on the mesh and Θ_union only, so a one-machine release encodes the row groups side by
//! side, and in a sharded release labels task K encodes the row groups `g ≡ K (mod N)`
//! ([`encode_grid_row_groups`]); the merge splices them ([`read_grid_row_groups`]) and
//! encodes nothing. Either way the table's bytes are those of one `ArrowWriter` run.

use crate::release::tables;
use crate::DatasetsError;
use arrow_schema::Schema;
use bytes::Bytes;
use from::grid::Mesh;
use from::labels::Labelling;
use parquet::arrow::ArrowWriter;
use parquet::errors::{ParquetError, Result};
use parquet::file::metadata::{PageIndexPolicy, ParquetMetaDataOptions, ParquetMetaDataReader};
use parquet_out::chunks::EncodedChunk;
use parquet_out::{properties, ROWS_PER_GROUP};
use rayon::prelude::*;
use schema::Table;
use std::path::Path;
use std::sync::Arc;

/// One row group of grid.parquet, encoded: its column chunks, each with its page index.
pub type GridRowGroup = Vec<EncodedChunk>;

/// How many row groups grid.parquet has over `mesh`.
pub fn grid_row_group_count(mesh: &Mesh) -> usize {
    mesh.len().div_ceil(ROWS_PER_GROUP)
}

/// The row groups `groups` (ascending) of grid.parquet, as one Parquet file holding them
/// in that order.
pub fn encode_grid_row_groups(
    schema: &Arc<Schema>,
    mesh: &Mesh,
    labelling: &Labelling,
    groups: &[usize],
) -> Result<Bytes> {
    let props = properties(schema, Table::Grid.unique_columns());
    let mut file = Vec::new();
    let mut writer = ArrowWriter::try_new(&mut file, schema.clone(), Some(props))?;
    for &g in groups {
        let start = g * ROWS_PER_GROUP;
        let ids = start..(start + ROWS_PER_GROUP).min(mesh.len());
        writer.write(&tables::grid(schema, mesh, labelling, ids)?)?;
        writer.flush()?;
    }
    writer.close()?;
    Ok(Bytes::from(file))
}

/// The row groups of a file [`encode_grid_row_groups`] wrote, in its order, each chunk
/// with its page index; refused unless each has the columns of `schema`.
pub fn read_grid_row_groups(file: &Bytes, schema: &Schema) -> Result<Vec<GridRowGroup>> {
    // Page encoding stats kept whole, not as a mask: the spliced chunks carry them.
    let options = ParquetMetaDataOptions::new().with_encoding_stats_as_mask(false);
    let metadata = ParquetMetaDataReader::new()
        .with_metadata_options(Some(options))
        .with_page_index_policy(PageIndexPolicy::Required)
        .parse_and_finish(file)?;
    metadata
        .row_groups()
        .iter()
        .enumerate()
        .map(|(g, group)| {
            if group.num_columns() != schema.fields().len() {
                return Err(ParquetError::General(format!(
                    "a grid row group of {} columns, not {}",
                    group.num_columns(),
                    schema.fields().len()
                )));
            }
            let index = metadata.page_index_for_row_group(g);
            group
                .columns()
                .iter()
                .enumerate()
                .map(|(c, chunk)| {
                    EncodedChunk::of_file_indexed(
                        file,
                        chunk,
                        index.column_index(c).cloned(),
                        index.offset_index(c).cloned(),
                    )
                })
                .collect()
        })
        .collect()
}

/// Every row group of grid.parquet over `mesh`, encoded on all threads.
pub fn grid_row_groups(
    schema: &Arc<Schema>,
    mesh: &Mesh,
    labelling: &Labelling,
) -> Result<Vec<GridRowGroup>> {
    let groups: Vec<Vec<GridRowGroup>> = (0..grid_row_group_count(mesh))
        .into_par_iter()
        .map(|g| {
            read_grid_row_groups(
                &encode_grid_row_groups(schema, mesh, labelling, &[g])?,
                schema,
            )
        })
        .collect::<Result<_>>()?;
    Ok(groups.into_iter().flatten().collect())
}

/// Writes grid.parquet at `path` (atomically, or not at all) from its row groups, in order.
pub fn write_grid(
    path: &Path,
    schema: Arc<Schema>,
    groups: Vec<GridRowGroup>,
) -> Result<(), DatasetsError> {
    let props = properties(&schema, Table::Grid.unique_columns());
    schema::output::write_atomically(path, |w| {
        let writer = ArrowWriter::try_new(w, schema.clone(), Some(props)).map_err(io_error)?;
        let (mut file, _) = writer.into_serialized_writer().map_err(io_error)?;
        for group in groups {
            let mut row_group = file.next_row_group().map_err(io_error)?;
            for chunk in group {
                chunk.append_to(&mut row_group).map_err(io_error)?;
            }
            row_group.close().map_err(io_error)?;
        }
        file.close().map_err(io_error)?;
        Ok(())
    })?;
    Ok(())
}

fn io_error(e: ParquetError) -> std::io::Error {
    std::io::Error::other(e)
}
