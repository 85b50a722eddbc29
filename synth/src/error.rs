use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error(transparent)]
    Ingest(#[from] ingest::IngestError),
    #[error(transparent)]
    Datasets(#[from] datasets::DatasetsError),
    #[error(transparent)]
    Sealed(#[from] release_reader::ReaderError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// An option is out of its range (a usage error at the command line).
    #[error("{0}")]
    BadOption(String),
    /// The target cannot hold a study.
    #[error("{}: {reason}", path.display())]
    Refused { path: PathBuf, reason: String },
    #[error("{}: writing the workbook failed: {source}", path.display())]
    Xlsx {
        path: PathBuf,
        source: rust_xlsxwriter::XlsxError,
    },
    /// A demo step found problems; `report` says which.
    #[error("{step} failed:\n{report}")]
    Demo { step: &'static str, report: String },
}

impl SynthError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SynthError::Io {
            path: path.into(),
            source,
        }
    }

    pub fn refused(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        SynthError::Refused {
            path: path.into(),
            reason: reason.into(),
        }
    }
}

impl From<schema::output::PathIo> for SynthError {
    fn from(e: schema::output::PathIo) -> Self {
        SynthError::io(e.path, e.source)
    }
}
