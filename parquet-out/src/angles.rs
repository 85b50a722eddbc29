//! Joint angles per frame as Parquet (`datagrace angles --out FILE.parquet`): the columns
//! of the release's `frames` table after its user columns (`schema::tables::frame_columns`),
//! typed, with units; the release's frames batches are built here too.

use crate::writer::{field, write_parquet, ROWS_PER_GROUP};
use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch};
use arrow_schema::{DataType, Schema};
use ingest::angle_series::{dof_columns, AngleSeries, FrameFlags};
use ingest::marker_model::CENTRE_COLUMNS;
use schema::error::FileError;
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

/// Writes the series' frame columns and, for angles from markers, the joint centres of
/// each frame (`marker_model::CENTRE_COLUMNS`, mm, null where a landmark is missing).
pub fn write_angles_parquet(
    series: &AngleSeries,
    centres: Option<&[[[f64; 3]; 3]]>,
    path: &Path,
) -> Result<(), FileError> {
    let mut fields: Vec<_> = angles_schema(series).fields().iter().cloned().collect();
    if centres.is_some() {
        fields.extend(CENTRE_COLUMNS.iter().map(|name| {
            Arc::new(field(
                name,
                DataType::Float64,
                true,
                "mm",
                "joint centre, lab axes (Plug-in Gait)",
            ))
        }));
    }
    let schema = Arc::new(Schema::new(fields));
    let n = series.frames.len();
    let mut starts = (0..n).step_by(ROWS_PER_GROUP);
    write_parquet(path, schema.clone(), Table::Frames.unique_columns(), || {
        let start = starts.next()?;
        let rows = start..(start + ROWS_PER_GROUP).min(n);
        let mut columns = frame_arrays(series, rows.clone());
        if let Some(centres) = centres {
            columns.extend((0..9).map(|k| {
                let values = centres[rows.clone()].iter().map(|c| c[k / 3][k % 3]);
                Arc::new(Float64Array::from_iter(
                    values.map(|v| (!v.is_nan()).then_some(v)),
                )) as ArrayRef
            }));
        }
        Some(RecordBatch::try_new(schema.clone(), columns))
    })
}
