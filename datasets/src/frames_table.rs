//! frames.parquet as release format 4 lays it out (docs/release.md): row groups of whole
//! users, in user order, a row group closed once it holds [`ROWS_PER_GROUP`] rows. Each
//! user's frame columns are encoded once, on their own and without dictionaries
//! ([`UserFrames`]: a user part of a shard, or of a one-machine release in memory); a row
//! group is those users' pages concatenated column by column, beside `user_id`,
//! `participant_id` and `condition_id` as dictionary chunks of one run per user
//! ([`crate::chunks`]). The release and the merge of a sharded release splice the same
//! pages, and neither decodes or re-encodes a frame.

use crate::DatasetsError;
use arrow_array::RecordBatch;
use arrow_schema::Schema;
use bytes::Bytes;
use ingest::angle_series::AngleSeries;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::errors::{ParquetError, Result};
use parquet::file::metadata::ParquetMetaDataReader;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::{ColumnDescPtr, ColumnPath};
use parquet_out::angles::{angles_schema, frame_arrays};
use parquet_out::chunks::{concatenate, dictionary_chunk, EncodedChunk};
use parquet_out::{properties, ROWS_PER_GROUP};
use schema::UserId;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// The leading columns of frames.parquet, constant over a user's rows.
const USER_COLUMNS: usize = 3;

/// One user's frame columns encoded: a Parquet file of one row group (none for a take
/// without frames), every column's pages free of dictionaries.
#[derive(Debug, Clone)]
pub struct UserFrames {
    file: Bytes,
    rows: usize,
    chunks: Vec<EncodedChunk>,
}

impl UserFrames {
    /// The series' frame columns (`angles_parquet::frame_columns`), encoded.
    pub fn encode(series: &AngleSeries) -> Result<UserFrames> {
        let schema = Arc::new(angles_schema(series));
        let props = part_properties(&schema)?;
        let mut file = Vec::new();
        let mut writer = ArrowWriter::try_new(&mut file, schema.clone(), Some(props))?;
        let n = series.frames.len();
        writer.write(&RecordBatch::try_new(schema, frame_arrays(series, 0..n))?)?;
        writer.close()?;
        UserFrames::from_file(Bytes::from(file))
    }

    /// A file [`UserFrames::encode`] wrote, read back; refused when it is not one.
    pub fn from_file(file: Bytes) -> Result<UserFrames> {
        let metadata = ParquetMetaDataReader::new().parse_and_finish(&file)?;
        let groups = metadata.row_groups();
        if groups.len() > 1 {
            return Err(ParquetError::General(format!(
                "{} row groups where a user's frames are one",
                groups.len()
            )));
        }
        let (rows, chunks) = match groups.first() {
            None => (0, Vec::new()),
            Some(group) => {
                let chunks = group
                    .columns()
                    .iter()
                    .map(|c| EncodedChunk::of_file(&file, c))
                    .collect::<Result<Vec<_>>>()?;
                (group.num_rows() as usize, chunks)
            }
        };
        Ok(UserFrames { file, rows, chunks })
    }

    /// The encoded file, as a part stores it.
    pub fn file(&self) -> &Bytes {
        &self.file
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
}

/// No dictionaries (a user's dictionary page could not join another's in one chunk),
/// zstd, the frame number delta-packed, statistics per chunk.
fn part_properties(schema: &Schema) -> Result<WriterProperties> {
    let mut builder = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3)?))
        .set_created_by(format!("datagrace {}", env!("CARGO_PKG_VERSION")))
        .set_dictionary_enabled(false)
        .set_statistics_enabled(EnabledStatistics::Chunk);
    if schema.field_with_name("frame").is_ok() {
        builder =
            builder.set_column_encoding(ColumnPath::from("frame"), Encoding::DELTA_BINARY_PACKED);
    }
    Ok(builder.build())
}

/// Writes frames.parquet at `path` (atomically, or not at all) from every user's encoded
/// frames, in the order given.
pub fn write_frames(
    path: &Path,
    schema: Arc<Schema>,
    users: &[(&UserId, &UserFrames)],
) -> Result<(), DatasetsError> {
    let props = properties(&schema, &[]);
    schema::output::write_atomically(path, |w| {
        let writer = ArrowWriter::try_new(w, schema.clone(), Some(props)).map_err(io_error)?;
        let (mut file, _) = writer.into_serialized_writer().map_err(io_error)?;
        for group in row_groups(users) {
            append_group(&mut file, group).map_err(io_error)?;
        }
        file.close().map_err(io_error)?;
        Ok(())
    })?;
    Ok(())
}

/// The users cut into row groups: each closed once it holds [`ROWS_PER_GROUP`] rows.
type Users<'a, 'u> = &'a [(&'u UserId, &'u UserFrames)];

fn row_groups<'a, 'u>(users: Users<'a, 'u>) -> Vec<Users<'a, 'u>> {
    let mut groups = Vec::new();
    let (mut start, mut rows) = (0, 0);
    for (i, (_, frames)) in users.iter().enumerate() {
        rows += frames.rows;
        if rows >= ROWS_PER_GROUP {
            groups.push(&users[start..=i]);
            (start, rows) = (i + 1, 0);
        }
    }
    if rows > 0 {
        groups.push(&users[start..]);
    }
    groups
}

fn append_group<W: Write + Send>(
    file: &mut SerializedFileWriter<W>,
    users: &[(&UserId, &UserFrames)],
) -> Result<()> {
    let users: Vec<&(&UserId, &UserFrames)> = users.iter().filter(|(_, f)| f.rows > 0).collect();
    let descr = file.schema_descr();
    let columns: Vec<ColumnDescPtr> = (0..descr.num_columns()).map(|c| descr.column(c)).collect();
    let mut group = file.next_row_group()?;
    let text: [fn(&UserId) -> String; USER_COLUMNS] = [
        |u| u.to_string(),
        |u| u.participant.0.clone(),
        |u| u.condition.0.clone(),
    ];
    let (id_columns, frame_columns) = columns.split_at(USER_COLUMNS);
    for (descr, value) in id_columns.iter().zip(text) {
        let values: Vec<String> = users.iter().map(|(u, _)| value(u)).collect();
        let runs: Vec<(&str, usize)> = values
            .iter()
            .zip(&users)
            .map(|(v, (_, f))| (v.as_str(), f.rows))
            .collect();
        dictionary_chunk(descr, &runs)?.append_to(&mut group)?;
    }
    for (c, descr) in frame_columns.iter().enumerate() {
        let chunks: Vec<&EncodedChunk> = users
            .iter()
            .map(|(u, f)| {
                f.chunks.get(c).ok_or_else(|| {
                    ParquetError::General(format!("{u}'s frames lack column {}", descr.path()))
                })
            })
            .collect::<Result<_>>()?;
        concatenate(descr, &chunks)?.append_to(&mut group)?;
    }
    group.close()?;
    Ok(())
}

fn io_error(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(e.to_string())
}
