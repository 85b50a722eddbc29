//! Parquet column chunks built whole and spliced into row groups, for the tables whose
//! row groups are assembled from per-user pieces (labels.parquet, frames.parquet):
//! - a text column whose value is constant over each user's rows is a dictionary page of
//!   the distinct values and one data page of RLE runs, one run per user
//!   ([`dictionary_chunk`]);
//! - a number column whose value is constant over a row group (a user's σ in the wide
//!   export) is a one-entry dictionary and one RLE run, or one run of nulls
//!   ([`constant_f64_chunk`]);
//! - a column encoded without a dictionary is a run of self-contained data pages, so the
//!   chunks of several users' rows concatenate into one chunk ([`concatenate`]).

use bytes::Bytes;
use parquet::basic::{Compression, Encoding, PageType};
use parquet::column::page::{CompressedPage, Page, PageWriteSpec, PageWriter};
use parquet::column::writer::ColumnCloseResult;
use parquet::data_type::ByteArray;
use parquet::errors::{ParquetError, Result};
use parquet::file::metadata::ColumnChunkMetaData;
use parquet::file::page_index::column_index::ColumnIndexMetaData;
use parquet::file::page_index::offset_index::OffsetIndexMetaData;
use parquet::file::statistics::{Statistics, ValueStatistics};
use parquet::file::writer::{SerializedPageWriter, SerializedRowGroupWriter, TrackedWrite};
use parquet::schema::types::ColumnDescPtr;
use std::io::Write;

/// A column chunk ready to splice into a row group: its pages' bytes and its metadata,
/// with offsets relative to the start of `bytes`.
#[derive(Clone, Debug)]
pub struct EncodedChunk {
    pub(crate) bytes: Bytes,
    pub(crate) close: ColumnCloseResult,
}

impl EncodedChunk {
    /// The chunk a column writer wrote into `bytes`, and what it said when closed.
    pub fn new(bytes: Bytes, close: ColumnCloseResult) -> EncodedChunk {
        EncodedChunk { bytes, close }
    }

    /// A chunk of another Parquet file, `file` its whole bytes and `metadata` its footer's
    /// entry: the same pages, to splice elsewhere. Its page index is left behind.
    pub fn of_file(file: &Bytes, metadata: &ColumnChunkMetaData) -> Result<EncodedChunk> {
        EncodedChunk::of_file_indexed(file, metadata, None, None)
    }

    /// [`EncodedChunk::of_file`] with the chunk's page index as the file holds it, spliced
    /// with the pages (its page offsets follow them).
    pub fn of_file_indexed(
        file: &Bytes,
        metadata: &ColumnChunkMetaData,
        column_index: Option<ColumnIndexMetaData>,
        mut offset_index: Option<OffsetIndexMetaData>,
    ) -> Result<EncodedChunk> {
        let (start, length) = metadata.byte_range();
        let end = start
            .checked_add(length)
            .filter(|&end| end <= file.len() as u64)
            .ok_or_else(|| ParquetError::General("a column chunk runs past its file".into()))?;
        let rebase = |offset: i64| offset - start as i64;
        let rebased = metadata
            .clone()
            .into_builder()
            .set_data_page_offset(rebase(metadata.data_page_offset()))
            .set_dictionary_page_offset(metadata.dictionary_page_offset().map(rebase))
            .set_index_page_offset(None)
            .set_offset_index_offset(None)
            .set_offset_index_length(None)
            .set_column_index_offset(None)
            .set_column_index_length(None)
            .set_bloom_filter_offset(None)
            .set_bloom_filter_length(None)
            .build()?;
        if let Some(index) = offset_index.as_mut() {
            for page in &mut index.page_locations {
                page.offset = rebase(page.offset);
            }
        }
        let mut close = close_result(rebased, length);
        (close.column_index, close.offset_index) = (column_index, offset_index);
        Ok(EncodedChunk {
            bytes: file.slice(start as usize..end as usize),
            close,
        })
    }

    pub fn metadata(&self) -> &ColumnChunkMetaData {
        &self.close.metadata
    }

    pub fn append_to<W: Write + Send>(
        self,
        row_group: &mut SerializedRowGroupWriter<W>,
    ) -> Result<()> {
        row_group.append_column(&self.bytes, self.close)
    }
}

fn close_result(metadata: ColumnChunkMetaData, bytes: u64) -> ColumnCloseResult {
    ColumnCloseResult {
        bytes_written: bytes,
        rows_written: metadata.num_values() as u64,
        metadata,
        bloom_filter: None,
        column_index: None,
        offset_index: None,
    }
}

/// A text column of runs of one value each: `runs` in row order, `(value, rows)`. Its
/// dictionary holds the distinct values in order of first appearance.
pub fn dictionary_chunk(descr: &ColumnDescPtr, runs: &[(&str, usize)]) -> Result<EncodedChunk> {
    let mut distinct: Vec<&str> = Vec::new();
    let mut indices = Vec::with_capacity(runs.len());
    for (value, _) in runs {
        let index = distinct.iter().position(|d| d == value).unwrap_or_else(|| {
            distinct.push(value);
            distinct.len() - 1
        });
        indices.push(index as u64);
    }
    let mut dictionary = Vec::new();
    for value in &distinct {
        dictionary.extend_from_slice(&(value.len() as u32).to_le_bytes());
        dictionary.extend_from_slice(value.as_bytes());
    }
    let dictionary = Page::DictionaryPage {
        buf: Bytes::from(dictionary),
        num_values: distinct.len() as u32,
        encoding: Encoding::PLAIN,
        is_sorted: false,
    };
    let bit_width = 64 - (distinct.len().max(1) as u64 - 1).leading_zeros();
    let value_bytes = bit_width.div_ceil(8) as usize;
    // The bit width, then one RLE run per user: ULEB128(rows << 1) and the index.
    let mut data = vec![bit_width as u8];
    for ((_, rows), index) in runs.iter().zip(&indices) {
        uleb128(&mut data, (*rows as u64) << 1);
        data.extend_from_slice(&index.to_le_bytes()[..value_bytes]);
    }
    let rows: usize = runs.iter().map(|(_, n)| n).sum();
    let (min, max) = (distinct.iter().min(), distinct.iter().max());
    let value = |v: Option<&&str>| v.map(|v| ByteArray::from(v.as_bytes().to_vec()));
    let statistics = Statistics::byte_array(value(min), value(max), None, Some(0), false);
    let unencoded: usize = runs.iter().map(|(v, n)| v.len() * n).sum();
    let chunk = ChunkBuilder::new(descr, Compression::UNCOMPRESSED);
    dictionary_encoded(
        chunk,
        dictionary,
        data,
        rows,
        statistics,
        Some(unencoded as i64),
    )
}

/// A chunk of its dictionary page and one data page of dictionary indices, uncompressed.
fn dictionary_encoded(
    chunk: ChunkBuilder,
    dictionary: Page,
    data: Vec<u8>,
    rows: usize,
    statistics: Statistics,
    unencoded_bytes: Option<i64>,
) -> Result<EncodedChunk> {
    chunk
        .page(dictionary, None)?
        .page(data_page(data, rows, Encoding::RLE_DICTIONARY), None)?
        .finish(
            rows,
            &[Encoding::PLAIN, Encoding::RLE, Encoding::RLE_DICTIONARY],
            statistics,
            unencoded_bytes,
        )
}

/// A nullable DOUBLE column holding `value` on each of its `rows` (a null on each if
/// `None`): definition levels as one RLE run, and for a value a one-entry dictionary and
/// one run of index 0 (bit width 0), so no value is hashed or repeated.
pub fn constant_f64_chunk(
    descr: &ColumnDescPtr,
    value: Option<f64>,
    rows: usize,
) -> Result<EncodedChunk> {
    let double = descr.physical_type() == parquet::basic::Type::DOUBLE;
    if !double || descr.max_def_level() != 1 || descr.max_rep_level() != 0 {
        return Err(ParquetError::General(format!(
            "column {} is not a nullable top-level DOUBLE column",
            descr.path()
        )));
    }
    // Definition levels (bit width 1): their byte length, then one run of 1s or 0s.
    let mut levels = Vec::new();
    uleb128(&mut levels, (rows as u64) << 1);
    levels.push(u8::from(value.is_some()));
    let mut data = (levels.len() as u32).to_le_bytes().to_vec();
    data.extend_from_slice(&levels);
    let chunk = ChunkBuilder::new(descr, Compression::UNCOMPRESSED);
    let Some(v) = value else {
        let statistics = Statistics::double(None, None, None, Some(rows as u64), false);
        return chunk
            .page(data_page(data, rows, Encoding::PLAIN), None)?
            .finish(rows, &[Encoding::PLAIN, Encoding::RLE], statistics, None);
    };
    let dictionary = Page::DictionaryPage {
        buf: Bytes::from(v.to_le_bytes().to_vec()),
        num_values: 1,
        encoding: Encoding::PLAIN,
        is_sorted: false,
    };
    data.push(0);
    uleb128(&mut data, (rows as u64) << 1);
    // A zero's statistics span both signs, as parquet's own writer keeps them.
    let (min, max) = if v == 0.0 { (-0.0, 0.0) } else { (v, v) };
    let statistics = Statistics::double(Some(min), Some(max), None, Some(0), false);
    dictionary_encoded(chunk, dictionary, data, rows, statistics, None)
}

fn uleb128(out: &mut Vec<u8>, mut value: u64) {
    while value >= 0x80 {
        out.push((value as u8) | 0x80);
        value >>= 7;
    }
    out.push(value as u8);
}

/// The chunks of one column, each of data pages only, as one chunk of all their pages in
/// order; its statistics are theirs combined.
pub fn concatenate(descr: &ColumnDescPtr, chunks: &[&EncodedChunk]) -> Result<EncodedChunk> {
    let Some(first) = chunks.first() else {
        return Err(ParquetError::General("no chunk to concatenate".into()));
    };
    let mut bytes = Vec::with_capacity(chunks.iter().map(|c| c.bytes.len()).sum());
    let mut encodings: Vec<Encoding> = Vec::new();
    let (mut values, mut compressed, mut uncompressed) = (0i64, 0i64, 0i64);
    for chunk in chunks {
        let m = chunk.metadata();
        let (of, to) = (m.column_descr(), descr.as_ref());
        if of.path() != to.path()
            || of.physical_type() != to.physical_type()
            || of.max_def_level() != to.max_def_level()
        {
            return Err(ParquetError::General(format!(
                "a chunk of column {} is not of column {}",
                of.path(),
                to.path()
            )));
        }
        if m.dictionary_page_offset().is_some() || m.compression() != first.metadata().compression()
        {
            return Err(ParquetError::General(format!(
                "column {}: only chunks of data pages alike in compression concatenate",
                descr.path()
            )));
        }
        bytes.extend_from_slice(&chunk.bytes);
        for e in m.encodings() {
            if !encodings.contains(&e) {
                encodings.push(e);
            }
        }
        values += m.num_values();
        compressed += m.compressed_size();
        uncompressed += m.uncompressed_size();
    }
    encodings.sort_by_key(|e| *e as i32);
    let statistics = combined(chunks.iter().map(|c| c.metadata().statistics()))?;
    let mut metadata = ColumnChunkMetaData::builder(descr.clone())
        .set_compression(first.metadata().compression())
        .set_encodings(encodings)
        .set_num_values(values)
        .set_total_compressed_size(compressed)
        .set_total_uncompressed_size(uncompressed)
        .set_data_page_offset(0);
    if let Some(statistics) = statistics {
        metadata = metadata.set_statistics(statistics);
    }
    let metadata = metadata.build()?;
    let length = bytes.len() as u64;
    Ok(EncodedChunk {
        bytes: Bytes::from(bytes),
        close: close_result(metadata, length),
    })
}

/// The statistics of the chunks' rows together: the least minimum, the greatest maximum
/// (the first of equals) and the nulls summed; none unless every chunk has them.
fn combined<'a>(stats: impl Iterator<Item = Option<&'a Statistics>>) -> Result<Option<Statistics>> {
    let stats: Option<Vec<&Statistics>> = stats.collect();
    let Some(stats) = stats else { return Ok(None) };
    let nulls: Option<u64> = stats.iter().map(|s| s.null_count_opt()).sum();
    macro_rules! fold {
        ($variant:ident, $make:path) => {{
            let typed: Option<Vec<&ValueStatistics<_>>> = stats
                .iter()
                .map(|s| match s {
                    Statistics::$variant(v) => Some(v),
                    _ => None,
                })
                .collect();
            let typed = typed.ok_or_else(|| {
                ParquetError::General("chunks of one column with statistics of two types".into())
            })?;
            let least = |a: Option<_>, b: Option<_>| match (a, b) {
                (Some(a), Some(b)) => Some(if b < a { b } else { a }),
                (a, b) => a.or(b),
            };
            let greatest = |a: Option<_>, b: Option<_>| match (a, b) {
                (Some(a), Some(b)) => Some(if b > a { b } else { a }),
                (a, b) => a.or(b),
            };
            let min = typed.iter().map(|v| v.min_opt().copied()).fold(None, least);
            let max = typed
                .iter()
                .map(|v| v.max_opt().copied())
                .fold(None, greatest);
            $make(min, max, None, nulls, false)
        }};
    }
    Ok(Some(match stats.first() {
        Some(Statistics::Int64(_)) => fold!(Int64, Statistics::int64),
        Some(Statistics::Int32(_)) => fold!(Int32, Statistics::int32),
        Some(Statistics::Double(_)) => fold!(Double, Statistics::double),
        Some(Statistics::Boolean(_)) => fold!(Boolean, Statistics::boolean),
        _ => return Ok(None),
    }))
}

pub fn data_page(buf: Vec<u8>, rows: usize, encoding: Encoding) -> Page {
    Page::DataPage {
        buf: Bytes::from(buf),
        num_values: rows as u32,
        encoding,
        def_level_encoding: Encoding::RLE,
        rep_level_encoding: Encoding::RLE,
        statistics: None,
    }
}

/// A column chunk written page by page through parquet's page writer (which serialises
/// the page headers), its metadata summed from the pages.
pub struct ChunkBuilder<'d> {
    descr: &'d ColumnDescPtr,
    codec: Compression,
    sink: TrackedWrite<Vec<u8>>,
    specs: Vec<PageWriteSpec>,
}

impl<'d> ChunkBuilder<'d> {
    pub fn new(descr: &'d ColumnDescPtr, codec: Compression) -> Self {
        ChunkBuilder {
            descr,
            codec,
            sink: TrackedWrite::new(Vec::new()),
            specs: Vec::new(),
        }
    }

    /// Appends `page`, whose buffer is `uncompressed` bytes before compression (`None`:
    /// stored as it is).
    pub fn page(mut self, page: Page, uncompressed: Option<usize>) -> Result<Self> {
        let size = uncompressed.unwrap_or(page.buffer().len());
        let spec = SerializedPageWriter::new(&mut self.sink)
            .write_page(CompressedPage::new(page, size))?;
        self.specs.push(spec);
        Ok(self)
    }

    pub fn finish(
        self,
        rows: usize,
        encodings: &[Encoding],
        statistics: Statistics,
        unencoded_bytes: Option<i64>,
    ) -> Result<EncodedChunk> {
        let is_dictionary = |s: &PageWriteSpec| s.page_type == PageType::DICTIONARY_PAGE;
        let first_data = self
            .specs
            .iter()
            .find(|s| !is_dictionary(s))
            .map_or(0, |s| s.offset as i64);
        let dictionary = self
            .specs
            .iter()
            .find(|s| is_dictionary(s))
            .map(|s| s.offset as i64);
        let metadata = ColumnChunkMetaData::builder(self.descr.clone())
            .set_compression(self.codec)
            .set_encodings(encodings.to_vec())
            .set_num_values(rows as i64)
            .set_total_compressed_size(self.specs.iter().map(|s| s.compressed_size as i64).sum())
            .set_total_uncompressed_size(
                self.specs.iter().map(|s| s.uncompressed_size as i64).sum(),
            )
            .set_data_page_offset(first_data)
            .set_dictionary_page_offset(dictionary)
            .set_statistics(statistics)
            .set_unencoded_byte_array_data_bytes(unencoded_bytes)
            .build()?;
        let bytes = Bytes::from(self.sink.into_inner()?);
        let length = bytes.len() as u64;
        Ok(EncodedChunk {
            close: close_result(metadata, length),
            bytes,
        })
    }
}
