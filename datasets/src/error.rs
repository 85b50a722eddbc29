use from::svm::SvmError;
use schema::error::FileError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum DatasetsError {
    /// A file could not be read or written, or its content fails a check: the rule
    /// broken, where, and what to do.
    #[error(transparent)]
    File(#[from] FileError),
    #[error(transparent)]
    Sealed(#[from] release_reader::ReaderError),
    /// The recording at `path` cannot train a one-class SVM.
    #[error("{}: cannot fit the fROM: {source}", path.display())]
    Svm { path: PathBuf, source: SvmError },
}

impl DatasetsError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DatasetsError::File(FileError::io(path, source))
    }

    /// The input at `path` fails a check: the one way a refusal is made.
    pub fn refused(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        DatasetsError::File(FileError::refused(path, reason))
    }

    /// Maps a failed fit of the recording at `path`.
    pub fn svm(path: impl Into<PathBuf>) -> impl FnOnce(SvmError) -> Self {
        let path = path.into();
        move |source| DatasetsError::Svm { path, source }
    }

    /// The file error at the bottom, if a file failed.
    pub fn file_error(&self) -> Option<&FileError> {
        match self {
            DatasetsError::File(e) => Some(e),
            DatasetsError::Sealed(e) => e.file_error(),
            DatasetsError::Svm { .. } => None,
        }
    }
}

impl From<schema::output::PathIo> for DatasetsError {
    fn from(e: schema::output::PathIo) -> Self {
        DatasetsError::File(e.into())
    }
}
