use schema::error::FileError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A file could not be read or written, or the target cannot hold a study.
    #[error(transparent)]
    File(#[from] FileError),
    /// An option is out of its range (a usage error at the command line).
    #[error("{0}")]
    BadOption(String),
    #[error("{}: writing the workbook failed: {source}", path.display())]
    Xlsx {
        path: PathBuf,
        source: rust_xlsxwriter::XlsxError,
    },
}

impl SynthError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SynthError::File(FileError::io(path, source))
    }

    /// The target cannot hold a study; `reason` says why.
    pub fn refused(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        SynthError::File(FileError::refused(path, reason))
    }
}

impl From<schema::output::PathIo> for SynthError {
    fn from(e: schema::output::PathIo) -> Self {
        SynthError::File(e.into())
    }
}
