use schema::error::FileError;
use schema::output::PathIo;
use std::path::PathBuf;

/// A release that cannot be read, or that fails a check.
#[derive(Debug, thiserror::Error)]
pub enum ReaderError {
    #[error(transparent)]
    File(#[from] FileError),
}

impl ReaderError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ReaderError::File(FileError::io(path, source))
    }

    /// The release at `path` fails a check; `reason` says which and what to do.
    /// The content at `location` of the file at `path` breaks `rule`.
    pub fn invalid(
        path: impl Into<PathBuf>,
        location: schema::error::Location,
        rule: impl Into<String>,
    ) -> Self {
        ReaderError::File(FileError::invalid(path, location, rule))
    }

    pub fn refused(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        ReaderError::File(FileError::refused(path, reason))
    }

    /// The file is not there.
    pub fn is_missing(&self) -> bool {
        self.file_error().is_some_and(FileError::is_missing)
    }

    /// What went wrong, without the path: for a problem that names the file its own way.
    pub fn rule(&self) -> String {
        match self {
            ReaderError::File(e) => e.rule(),
        }
    }

    /// The file error at the bottom.
    pub fn file_error(&self) -> Option<&FileError> {
        match self {
            ReaderError::File(e) => Some(e),
        }
    }
}

impl From<PathIo> for ReaderError {
    fn from(e: PathIo) -> Self {
        ReaderError::File(e.into())
    }
}
