//! Reads of release tables with arrow-rs: the batches of the columns a tool needs, streamed;
//! typed access to a batch's columns; and one row's cells as bytes (to compare rows) or as
//! text (to name them).

use crate::ReaderError;
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, Int64Type, UInt32Type, UInt64Type, UInt8Type};
use arrow_array::{Array, RecordBatch, StringArray, UInt32Array};
use arrow_schema::DataType;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use schema::error::Location;
use std::path::{Path, PathBuf};

/// Rows per batch: large enough that per-batch work vanishes, small enough to stream.
const BATCH_ROWS: usize = 1 << 16;

/// A table read batch by batch; each batch a result, as the file may break mid-way.
pub type BatchStream = Box<dyn Iterator<Item = Result<RecordBatch, ReaderError>> + Send>;

/// A table's batches, each with the table row of its first record: for a problem in a
/// batch to name its row as [`Location::Row`] counts them, from 1 across the batches.
pub fn numbered(
    batches: BatchStream,
) -> impl Iterator<Item = Result<(u64, RecordBatch), ReaderError>> {
    let mut next = 1;
    batches.map(move |batch| {
        batch.map(|b| {
            let first = next;
            next += b.num_rows() as u64;
            (first, b)
        })
    })
}

/// The cell of `column` at the `k`-th record of a batch whose first record is table row
/// `first` ([`numbered`]).
pub fn cell_at(first: u64, k: usize, column: &str) -> Location {
    Location::cell(first + k as u64, column)
}

/// The batches of `columns` of a Parquet file.
pub fn batches(path: &Path, columns: &[&str]) -> Result<BatchStream, ReaderError> {
    read(path, Some(columns))
}

/// The batches of every column of a Parquet file.
pub fn all_batches(path: &Path) -> Result<BatchStream, ReaderError> {
    read(path, None)
}

fn read(path: &Path, columns: Option<&[&str]>) -> Result<BatchStream, ReaderError> {
    let unreadable = |e: &dyn std::fmt::Display| {
        ReaderError::refused(path, format!("not a readable Parquet table: {e}"))
    };
    let (file, _) = crate::files::open_regular(path)?;
    let mut builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| unreadable(&e))?;
    if let Some(columns) = columns {
        let mask = ProjectionMask::columns(builder.parquet_schema(), columns.iter().copied());
        builder = builder.with_projection(mask);
    }
    let reader = builder
        .with_batch_size(BATCH_ROWS)
        .build()
        .map_err(|e| unreadable(&e))?;
    let path = path.to_path_buf();
    Ok(Box::new(reader.map(move |b| {
        b.map_err(|e| ReaderError::refused(&path, format!("not a readable Parquet table: {e}")))
    })))
}

/// A small table read whole, with the path that names it in errors.
pub struct WholeTable {
    pub path: PathBuf,
    pub batches: Vec<RecordBatch>,
}

impl WholeTable {
    pub fn read(path: &Path) -> Result<WholeTable, ReaderError> {
        let batches = all_batches(path)?.collect::<Result<_, _>>()?;
        let path = path.to_path_buf();
        Ok(WholeTable { path, batches })
    }

    /// Whether the table has column `name` (a release from before it was added has not).
    pub fn has(&self, name: &str) -> bool {
        let first = self.batches.first();
        first.and_then(|b| b.column_by_name(name)).is_some()
    }

    /// A non-null text column across batches.
    pub fn strings(&self, name: &str) -> Result<Vec<String>, ReaderError> {
        let mut out = Vec::new();
        for batch in &self.batches {
            let strings = column::<StringArray>(&self.path, batch, name)?;
            out.extend(strings.iter().flatten().map(str::to_string));
        }
        Ok(out)
    }

    /// A UInt32 column across batches; nulls are `None`.
    pub fn u32s(&self, name: &str) -> Result<Vec<Option<u32>>, ReaderError> {
        let mut out = Vec::new();
        for batch in &self.batches {
            out.extend(nullable_column::<UInt32Array>(&self.path, batch, name)?.iter());
        }
        Ok(out)
    }
}

/// Column `name` of a release table's batch, of the type its schema gives it, without nulls.
pub fn column<'a, A: Array + 'static>(
    path: &Path,
    batch: &'a RecordBatch,
    name: &str,
) -> Result<&'a A, ReaderError> {
    nullable_column(path, batch, name)
        .ok()
        .filter(|c: &&A| c.null_count() == 0)
        .ok_or_else(|| {
            ReaderError::refused(
                path,
                format!("column `{name}` is missing, of another type, or has nulls"),
            )
        })
}

/// Column `name` of a release table's batch, of the type its schema gives it.
pub fn nullable_column<'a, A: Array + 'static>(
    path: &Path,
    batch: &'a RecordBatch,
    name: &str,
) -> Result<&'a A, ReaderError> {
    batch
        .column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<A>())
        .ok_or_else(|| {
            ReaderError::refused(
                path,
                format!("column `{name}` is missing or of another type"),
            )
        })
}

/// Appends the cell at `row` of `array` to `out` so that two cells of one type append the
/// same bytes exactly when they are equal (null included). `None` for a type no release
/// table has.
pub fn encode_cell(array: &dyn Array, row: usize, out: &mut Vec<u8>) -> Option<()> {
    if array.is_null(row) {
        out.push(0);
        return Some(());
    }
    out.push(1);
    match array.data_type() {
        DataType::Utf8 => {
            let s = array.as_string::<i32>().value(row).as_bytes();
            out.extend_from_slice(&(s.len() as u64).to_le_bytes());
            out.extend_from_slice(s);
        }
        DataType::Boolean => out.push(array.as_boolean().value(row) as u8),
        DataType::Float64 => {
            let v = array.as_primitive::<Float64Type>().value(row);
            out.extend_from_slice(&v.to_bits().to_le_bytes());
        }
        DataType::Int64 => {
            out.extend_from_slice(&array.as_primitive::<Int64Type>().value(row).to_le_bytes())
        }
        DataType::UInt64 => {
            out.extend_from_slice(&array.as_primitive::<UInt64Type>().value(row).to_le_bytes())
        }
        DataType::UInt32 => {
            out.extend_from_slice(&array.as_primitive::<UInt32Type>().value(row).to_le_bytes())
        }
        DataType::UInt8 => out.push(array.as_primitive::<UInt8Type>().value(row)),
        _ => return None,
    }
    Some(())
}

/// The cell at `row` of `array` as text: `null`, or the value as a release reader shows it.
pub fn cell_text(array: &dyn Array, row: usize) -> String {
    if array.is_null(row) {
        return "null".into();
    }
    match array.data_type() {
        DataType::Utf8 => array.as_string::<i32>().value(row).to_string(),
        DataType::Boolean => array.as_boolean().value(row).to_string(),
        DataType::Float64 => array.as_primitive::<Float64Type>().value(row).to_string(),
        DataType::Int64 => array.as_primitive::<Int64Type>().value(row).to_string(),
        DataType::UInt64 => array.as_primitive::<UInt64Type>().value(row).to_string(),
        DataType::UInt32 => array.as_primitive::<UInt32Type>().value(row).to_string(),
        DataType::UInt8 => array.as_primitive::<UInt8Type>().value(row).to_string(),
        other => format!("<{other}>"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::{Float64Array, StringArray};

    fn encoded(array: &dyn Array, row: usize) -> Vec<u8> {
        let mut out = Vec::new();
        encode_cell(array, row, &mut out).unwrap();
        out
    }

    #[test]
    fn equal_cells_encode_alike_and_unequal_ones_do_not() {
        let text = StringArray::from(vec![Some("ab"), Some("ab"), Some("a"), None]);
        assert_eq!(encoded(&text, 0), encoded(&text, 1));
        assert_ne!(encoded(&text, 0), encoded(&text, 2));
        assert_ne!(encoded(&text, 2), encoded(&text, 3));
        let x = Float64Array::from(vec![Some(0.1), None, Some(1.0 / 10.0), Some(0.3 - 0.2)]);
        assert_eq!(encoded(&x, 0), encoded(&x, 2));
        assert_ne!(
            encoded(&x, 0),
            encoded(&x, 3),
            "0.3 − 0.2 is 0.09999999999999998"
        );
        assert_ne!(encoded(&x, 0), encoded(&x, 1));
        assert_eq!(
            (cell_text(&x, 0), cell_text(&x, 1)),
            ("0.1".into(), "null".into())
        );
    }

    #[test]
    fn text_cells_of_different_splits_encode_differently() {
        // Length prefixes keep ("ab", "c") and ("a", "bc") apart when keys are concatenated.
        let a = StringArray::from(vec!["ab", "a"]);
        let b = StringArray::from(vec!["c", "bc"]);
        let row = |k: usize| [encoded(&a, k), encoded(&b, k)].concat();
        assert_ne!(row(0), row(1));
    }
}
