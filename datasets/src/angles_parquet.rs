//! Joint angles per frame as Parquet (`datagrace angles --out FILE.parquet`): the columns
//! of the release's `frames` table after its user columns (`schema::tables::frame_columns`),
//! typed, with units; the release's frames batches are built here too.

use crate::parquet_out::{write_parquet, ROWS_PER_GROUP};
use crate::DatasetsError;
use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch};
use arrow_schema::Schema;
use ingest::angles::{dof_columns, AngleSeries, FrameFlags};
use schema::tables::{frame_columns, Table};
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;

pub fn angles_schema(series: &AngleSeries) -> Schema {
    Schema::new(frame_columns(&dof_columns(series.convention)))
}

/// The frame columns of `rows` of a series, in `frame_columns` order.
pub fn frame_arrays(series: &AngleSeries, rows: Range<usize>) -> Vec<ArrayRef> {
    let mut columns: Vec<ArrayRef> = vec![
        Arc::new(Int64Array::from(series.frames[rows.clone()].to_vec())),
        Arc::new(Float64Array::from(series.times[rows.clone()].to_vec())),
    ];
    for d in 0..4 {
        let values = series.values[rows.clone()]
            .iter()
            .map(|v| (!v[d].is_nan()).then_some(v[d]));
        columns.push(Arc::new(Float64Array::from_iter(values)));
    }
    let flags = &series.flags[rows];
    let flag = |pick: fn(&FrameFlags) -> bool| -> ArrayRef {
        Arc::new(BooleanArray::from_iter(flags.iter().map(|f| Some(pick(f)))))
    };
    columns.extend([
        flag(|f| f.missing),
        flag(|f| f.gimbal_lock),
        flag(|f| f.implausible),
        flag(FrameFlags::usable),
    ]);
    columns
}

pub fn write_angles_parquet(series: &AngleSeries, path: &Path) -> Result<(), DatasetsError> {
    let schema = Arc::new(angles_schema(series));
    let n = series.frames.len();
    let mut starts = (0..n).step_by(ROWS_PER_GROUP);
    write_parquet(path, schema.clone(), Table::Frames.unique_columns(), || {
        let start = starts.next()?;
        let rows = start..(start + ROWS_PER_GROUP).min(n);
        Some(RecordBatch::try_new(
            schema.clone(),
            frame_arrays(series, rows),
        ))
    })
}
