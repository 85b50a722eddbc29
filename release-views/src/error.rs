use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ResearchError {
    #[error(transparent)]
    Datasets(#[from] datasets::DatasetsError),
    #[error(transparent)]
    Ingest(#[from] ingest::IngestError),
    #[error(transparent)]
    Reader(#[from] release_reader::ReaderError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: plotting failed: {reason}", path.display())]
    Plot { path: PathBuf, reason: String },
    /// The request itself is malformed (a flag value no release could satisfy).
    #[error("{0}")]
    Usage(String),
    /// The input at `path` fails a check; `reason` says which and what to do.
    #[error("{}: {reason}", path.display())]
    Refused { path: PathBuf, reason: String },
}

impl ResearchError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ResearchError::Io {
            path: path.into(),
            source,
        }
    }

    pub fn refused(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        ResearchError::Refused {
            path: path.into(),
            reason: reason.into(),
        }
    }
}

impl From<schema::output::PathIo> for ResearchError {
    fn from(e: schema::output::PathIo) -> Self {
        ResearchError::io(e.path, e.source)
    }
}
