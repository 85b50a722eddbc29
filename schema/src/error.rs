//! The one error at the bottom of every crate, as arrow-rs keeps one `ArrowError`: a
//! failure tied to a file — its path, where in it ([`Location`]) and what went wrong
//! ([`FileErrorKind`]). Each crate's error wraps it; the command line prints it and the
//! Python package raises it with `.file`, `.row`, `.column` and `.line` set from it.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input file a problem sits.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// The file as a whole (a missing file, an empty file, a release directory).
    File,
    /// A key path in a TOML document, e.g. `conditions[1].bands[0].from`, and its line.
    Key { path: String, line: Option<u64> },
    /// A 1-based line of a text file.
    Line(u64),
    /// A 1-based row of a table: in a CSV file counting the header as row 1, in a
    /// Parquet file (which has none) counting its first record as row 1, across its row
    /// groups.
    Row(u64),
    /// A 0-based byte offset in a binary file.
    Byte(u64),
    /// A frame of a recording, by its sequence number.
    Frame(u64),
    /// A 1-based message of a recording (MCAP), in log order.
    Message(u64),
    /// A cell: its 1-based row (as [`Location::Row`] counts) and its column's name.
    Cell { row: u64, column: String },
    /// A field of a text table: 1-based line and the column's header name.
    Field { line: u64, column: String },
}

impl Location {
    /// The cell at `row` (as [`Location::Row`] counts) of the column `column`.
    pub fn cell(row: u64, column: impl Into<String>) -> Location {
        Location::Cell {
            row,
            column: column.into(),
        }
    }

    /// The 1-based row, for a row or a cell.
    pub fn row(&self) -> Option<u64> {
        match self {
            Location::Row(row) | Location::Cell { row, .. } => Some(*row),
            _ => None,
        }
    }

    /// The column's header name, for a cell.
    pub fn column(&self) -> Option<&str> {
        match self {
            Location::Cell { column, .. } | Location::Field { column, .. } => Some(column),
            _ => None,
        }
    }

    /// The 1-based line, for a line or a TOML key whose line is known.
    pub fn line(&self) -> Option<u64> {
        match self {
            Location::Line(line) | Location::Field { line, .. } => Some(*line),
            Location::Key { line, .. } => *line,
            _ => None,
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
            Location::Field { line, column } => write!(f, "line {line}, column `{column}`: "),
        }
    }
}

/// What went wrong with a file.
#[derive(Debug)]
pub enum FileErrorKind {
    /// It could not be read or written.
    Io(std::io::Error),
    /// Its content breaks a rule: which one, and what to do.
    Invalid(String),
}

/// A failure tied to one file: its path, where in it and what went wrong.
#[derive(Debug)]
pub struct FileError {
    pub path: PathBuf,
    pub location: Location,
    pub kind: FileErrorKind,
}

impl FileError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> FileError {
        FileError {
            path: path.into(),
            location: Location::File,
            kind: FileErrorKind::Io(source),
        }
    }

    /// The content at `location` of the file at `path` breaks `rule`.
    pub fn invalid(
        path: impl Into<PathBuf>,
        location: Location,
        rule: impl Into<String>,
    ) -> FileError {
        FileError {
            path: path.into(),
            location,
            kind: FileErrorKind::Invalid(rule.into()),
        }
    }

    /// The input at `path`, as a whole, fails a check; `reason` says which and what to do.
    pub fn refused(path: impl Into<PathBuf>, reason: impl Into<String>) -> FileError {
        FileError::invalid(path, Location::File, reason)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file is not there.
    pub fn is_missing(&self) -> bool {
        matches!(&self.kind, FileErrorKind::Io(e) if e.kind() == std::io::ErrorKind::NotFound)
    }

    /// What went wrong, without the path: for a problem that names the file its own way.
    pub fn rule(&self) -> String {
        match &self.kind {
            _ if self.is_missing() => "missing".into(),
            FileErrorKind::Io(e) => e.to_string(),
            FileErrorKind::Invalid(rule) => format!("{}{rule}", self.location),
        }
    }
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            FileErrorKind::Io(e) => write!(f, "{}: {e}", self.path.display()),
            FileErrorKind::Invalid(rule) => {
                write!(f, "{}: {}{rule}", self.path.display(), self.location)
            }
        }
    }
}

impl std::error::Error for FileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            FileErrorKind::Io(e) => Some(e),
            FileErrorKind::Invalid(_) => None,
        }
    }
}

impl From<crate::output::PathIo> for FileError {
    fn from(e: crate::output::PathIo) -> Self {
        FileError::io(e.path, e.source)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_error_says_file_location_and_rule() {
        let e = FileError::invalid(
            "scores/P01.csv",
            Location::Cell {
                row: 3,
                column: "score".into(),
            },
            "`7` is not on the scale",
        );
        assert_eq!(
            e.to_string(),
            "scores/P01.csv: row 3, column `score`: `7` is not on the scale"
        );
        assert_eq!(
            (e.location.row(), e.location.column()),
            (Some(3), Some("score"))
        );
        let refused = FileError::refused("release", "no manifest.json");
        assert_eq!(refused.to_string(), "release: no manifest.json");
        assert_eq!(refused.location, Location::File);
    }

    #[test]
    fn a_missing_file_is_said_as_missing() {
        let e = FileError::io("x.parquet", std::io::ErrorKind::NotFound.into());
        assert!(e.is_missing());
        assert_eq!(e.rule(), "missing");
        assert!(std::error::Error::source(&e).is_some());
    }
}
