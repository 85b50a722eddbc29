//! Study definitions shipped with datagrace.

use crate::study::Study;
use crate::FileError;
use std::path::Path;

/// The DataGRACE study definition (ingest/recipes/datagrace/study.toml).
pub const DATAGRACE_STUDY_TOML: &str = include_str!("../recipes/datagrace/study.toml");

/// The DataGRACE study, parsed and checked.
pub fn datagrace() -> Result<Study, FileError> {
    Study::from_toml(DATAGRACE_STUDY_TOML, Path::new(schema::raw::STUDY_FILE))
}
