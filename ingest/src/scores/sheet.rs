//! Reading a score sheet into a plain table of text cells, from CSV or from the first
//! worksheet of an XLSX workbook, and recognising its form from the header.

use crate::csv_text::CsvText;
use crate::{IngestError, Location};
use calamine::{Data, Reader};
use schema::raw::{SCORE_LONG_COLUMNS, SCORE_WIDE_KEY_COLUMNS};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SheetForm {
    /// participant_id, condition_id, rater, item_id, score — one row per item.
    Long,
    /// participant_id, condition_id, rater, then one column per item (and notes).
    Wide,
}

/// A sheet as text: header, then rows with their 1-based row numbers (header = row 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Sheet {
    pub file: PathBuf,
    pub form: SheetForm,
    pub header: Vec<String>,
    pub rows: Vec<(u64, Vec<String>)>,
}

pub fn read_sheet(path: &Path) -> Result<Sheet, IngestError> {
    let is_xlsx = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("xlsx"));
    let mut table = if is_xlsx {
        read_xlsx(path)?
    } else {
        read_csv(path)?
    };
    if table.is_empty() {
        return Err(IngestError::invalid(
            path,
            Location::File,
            "the sheet is empty",
        ));
    }
    let header: Vec<String> = table
        .remove(0)
        .1
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    let has = |c: &str| header.iter().any(|h| h == c);
    let form = if has("item_id") && has("score") {
        SheetForm::Long
    } else if SCORE_WIDE_KEY_COLUMNS.iter().all(|c| has(c)) {
        SheetForm::Wide
    } else {
        return Err(IngestError::invalid(
            path,
            Location::Row(1),
            format!(
                "not a score sheet: the header needs {} (long form) or {} then item columns (wide form)",
                SCORE_LONG_COLUMNS.join(", "),
                SCORE_WIDE_KEY_COLUMNS.join(", ")
            ),
        ));
    };
    Ok(Sheet {
        file: path.to_path_buf(),
        form,
        header,
        rows: table,
    })
}

fn read_csv(path: &Path) -> Result<Vec<(u64, Vec<String>)>, IngestError> {
    let text = CsvText::read(path)?;
    let mut builder = csv::ReaderBuilder::new();
    builder.has_headers(false).flexible(true);
    let mut rows = Vec::new();
    for record in text.reader(&builder).records() {
        let record = record.map_err(|e| {
            let row = text.line(e.position());
            IngestError::invalid(path, Location::Row(row), format!("unreadable CSV: {e}"))
        })?;
        let row = text.line(record.position());
        rows.push((row, record.iter().map(|c| c.trim().to_string()).collect()));
    }
    Ok(rows)
}

fn read_xlsx(path: &Path) -> Result<Vec<(u64, Vec<String>)>, IngestError> {
    let unreadable =
        |e: String| IngestError::invalid(path, Location::File, format!("unreadable workbook: {e}"));
    let mut workbook = calamine::open_workbook_auto(path).map_err(|e| unreadable(e.to_string()))?;
    let range = workbook
        .worksheet_range_at(0)
        .ok_or_else(|| unreadable("it has no worksheet".into()))?
        .map_err(|e| unreadable(e.to_string()))?;
    let first_row = range.start().map_or(0, |(r, _)| r);
    let first_col = range.start().map_or(0, |(_, c)| c) as usize;
    Ok(range
        .rows()
        .enumerate()
        .map(|(i, cells)| {
            let mut row: Vec<String> = vec![String::new(); first_col];
            row.extend(cells.iter().map(cell_text));
            (u64::from(first_row) + i as u64 + 1, row)
        })
        .filter(|(_, row)| row.iter().any(|c| !c.is_empty()))
        .collect())
}

/// A workbook cell as the text a CSV would hold: whole numbers without a decimal point.
fn cell_text(cell: &Data) -> String {
    match cell {
        Data::Empty => String::new(),
        Data::Float(f) if f.fract() == 0.0 && f.abs() < 1e15 => format!("{}", *f as i64),
        Data::Float(f) => f.to_string(),
        Data::Int(i) => i.to_string(),
        Data::String(s) => s.trim().to_string(),
        Data::Bool(b) => b.to_string(),
        other => other.to_string(),
    }
}
