use schema::output::PathIo;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SealedError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The release at `path` fails a check; `reason` says which and what to do.
    #[error("{}: {reason}", path.display())]
    Refused { path: PathBuf, reason: String },
}

impl SealedError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SealedError::Io {
            path: path.into(),
            source,
        }
    }

    /// What went wrong, without the path: for a problem that names the file its own way.
    pub fn rule(&self) -> String {
        match self {
            SealedError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
                "missing".into()
            }
            SealedError::Io { source, .. } => source.to_string(),
            SealedError::Refused { reason, .. } => reason.clone(),
        }
    }

    pub fn refused(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        SealedError::Refused {
            path: path.into(),
            reason: reason.into(),
        }
    }
}

impl From<PathIo> for SealedError {
    fn from(e: PathIo) -> Self {
        SealedError::io(e.path, e.source)
    }
}
