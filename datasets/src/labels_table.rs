//! labels.parquet as release format 3 lays it out (docs/release.md): one row group per
//! user, in user order, each holding the user's label at every Θ_union point in grid_id
//! order. Every row group's column chunks are built whole instead of encoded row by row:
//! - `user_id` is one value for the whole row group: a one-entry dictionary page and one
//!   data page holding a single RLE run of index 0 (bit width 0);
//! - `grid_id` is the same Θ_union for every user: encoded once (delta binary packed, zstd,
//!   with its page index) and the same bytes spliced into every row group;
//! - `label` is the user's bits as they are: Parquet's PLAIN booleans are bit-packed least
//!   significant bit first, Arrow's and [`UserLabels`]' layout, so a page is a slice of the
//!   bits, zstd-compressed.
//!
//! Any Parquet reader reads the result as the three typed columns of `Table::Labels`.

use crate::DatasetsError;
use arrow_schema::Schema;
use bytes::Bytes;
use from::labels::{Labelling, UserLabels};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::column::writer::{get_column_writer, ColumnWriter};
use parquet::errors::{ParquetError, Result};
use parquet::file::metadata::ParquetMetaDataReader;
use parquet::file::properties::WriterProperties;
use parquet::file::statistics::Statistics;
use parquet::file::writer::{SerializedFileWriter, SerializedPageWriter, TrackedWrite};
use parquet::schema::types::ColumnDescPtr;
use parquet_out::chunks::{data_page, dictionary_chunk, ChunkBuilder, EncodedChunk};
use rayon::prelude::*;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// Labels in one data page of the `label` column at most (a multiple of 8, so that a page
/// is a whole number of bytes of the bits): 128 KiB of bits.
const LABEL_PAGE_ROWS: usize = 1 << 20;
const ZSTD_LEVEL: i32 = 3;
/// Row groups encoded side by side before they are appended in order.
const ENCODED_TOGETHER: usize = 16;

/// One user's row group, encoded: its `user_id` and `label` chunks (the `grid_id` chunk is
/// the table's).
pub struct UserRowGroup {
    user_id: EncodedChunk,
    label: EncodedChunk,
}

/// The three columns' descriptors and the Θ_union chunk every row group shares.
pub struct LabelsLayout {
    columns: [ColumnDescPtr; 3],
    label: arrow_schema::FieldRef,
    grid_id: EncodedChunk,
    rows: usize,
}

impl LabelsLayout {
    /// The layout of `Table::Labels` over Θ_union (`union`, ascending mesh point ids).
    pub fn new(schema: &Schema, union: &[u32]) -> Result<LabelsLayout> {
        let writer = ArrowWriter::try_new(std::io::sink(), Arc::new(schema.clone()), None)?;
        let (file, _) = writer.into_serialized_writer()?;
        let descr = file.schema_descr();
        if descr.num_columns() != 3 {
            return Err(ParquetError::General(format!(
                "the labels table has {} columns, not user_id, grid_id, label",
                descr.num_columns()
            )));
        }
        let columns = [descr.column(0), descr.column(1), descr.column(2)];
        let grid_id = grid_id_chunk(&columns[1], union)?;
        Ok(LabelsLayout {
            columns,
            label: schema.fields()[2].clone(),
            grid_id,
            rows: union.len(),
        })
    }

    /// One user's `label` chunk. `labels` holds one bit per Θ_union point.
    pub fn label_chunk(&self, user: &str, labels: &UserLabels) -> Result<EncodedChunk> {
        if labels.len() != self.rows {
            return Err(ParquetError::General(format!(
                "{user} has {} labels for {} Θ_union points",
                labels.len(),
                self.rows
            )));
        }
        label_chunk(&self.columns[2], labels)
    }

    /// One user's row group around its `label` chunk ([`LabelsLayout::label_chunk`], here
    /// or in a labels shard).
    pub fn user_row_group(&self, user: &str, label: EncodedChunk) -> Result<UserRowGroup> {
        let rows = label.metadata().num_values();
        if rows != self.rows as i64 || label.metadata().column_descr() != self.columns[2].as_ref() {
            return Err(ParquetError::General(format!(
                "{user}'s label chunk holds {rows} labels of column {}, not {} of label",
                label.metadata().column_descr().path(),
                self.rows
            )));
        }
        Ok(UserRowGroup {
            user_id: dictionary_chunk(&self.columns[0], &[(user, self.rows)])?,
            label,
        })
    }

    /// A labels shard's file of its users' `label` chunks: a Parquet file of the one
    /// column `label`, one row group per user in user order, whose pages the merge splices.
    pub fn label_chunks_file(&self, chunks: Vec<EncodedChunk>) -> Result<Vec<u8>> {
        let schema = Arc::new(Schema::new(vec![self.label.clone()]));
        let mut bytes = Vec::new();
        let writer = ArrowWriter::try_new(&mut bytes, schema, None)?;
        let (mut file, _) = writer.into_serialized_writer()?;
        for chunk in chunks {
            let mut row_group = file.next_row_group()?;
            chunk.append_to(&mut row_group)?;
            row_group.close()?;
        }
        file.close()?;
        Ok(bytes)
    }
}

/// Θ_union told apart from any other: its number of points and the SHA-256 of their mesh
/// ids (little-endian u32, ascending).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct UnionIdentity {
    pub points: usize,
    pub sha256: String,
}

impl UnionIdentity {
    pub fn of(labelling: &Labelling) -> UnionIdentity {
        let ids: Vec<u8> = labelling
            .union
            .iter()
            .flat_map(|id| id.to_le_bytes())
            .collect();
        UnionIdentity {
            points: labelling.union.len(),
            sha256: schema::digest::bytes_sha256(&ids),
        }
    }
}

/// The `label` chunks of a file [`write_label_chunks`] wrote, in its order.
pub fn read_label_chunks(file: &Bytes) -> Result<Vec<EncodedChunk>> {
    let metadata = ParquetMetaDataReader::new().parse_and_finish(file)?;
    metadata
        .row_groups()
        .iter()
        .map(|group| match group.columns() {
            [label] => EncodedChunk::of_file(file, label),
            other => Err(ParquetError::General(format!(
                "a row group of {} columns where a labels shard's holds only label",
                other.len()
            ))),
        })
        .collect()
}

/// Writes labels.parquet at `path` (atomically, or not at all): one row group per user of
/// `users`, made by `row_group`, [`ENCODED_TOGETHER`] at a time on all threads and
/// appended in order.
pub fn write_labels<U: Sync>(
    path: &Path,
    schema: Arc<Schema>,
    layout: &LabelsLayout,
    props: WriterProperties,
    users: &[U],
    row_group: impl Fn(&U) -> Result<UserRowGroup, DatasetsError> + Sync,
) -> Result<(), DatasetsError> {
    let mut refused = None;
    let written = schema::output::write_atomically(path, |w| {
        let writer = ArrowWriter::try_new(w, schema.clone(), Some(props)).map_err(io_error)?;
        let (mut file, _) = writer.into_serialized_writer().map_err(io_error)?;
        for chunk in users.chunks(ENCODED_TOGETHER) {
            let groups = chunk.par_iter().map(&row_group).collect();
            let groups: Vec<UserRowGroup> = match groups {
                Ok(groups) => groups,
                Err(e) => {
                    refused = Some(e);
                    return Err(std::io::Error::other("a row group could not be made"));
                }
            };
            for group in groups {
                append(&mut file, layout, group).map_err(io_error)?;
            }
        }
        file.close().map_err(io_error)?;
        Ok(())
    });
    match refused {
        Some(e) => Err(e),
        None => Ok(written?),
    }
}

fn append<W: Write + Send>(
    file: &mut SerializedFileWriter<W>,
    layout: &LabelsLayout,
    group: UserRowGroup,
) -> Result<()> {
    let mut row_group = file.next_row_group()?;
    for chunk in [group.user_id, layout.grid_id.clone(), group.label] {
        chunk.append_to(&mut row_group)?;
    }
    row_group.close()?;
    Ok(())
}

fn io_error(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// Θ_union as the `grid_id` chunk, through parquet's own column writer: the release's
/// zstd, delta binary packing and page index.
fn grid_id_chunk(descr: &ColumnDescPtr, union: &[u32]) -> Result<EncodedChunk> {
    let props = Arc::new(
        WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::try_new(ZSTD_LEVEL)?))
            .set_dictionary_enabled(false)
            .set_encoding(Encoding::DELTA_BINARY_PACKED)
            .build(),
    );
    let mut sink = TrackedWrite::new(Vec::new());
    let close = {
        let pages = Box::new(SerializedPageWriter::new(&mut sink));
        let ColumnWriter::Int32ColumnWriter(mut writer) =
            get_column_writer(descr.clone(), props, pages)
        else {
            return Err(ParquetError::General(
                "grid_id is not stored as INT32".to_string(),
            ));
        };
        // UINT_32 is stored in INT32's bits.
        let ids: Vec<i32> = union.iter().map(|&id| id as i32).collect();
        writer.write_batch(&ids, None, None)?;
        writer.close()?
    };
    Ok(EncodedChunk::new(Bytes::from(sink.into_inner()?), close))
}

/// The user's bits as PLAIN boolean pages, zstd-compressed.
fn label_chunk(descr: &ColumnDescPtr, labels: &UserLabels) -> Result<EncodedChunk> {
    let rows = labels.len();
    let bytes: Vec<u8> = labels
        .words()
        .iter()
        .flat_map(|w| w.to_le_bytes())
        .take(rows.div_ceil(8))
        .collect();
    let codec = Compression::ZSTD(ZstdLevel::try_new(ZSTD_LEVEL)?);
    let mut chunk = ChunkBuilder::new(descr, codec);
    for (k, plain) in bytes.chunks(LABEL_PAGE_ROWS / 8).enumerate() {
        let page_rows = (rows - k * LABEL_PAGE_ROWS).min(LABEL_PAGE_ROWS);
        let compressed = zstd::bulk::compress(plain, ZSTD_LEVEL)?;
        chunk = chunk.page(
            data_page(compressed, page_rows, Encoding::PLAIN),
            Some(plain.len()),
        )?;
    }
    let (any_inside, any_outside) = (labels.count_inside() > 0, labels.count_inside() < rows);
    let statistics = Statistics::boolean(
        (rows > 0).then_some(!any_outside),
        (rows > 0).then_some(any_inside),
        None,
        Some(0),
        false,
    );
    chunk.finish(rows, &[Encoding::PLAIN, Encoding::RLE], statistics, None)
}
