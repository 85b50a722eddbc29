//! Joint angles per frame as Parquet (`datagrace angles --out FILE.parquet`): the same
//! columns as the CSV, typed, with units.

use crate::parquet_out::{field, write_parquet, ROWS_PER_GROUP};
use crate::DatasetsError;
use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch};
use arrow_schema::{DataType, Schema};
use ingest::angles::{dof_columns, AngleSeries, FrameFlags};
use std::path::Path;
use std::sync::Arc;

pub fn angles_schema(series: &AngleSeries) -> Schema {
    let mut fields = vec![
        field(
            "frame",
            DataType::Int64,
            false,
            "",
            "frame number in the take",
        ),
        field(
            "time_s",
            DataType::Float64,
            false,
            "s",
            "time from the start of the take",
        ),
    ];
    for d in dof_columns(series.convention) {
        fields.push(field(
            d,
            DataType::Float64,
            true,
            "deg",
            "joint angle; null where a bone is missing",
        ));
    }
    for (name, description) in [
        ("missing", "a bone the angles need is missing in this frame"),
        (
            "gimbal_lock",
            "shoulder at gimbal lock (axial rotation folded into the plane)",
        ),
        (
            "implausible",
            "an angle lies outside the study's plausible range",
        ),
        ("usable", "the frame may be used for fROM fitting"),
    ] {
        fields.push(field(name, DataType::Boolean, false, "", description));
    }
    Schema::new(fields)
}

pub fn write_angles_parquet(series: &AngleSeries, path: &Path) -> Result<(), DatasetsError> {
    let schema = Arc::new(angles_schema(series));
    let n = series.frames.len();
    let mut starts = (0..n).step_by(ROWS_PER_GROUP);
    write_parquet(path, schema.clone(), &["frame", "time_s"], || {
        let start = starts.next()?;
        let rows = start..(start + ROWS_PER_GROUP).min(n);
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
        Some(RecordBatch::try_new(schema.clone(), columns))
    })
}
