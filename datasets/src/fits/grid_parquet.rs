//! The grid of one model as Parquet: `grid_id`, the four θ columns, `decision`, `inside`.

use crate::DatasetsError;
use arrow_array::{ArrayRef, BooleanArray, Float64Array, RecordBatch, UInt32Array};
use arrow_schema::{DataType, Schema};
use from::grid::Mesh;
use parquet_out::{field, write_parquet, ROWS_PER_GROUP};
use schema::tables::GRID_ID;
use std::path::Path;
use std::sync::Arc;

pub fn grid_schema(dofs: &[String]) -> Schema {
    let mut fields = vec![field(
        GRID_ID,
        DataType::UInt32,
        false,
        "",
        "mesh point id; the last DOF varies fastest",
    )];
    for d in dofs {
        fields.push(field(
            d,
            DataType::Float64,
            false,
            "deg",
            "joint angle at the mesh point",
        ));
    }
    fields.push(field(
        "decision",
        DataType::Float64,
        false,
        "",
        "one-class SVM decision value f(θ) = Σ αᵢ k(svᵢ, θ) − ρ",
    ));
    fields.push(field(
        "inside",
        DataType::Boolean,
        false,
        "",
        "θ lies in the fROM: decision > 0",
    ));
    Schema::new(fields)
}

pub fn write_grid(
    path: &Path,
    mesh: &Mesh,
    dofs: &[String],
    decision: &[f64],
) -> Result<(), DatasetsError> {
    let schema = Arc::new(grid_schema(dofs));
    let s = mesh.steps;
    let axes: Vec<Vec<f64>> = (0..4).map(|d| mesh.axis(d)).collect();
    let strides = [s * s * s, s * s, s, 1];
    let mut starts = (0..mesh.len()).step_by(ROWS_PER_GROUP);
    write_parquet(path, schema.clone(), &[GRID_ID, "decision"], || {
        let start = starts.next()?;
        let ids = start..(start + ROWS_PER_GROUP).min(mesh.len());
        let mut columns: Vec<ArrayRef> = vec![Arc::new(UInt32Array::from_iter_values(
            ids.clone().map(|i| i as u32),
        ))];
        for d in 0..4 {
            let theta = ids.clone().map(|i| axes[d][i / strides[d] % s]);
            columns.push(Arc::new(Float64Array::from_iter_values(theta)));
        }
        let values = &decision[ids];
        columns.push(Arc::new(Float64Array::from(values.to_vec())));
        columns.push(Arc::new(BooleanArray::from_iter(
            values.iter().map(|&v| Some(v > 0.0)),
        )));
        Some(RecordBatch::try_new(schema.clone(), columns))
    })?;
    Ok(())
}
