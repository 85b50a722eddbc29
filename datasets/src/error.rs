use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum DatasetsError {
    #[error(transparent)]
    Ingest(#[from] ingest::IngestError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {message}", path.display())]
    Refused { path: PathBuf, message: String },
    #[error("{}: writing the workbook failed: {source}", path.display())]
    Xlsx {
        path: PathBuf,
        source: rust_xlsxwriter::XlsxError,
    },
}

impl DatasetsError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DatasetsError::Io {
            path: path.into(),
            source,
        }
    }
}
