//! Study definitions shipped with datagrace.

use ingest::study::Study;
use ingest::IngestError;
use std::path::Path;

/// The DataGRACE study definition (datasets/recipes/datagrace/study.toml).
pub const DATAGRACE_STUDY_TOML: &str = include_str!("../recipes/datagrace/study.toml");

/// The DataGRACE study, parsed and checked.
pub fn datagrace() -> Result<Study, IngestError> {
    Study::from_toml(DATAGRACE_STUDY_TOML, Path::new(schema::raw::STUDY_FILE))
}
