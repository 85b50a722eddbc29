use schema::output::PathIo;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ReaderError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The release at `path` fails a check; `reason` says which and what to do.
    #[error("{}: {reason}", path.display())]
    Refused { path: PathBuf, reason: String },
}

impl ReaderError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ReaderError::Io {
            path: path.into(),
            source,
        }
    }

    /// The file is not there.
    pub fn is_missing(&self) -> bool {
        matches!(self, ReaderError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }

    /// What went wrong, without the path: for a problem that names the file its own way.
    pub fn rule(&self) -> String {
        match self {
            e if e.is_missing() => "missing".into(),
            ReaderError::Io { source, .. } => source.to_string(),
            ReaderError::Refused { reason, .. } => reason.clone(),
        }
    }

    pub fn refused(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        ReaderError::Refused {
            path: path.into(),
            reason: reason.into(),
        }
    }
}

impl From<PathIo> for ReaderError {
    fn from(e: PathIo) -> Self {
        ReaderError::io(e.path, e.source)
    }
}
