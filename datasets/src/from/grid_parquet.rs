//! The grid of one model as Parquet: `grid_id`, the four θ columns, `decision`, `inside`,
//! each field with a unit and a description in its Arrow metadata.

use super::grid::Mesh;
use crate::DatasetsError;
use arrow_array::{ArrayRef, BooleanArray, Float64Array, RecordBatch, UInt32Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

const ROWS_PER_GROUP: usize = 1 << 18;

fn field(name: &str, ty: DataType, unit: &str, description: &str) -> Field {
    Field::new(name, ty, false).with_metadata(HashMap::from([
        ("unit".to_string(), unit.to_string()),
        ("description".to_string(), description.to_string()),
    ]))
}

pub fn grid_schema(dofs: &[String]) -> Schema {
    let mut fields = vec![field(
        "grid_id",
        DataType::UInt32,
        "",
        "mesh point id; the last DOF varies fastest",
    )];
    for d in dofs {
        fields.push(field(
            d,
            DataType::Float64,
            "deg",
            "joint angle at the mesh point",
        ));
    }
    fields.push(field(
        "decision",
        DataType::Float64,
        "",
        "one-class SVM decision value f(θ) = Σ αᵢ k(svᵢ, θ) − ρ",
    ));
    fields.push(field(
        "inside",
        DataType::Boolean,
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
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(3).expect("valid level"),
        ))
        .set_created_by(format!("datagrace {}", env!("CARGO_PKG_VERSION")))
        .set_max_row_group_row_count(Some(ROWS_PER_GROUP))
        .build();
    ingest::output::write_atomically(path, |w| {
        let mut writer =
            ArrowWriter::try_new(w, schema.clone(), Some(props)).map_err(std::io::Error::other)?;
        for start in (0..mesh.len()).step_by(ROWS_PER_GROUP) {
            let ids: Vec<usize> = (start..(start + ROWS_PER_GROUP).min(mesh.len())).collect();
            let points: Vec<[f64; 4]> = ids.iter().map(|&i| mesh.point(i)).collect();
            let mut columns: Vec<ArrayRef> = vec![Arc::new(UInt32Array::from_iter_values(
                ids.iter().map(|&i| i as u32),
            ))];
            for d in 0..4 {
                columns.push(Arc::new(Float64Array::from_iter_values(
                    points.iter().map(|p| p[d]),
                )));
            }
            let values = &decision[ids[0]..ids[0] + ids.len()];
            columns.push(Arc::new(Float64Array::from(values.to_vec())));
            columns.push(Arc::new(BooleanArray::from_iter(
                values.iter().map(|&v| Some(v > 0.0)),
            )));
            let batch =
                RecordBatch::try_new(schema.clone(), columns).map_err(std::io::Error::other)?;
            writer.write(&batch).map_err(std::io::Error::other)?;
        }
        writer.close().map_err(std::io::Error::other)?;
        Ok(())
    })?;
    Ok(())
}
