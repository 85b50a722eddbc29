//! A take's table (`takes::table`) as Parquet (`datagrace convert --out FILE.parquet`):
//! `frame` and `time_s`, then one nullable f64 column per marker axis and bone component,
//! each with its unit; the file's metadata says the frame rate and the source format.

use crate::writer::{field, write_parquet, ROWS_PER_GROUP};
use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch};
use arrow_schema::{DataType, Schema};
use schema::error::FileError;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use takes::table::TakeTable;

pub fn write_take_parquet(table: &TakeTable, path: &Path) -> Result<(), FileError> {
    let take = table.take;
    let mut fields = vec![
        field(
            "frame",
            DataType::Int64,
            false,
            "",
            "frame index, 0-based in file order",
        ),
        field(
            "time_s",
            DataType::Float64,
            false,
            "s",
            "time from the start of the take",
        ),
    ];
    fields.extend(table.columns.iter().map(|c| {
        let what = if c.unit == "mm" {
            "position in the file's lab axes; null where missing"
        } else {
            "orientation quaternion component; null where missing"
        };
        field(&c.name, DataType::Float64, true, c.unit, what)
    }));
    let metadata = HashMap::from([
        ("datagrace.rate_hz".to_string(), take.rate_hz.to_string()),
        (
            "datagrace.source_format".to_string(),
            take.format.describe(),
        ),
    ]);
    let schema = Arc::new(Schema::new(fields).with_metadata(metadata));
    let n = table.rows();
    let mut starts = (0..n).step_by(ROWS_PER_GROUP);
    write_parquet(path, schema.clone(), &["frame", "time_s"], || {
        let start = starts.next()?;
        let rows = start..(start + ROWS_PER_GROUP).min(n);
        let mut columns: Vec<ArrayRef> = vec![
            Arc::new(Int64Array::from_iter_values(rows.clone().map(|r| r as i64))),
            Arc::new(Float64Array::from(take.times[rows.clone()].to_vec())),
        ];
        columns.extend(table.columns.iter().map(|c| {
            Arc::new(Float64Array::from_iter(rows.clone().map(|r| c.value(r)))) as ArrayRef
        }));
        Some(RecordBatch::try_new(schema.clone(), columns))
    })
}
