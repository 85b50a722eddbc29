//! Study definitions shipped with datagrace.

/// The DataGRACE study definition (datasets/recipes/datagrace/study.toml).
pub const DATAGRACE_STUDY_TOML: &str = include_str!("../recipes/datagrace/study.toml");
