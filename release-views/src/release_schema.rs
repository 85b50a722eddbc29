//! The release's tables as it documents them: its four DOF columns and every field's
//! type, unit and description, for the tables a researcher tool writes from it.

use crate::ResearchError;
use arrow_schema::{Field, Schema};
use release_reader::read::Release;
use schema::Table;
use std::collections::HashMap;
use std::sync::Arc;

/// A table's schema: the release's field metadata, the export's provenance.
pub fn with_provenance(fields: Vec<Field>, provenance: &[(String, String)]) -> Arc<Schema> {
    let metadata: HashMap<String, String> = provenance.iter().cloned().collect();
    Arc::new(Schema::new(fields).with_metadata(metadata))
}

/// The release's tables as it documents them: its four DOF columns (read once, from the
/// grid's footer) and every field's type, unit and description.
pub struct ReleaseSchema {
    pub dofs: Vec<String>,
    dir: std::path::PathBuf,
}

impl ReleaseSchema {
    pub fn read(release: &Release) -> Result<ReleaseSchema, ResearchError> {
        let path = release.dir.join(Table::Grid.file_name());
        let file = std::fs::File::open(&path).map_err(|e| ResearchError::io(&path, e))?;
        let builder = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
            .map_err(|e| {
                ResearchError::refused(&path, format!("not a readable Parquet table: {e}"))
            })?;
        let dofs: Vec<String> = builder
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .filter(|n| n.ends_with("_deg"))
            .collect();
        if dofs.len() != 4 {
            return Err(ResearchError::refused(
                &path,
                "the grid does not have four `_deg` columns",
            ));
        }
        Ok(ReleaseSchema {
            dofs,
            dir: release.dir.clone(),
        })
    }

    pub fn table(&self, table: Table) -> Schema {
        let dofs: [&str; 4] = std::array::from_fn(|d| self.dofs[d].as_str());
        table.schema(&dofs)
    }

    /// The release field `name` of `table`.
    pub fn field(&self, table: Table, name: &str) -> Result<Field, ResearchError> {
        self.table(table)
            .field_with_name(name)
            .cloned()
            .map_err(|_| {
                ResearchError::refused(&self.dir, format!("{table} has no column `{name}`"))
            })
    }
}
