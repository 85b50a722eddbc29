use schema::error::FileError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ResearchError {
    /// A file could not be read or written, or its content fails a check.
    #[error(transparent)]
    File(#[from] FileError),
    /// Predictions that `eval` refuses: the file (or stream) and where in it.
    #[error(transparent)]
    Predictions(FileError),
    #[error(transparent)]
    Reader(#[from] release_reader::ReaderError),
    /// The request itself is malformed (a flag value no release could satisfy).
    #[error("{0}")]
    Usage(String),
}

impl ResearchError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ResearchError::File(FileError::io(path, source))
    }

    /// The content at `location` of the file at `path` breaks `rule`.
    pub fn invalid(
        path: impl Into<PathBuf>,
        location: schema::error::Location,
        rule: impl Into<String>,
    ) -> Self {
        ResearchError::File(FileError::invalid(path, location, rule))
    }

    /// The input at `path` fails a check; `reason` says which and what to do.
    pub fn refused(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        ResearchError::File(FileError::refused(path, reason))
    }

    /// This error, when a file failed, as a failure of the predictions: for the readers
    /// of predictions to say so once, at their boundary.
    pub fn of_predictions(self) -> Self {
        match self {
            ResearchError::File(e) => ResearchError::Predictions(e),
            other => other,
        }
    }

    /// The file error at the bottom, if a file failed.
    pub fn file_error(&self) -> Option<&FileError> {
        match self {
            ResearchError::File(e) | ResearchError::Predictions(e) => Some(e),
            ResearchError::Reader(e) => e.file_error(),
            ResearchError::Usage(_) => None,
        }
    }
}

impl From<schema::output::PathIo> for ResearchError {
    fn from(e: schema::output::PathIo) -> Self {
        ResearchError::File(e.into())
    }
}
