use from::svm::SvmError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum DatasetsError {
    #[error(transparent)]
    Ingest(#[from] ingest::IngestError),
    #[error(transparent)]
    Sealed(#[from] release_reader::ReaderError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The recording at `path` cannot train a one-class SVM.
    #[error("{}: cannot fit the fROM: {source}", path.display())]
    Svm { path: PathBuf, source: SvmError },
    /// The input at `path` fails a check; `reason` says which and what to do.
    #[error("{}: {reason}", path.display())]
    Refused { path: PathBuf, reason: String },
}

impl DatasetsError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DatasetsError::Io {
            path: path.into(),
            source,
        }
    }

    /// The input at `path` fails a check: the one way a refusal is made.
    pub fn refused(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        DatasetsError::Refused {
            path: path.into(),
            reason: reason.into(),
        }
    }

    /// Maps a failed fit of the recording at `path`.
    pub fn svm(path: impl Into<PathBuf>) -> impl FnOnce(SvmError) -> Self {
        let path = path.into();
        move |source| DatasetsError::Svm { path, source }
    }
}

impl From<schema::output::PathIo> for DatasetsError {
    fn from(e: schema::output::PathIo) -> Self {
        DatasetsError::io(e.path, e.source)
    }
}
