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

    /// The input at `path` fails a check.
    pub fn refused(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        DatasetsError::Refused {
            path: path.into(),
            message: message.into(),
        }
    }

    /// Maps a failed Polars query over the release (or file) at `path`.
    pub fn query(path: &std::path::Path) -> impl Fn(polars::error::PolarsError) -> Self + '_ {
        move |e| DatasetsError::refused(path, format!("query failed: {e}"))
    }
}
