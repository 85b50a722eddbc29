use std::fmt;
use std::path::PathBuf;

/// Where in an input file a problem sits.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// The file as a whole (a missing file, an empty file).
    File,
    /// A key path in a TOML document, e.g. `conditions[1].bands[0].from`, and its line.
    Key { path: String, line: Option<u64> },
    /// A 1-based line of a text file.
    Line(u64),
    /// A 1-based row of a table, counting the header as row 1.
    Row(u64),
    /// A 0-based byte offset in a binary file.
    Byte(u64),
    /// A frame of a recording, by its sequence number.
    Frame(u64),
    /// A 1-based message of a recording (MCAP), in log order.
    Message(u64),
    /// A cell: 1-based row and the column's header name.
    Cell { row: u64, column: String },
}

/// An ingest failure: which file, where in it, and the rule that was broken.
#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    #[error("{}: {source}", file.display())]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {location}{rule}", file.display())]
    Invalid {
        file: PathBuf,
        location: Location,
        rule: String,
    },
}

impl From<schema::output::PathIo> for IngestError {
    fn from(e: schema::output::PathIo) -> Self {
        IngestError::io(e.path, e.source)
    }
}

impl IngestError {
    pub fn invalid(file: impl Into<PathBuf>, location: Location, rule: impl Into<String>) -> Self {
        IngestError::Invalid {
            file: file.into(),
            location,
            rule: rule.into(),
        }
    }

    pub fn io(file: impl Into<PathBuf>, source: std::io::Error) -> Self {
        IngestError::Io {
            file: file.into(),
            source,
        }
    }
}

impl fmt::Display for Location {
    /// Renders the location followed by `: ` (nothing for the whole file), so that
    /// messages read `file: row 3, column `score`: rule`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File => Ok(()),
            Location::Key { path, line: None } => write!(f, "key `{path}`: "),
            Location::Key {
                path,
                line: Some(line),
            } => write!(f, "key `{path}` (line {line}): "),
            Location::Line(line) => write!(f, "line {line}: "),
            Location::Row(row) => write!(f, "row {row}: "),
            Location::Message(n) => write!(f, "message {n}: "),
            Location::Frame(n) => write!(f, "frame {n}: "),
            Location::Byte(n) => write!(f, "byte {n}: "),
            Location::Cell { row, column } => write!(f, "row {row}, column `{column}`: "),
        }
    }
}
