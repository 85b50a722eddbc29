//! Parquet row groups encoded on all threads, to the bytes `ArrowWriter` writes.
//!
//! `ArrowWriter` cuts the batches into row groups of `max_row_group_row_count` rows and
//! writes each slice of a batch to every column's writer in turn. The column writers are
//! independent: any schedule that gives each (row group, column) writer the same slices
//! in the same order gives the same column chunks, appended in order. Two schedules:
//! - narrow rows (a row group's input under [`HELD_GROUP_BYTES`], as labels.parquet's
//!   three columns): whole row groups are held, one per thread, and encoded side by side;
//! - wide rows (frames, the wide export): the open row group's columns are written in
//!   parallel as each batch arrives, so only the batches in hand are held, as with
//!   `ArrowWriter`.

use arrow_array::RecordBatch;
use arrow_schema::Schema;
use parquet::arrow::arrow_writer::{
    compute_leaves, ArrowColumnChunk, ArrowColumnWriter, ArrowLeafColumn,
    ArrowRowGroupWriterFactory,
};
use parquet::errors::{ParquetError, Result};
use parquet::file::writer::SerializedFileWriter;
use rayon::prelude::*;
use std::io::Write;

/// A row group's input held whole to be encoded beside others, at most.
pub const HELD_GROUP_BYTES: usize = 16 << 20;

pub struct RowGroupWriter<'s, W: Write + Send> {
    file: SerializedFileWriter<W>,
    factory: ArrowRowGroupWriterFactory,
    schema: &'s Schema,
    rows_per_group: usize,
    schedule: Option<Schedule>,
    /// Rows given to the row group being filled.
    filling_rows: usize,
}

#[derive(Debug)]
enum Schedule {
    /// Complete row groups waiting, as their slices, and the one being filled.
    Held {
        full: Vec<Vec<RecordBatch>>,
        filling: Vec<RecordBatch>,
    },
    /// The open row group's column writers (none before its first rows).
    Streamed { writers: Vec<ArrowColumnWriter> },
}

impl Schedule {
    /// Held when a row group of rows like the first batch's fits [`HELD_GROUP_BYTES`].
    fn for_rows(first: &RecordBatch, rows_per_group: usize) -> Schedule {
        let row_bytes = first.get_array_memory_size() / first.num_rows().max(1);
        if row_bytes.saturating_mul(rows_per_group) <= HELD_GROUP_BYTES {
            Schedule::Held {
                full: Vec::new(),
                filling: Vec::new(),
            }
        } else {
            Schedule::Streamed {
                writers: Vec::new(),
            }
        }
    }
}

impl<'s, W: Write + Send> RowGroupWriter<'s, W> {
    pub fn new(
        file: SerializedFileWriter<W>,
        factory: ArrowRowGroupWriterFactory,
        schema: &'s Schema,
        rows_per_group: usize,
    ) -> Self {
        RowGroupWriter {
            file,
            factory,
            schema,
            rows_per_group,
            schedule: None,
            filling_rows: 0,
        }
    }

    pub fn write(&mut self, mut rest: RecordBatch) -> Result<()> {
        if rest.num_columns() != self.schema.fields().len() {
            return Err(ParquetError::General(format!(
                "a batch of {} columns for a table of {}",
                rest.num_columns(),
                self.schema.fields().len()
            )));
        }
        if self.schedule.is_none() && rest.num_rows() > 0 {
            self.schedule = Some(Schedule::for_rows(&rest, self.rows_per_group));
        }
        while rest.num_rows() > 0 {
            let take = rest.num_rows().min(self.rows_per_group - self.filling_rows);
            self.add_slice(rest.slice(0, take))?;
            self.filling_rows += take;
            rest = rest.slice(take, rest.num_rows() - take);
            if self.filling_rows == self.rows_per_group {
                self.end_group()?;
                self.filling_rows = 0;
            }
        }
        Ok(())
    }

    /// Writes what is left and the footer.
    pub fn close(mut self) -> Result<()> {
        if self.filling_rows > 0 {
            self.end_group()?;
        }
        if let Some(Schedule::Held { full, .. }) = &mut self.schedule {
            let groups = std::mem::take(full);
            self.encode_held(groups)?;
        }
        self.file.close()?;
        Ok(())
    }

    fn add_slice(&mut self, slice: RecordBatch) -> Result<()> {
        match self.schedule.as_mut() {
            None => {}
            Some(Schedule::Held { filling, .. }) => filling.push(slice),
            Some(Schedule::Streamed { writers }) => {
                if writers.is_empty() {
                    *writers = self
                        .factory
                        .create_column_writers(self.file.flushed_row_groups().len())?;
                }
                let leaves = leaves_of(self.schema, &slice)?;
                check_leaves(writers.len(), leaves.len())?;
                writers
                    .par_iter_mut()
                    .zip(leaves.par_iter())
                    .try_for_each(|(writer, leaf)| writer.write(leaf))?;
            }
        }
        Ok(())
    }

    fn end_group(&mut self) -> Result<()> {
        match self.schedule.as_mut() {
            Some(Schedule::Held { full, filling }) => {
                full.push(std::mem::take(filling));
                if full.len() >= rayon::current_num_threads() {
                    let groups = std::mem::take(full);
                    self.encode_held(groups)?;
                }
                Ok(())
            }
            Some(Schedule::Streamed { writers }) => {
                let chunks = std::mem::take(writers)
                    .into_par_iter()
                    .map(ArrowColumnWriter::close)
                    .collect::<Result<Vec<_>>>()?;
                self.append(chunks)
            }
            None => Ok(()),
        }
    }

    /// Held row groups encoded one per thread, appended in order.
    fn encode_held(&mut self, groups: Vec<Vec<RecordBatch>>) -> Result<()> {
        let first = self.file.flushed_row_groups().len();
        let encoded: Vec<Result<Vec<ArrowColumnChunk>>> = groups
            .par_iter()
            .enumerate()
            .map(|(k, slices)| encode_group(&self.factory, self.schema, first + k, slices))
            .collect();
        for chunks in encoded {
            self.append(chunks?)?;
        }
        Ok(())
    }

    fn append(&mut self, chunks: Vec<ArrowColumnChunk>) -> Result<()> {
        let mut row_group = self.file.next_row_group()?;
        for chunk in chunks {
            chunk.append_to_row_group(&mut row_group)?;
        }
        row_group.close()?;
        Ok(())
    }
}

/// One row group's column chunks: each column written the group's slices in order.
fn encode_group(
    factory: &ArrowRowGroupWriterFactory,
    schema: &Schema,
    index: usize,
    slices: &[RecordBatch],
) -> Result<Vec<ArrowColumnChunk>> {
    let mut writers = factory.create_column_writers(index)?;
    for slice in slices {
        let leaves = leaves_of(schema, slice)?;
        check_leaves(writers.len(), leaves.len())?;
        for (writer, leaf) in writers.iter_mut().zip(&leaves) {
            writer.write(leaf)?;
        }
    }
    writers.into_iter().map(ArrowColumnWriter::close).collect()
}

/// The slice's Parquet leaf columns, in schema order.
fn leaves_of(schema: &Schema, slice: &RecordBatch) -> Result<Vec<ArrowLeafColumn>> {
    let mut leaves = Vec::new();
    for (field, column) in schema.fields().iter().zip(slice.columns()) {
        leaves.extend(compute_leaves(field, column)?);
    }
    Ok(leaves)
}

fn check_leaves(writers: usize, leaves: usize) -> Result<()> {
    if writers == leaves {
        Ok(())
    } else {
        Err(ParquetError::General(format!(
            "{leaves} leaf columns for {writers} column writers"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt32Array};
    use arrow_schema::{DataType, Field};
    use parquet::arrow::ArrowWriter;
    use parquet::file::properties::WriterProperties;
    use std::sync::Arc;

    /// `columns` columns of `rows` rows, cut into batches of varied sizes.
    fn batches(columns: usize, rows: usize) -> (Arc<Schema>, Vec<RecordBatch>) {
        let mut fields = vec![
            Field::new("user_id", DataType::Utf8, false),
            Field::new("grid_id", DataType::UInt32, false),
            Field::new("label", DataType::Boolean, true),
        ];
        fields.extend((3..columns).map(|c| Field::new(format!("x{c}"), DataType::Float64, true)));
        let schema = Arc::new(Schema::new(fields));
        let mut out = Vec::new();
        let mut start = 0;
        for size in [1usize, 999, 4096, 70_000, 3].iter().cycle() {
            if start >= rows {
                break;
            }
            let n = (*size).min(rows - start);
            let range = start..start + n;
            let mut cols: Vec<ArrayRef> = vec![
                Arc::new(StringArray::from_iter_values(
                    range.clone().map(|i| format!("P{:02}-C1", i / 20_000)),
                )),
                Arc::new(UInt32Array::from_iter_values(
                    range.clone().map(|i| (i * 7) as u32),
                )),
                Arc::new(BooleanArray::from_iter(
                    range.clone().map(|i| (i % 5 != 0).then_some(i % 3 == 0)),
                )),
            ];
            for c in 3..columns {
                cols.push(Arc::new(Float64Array::from_iter(
                    range
                        .clone()
                        .map(|i| (i % 11 != 0).then_some((i * c) as f64 / 7.0)),
                )));
            }
            out.push(RecordBatch::try_new(schema.clone(), cols).unwrap());
            start += n;
        }
        (schema, out)
    }

    fn props() -> WriterProperties {
        WriterProperties::builder()
            .set_max_row_group_row_count(Some(10_000))
            .build()
    }

    fn with_arrow_writer(schema: &Arc<Schema>, batches: &[RecordBatch]) -> Vec<u8> {
        let mut out = Vec::new();
        let mut w = ArrowWriter::try_new(&mut out, schema.clone(), Some(props())).unwrap();
        batches.iter().for_each(|b| w.write(b).unwrap());
        w.close().unwrap();
        out
    }

    /// The bytes, and whether the row groups were held (`None`: no rows).
    fn with_row_groups(schema: &Arc<Schema>, batches: &[RecordBatch]) -> (Vec<u8>, Option<bool>) {
        let mut out = Vec::new();
        let w = ArrowWriter::try_new(&mut out, schema.clone(), Some(props())).unwrap();
        let (file, factory) = w.into_serialized_writer().unwrap();
        let mut groups = RowGroupWriter::new(file, factory, schema, 10_000);
        batches
            .iter()
            .for_each(|b| groups.write(b.clone()).unwrap());
        let held = groups
            .schedule
            .as_ref()
            .map(|s| matches!(s, Schedule::Held { .. }));
        groups.close().unwrap();
        (out, held)
    }

    #[test]
    fn narrow_and_wide_tables_get_arrow_writers_bytes_on_any_thread_count() {
        // Three columns: 10 000-row groups well under the bound, held; 250 columns (a
        // Motive take's width) over it, streamed.
        let cases = [
            (3, 95_001, Some(true)),
            (250, 23_456, Some(false)),
            (250, 10_000, Some(false)),
            (3, 0, None),
        ];
        for (columns, rows, held) in cases {
            let (schema, batches) = batches(columns, rows);
            let want = with_arrow_writer(&schema, &batches);
            for threads in [1, 2, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let (got, schedule) = pool.install(|| with_row_groups(&schema, &batches));
                assert_eq!(schedule, held, "{columns} columns");
                assert!(
                    got == want,
                    "{columns} columns, {rows} rows, {threads} threads"
                );
            }
        }
    }
}
