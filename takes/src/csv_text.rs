//! A CSV file held as bytes, so that every record is reported on the physical line a user
//! sees in an editor. The csv crate's own line count drifts with CRLF line ends and blank
//! lines (it positions a record just after the previous record's terminator); here a
//! record's line is where its first cell starts, with CRLF, blank lines and newlines inside
//! quoted cells all counted. Tables read this way are small (sheets, participants,
//! sessions, solved-angle tables), so holding the bytes costs nothing that matters.

use crate::FileError;
use std::path::Path;

pub struct CsvText {
    bytes: Vec<u8>,
    /// Byte offsets of every `\n`, in order.
    newlines: Vec<usize>,
}

impl CsvText {
    pub fn read(path: &Path) -> Result<CsvText, FileError> {
        let bytes = std::fs::read(path).map_err(|e| FileError::io(path, e))?;
        Ok(CsvText::new(bytes))
    }

    pub fn new(bytes: Vec<u8>) -> CsvText {
        let newlines = memchr::memchr_iter(b'\n', &bytes).collect();
        CsvText { bytes, newlines }
    }

    pub fn reader(&self, builder: &csv::ReaderBuilder) -> csv::Reader<&[u8]> {
        builder.from_reader(&self.bytes[..])
    }

    /// The 1-based physical line on which the record (or error) at `position` starts.
    pub fn line(&self, position: Option<&csv::Position>) -> u64 {
        let start = position.map_or(0, |p| p.byte() as usize);
        let first_cell = self.bytes[start.min(self.bytes.len())..]
            .iter()
            .position(|b| !matches!(b, b'\r' | b'\n'))
            .map_or(self.bytes.len(), |k| start + k);
        1 + self.newlines.partition_point(|&n| n < first_cell) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record_lines(text: &str) -> Vec<u64> {
        let csv = CsvText::new(text.as_bytes().to_vec());
        let mut builder = csv::ReaderBuilder::new();
        builder.has_headers(false).flexible(true);
        let mut reader = csv.reader(&builder);
        reader
            .records()
            .map(|r| csv.line(r.unwrap().position()))
            .collect()
    }

    #[test]
    fn crlf_and_blank_lines_keep_records_on_their_physical_lines() {
        assert_eq!(record_lines("a,b\r\n1,2\r\n\r\n\r\n3,4\r\n"), [1, 2, 5]);
        assert_eq!(record_lines("a,b\n\n1,2\n"), [1, 3]);
    }

    #[test]
    fn a_quoted_newline_counts_for_the_records_after_it() {
        assert_eq!(record_lines("a,\"two\nlines\"\nb,c\n"), [1, 3]);
    }
}
