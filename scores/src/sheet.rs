//! Reading a score sheet into a plain table of text cells, from CSV or from the first
//! worksheet of an XLSX workbook, and recognising its form from the header.

use calamine::{Data, Reader};
use ingest::{FileError, Location};
use schema::raw::{SCORE_LONG_COLUMNS, SCORE_WIDE_KEY_COLUMNS};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use takes::csv_text::CsvText;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SheetForm {
    /// participant_id, condition_id, rater, item_id, score — one row per item.
    Long,
    /// participant_id, condition_id, rater, then one column per item (and notes).
    Wide,
}

/// A sheet as text: header, then rows with their 1-based row numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Sheet {
    pub file: Arc<Path>,
    pub form: SheetForm,
    /// The row the header is on: 1, or below title rows.
    pub header_row: u64,
    /// Non-empty rows above the header (a title, merged cells), skipped.
    pub title_rows: Vec<u64>,
    pub header: Vec<String>,
    pub rows: Vec<(u64, Vec<String>)>,
    /// Workbook cells whose text is not their value, by (row, column index): what each is.
    pub unreadable: BTreeMap<(u64, usize), &'static str>,
}

/// How many rows above the header a sheet may hold (a title, a date, a merged banner).
const MAX_TITLE_ROWS: usize = 10;

/// What a workbook cell holds when it is not a value a score can be read from.
pub const FORMULA_WITHOUT_VALUE: &str =
    "a formula with no saved value: open and save the file in Excel or LibreOffice";
pub const DATE_CELL: &str = "a date, not a score";
pub const ERROR_CELL: &str = "an error value (such as #DIV/0!), not a score";

pub fn read_sheet(path: &Path) -> Result<Sheet, FileError> {
    let is_xlsx = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("xlsx"));
    let (mut table, unreadable) = if is_xlsx {
        read_xlsx(path)?
    } else {
        (read_csv(path)?, BTreeMap::new())
    };
    if table.is_empty() {
        return Err(FileError::invalid(
            path,
            Location::File,
            "the sheet is empty",
        ));
    }
    let found = table
        .iter()
        .take(MAX_TITLE_ROWS + 1)
        .position(|(_, cells)| form_of(&trimmed(cells)).is_some());
    let Some(at) = found else {
        return Err(FileError::invalid(
            path,
            Location::Row(table[0].0),
            format!(
                "not a score sheet: no header in the first {} rows; it needs {} (long form) or \
                 {} then item columns (wide form)",
                MAX_TITLE_ROWS + 1,
                SCORE_LONG_COLUMNS.join(", "),
                SCORE_WIDE_KEY_COLUMNS.join(", ")
            ),
        ));
    };
    let title_rows = table.drain(..at).map(|(row, _)| row).collect();
    let (header_row, cells) = table.remove(0);
    let header = trimmed(&cells);
    Ok(Sheet {
        file: Arc::from(path),
        form: form_of(&header).expect("the header row was found by its form"),
        header_row,
        title_rows,
        header,
        rows: table,
        unreadable,
    })
}

fn trimmed(cells: &[String]) -> Vec<String> {
    cells.iter().map(|h| h.trim().to_string()).collect()
}

/// The form a header row declares, if it is one.
fn form_of(header: &[String]) -> Option<SheetForm> {
    let has = |c: &str| header.iter().any(|h| h == c);
    if has("item_id") && has("score") {
        Some(SheetForm::Long)
    } else if SCORE_WIDE_KEY_COLUMNS.iter().all(|c| has(c)) {
        Some(SheetForm::Wide)
    } else {
        None
    }
}

/// A CSV file's rows of trimmed text cells (header included), with their 1-based rows.
pub(super) fn read_csv(path: &Path) -> Result<Rows, FileError> {
    let text = CsvText::read(path)?;
    let mut builder = csv::ReaderBuilder::new();
    builder.has_headers(false).flexible(true);
    let mut rows = Vec::new();
    for record in text.reader(&builder).records() {
        let record = record.map_err(|e| {
            let row = text.line(e.position());
            FileError::invalid(path, Location::Row(row), format!("unreadable CSV: {e}"))
        })?;
        let row = text.line(record.position());
        rows.push((row, record.iter().map(|c| c.trim().to_string()).collect()));
    }
    Ok(rows)
}

type Unreadable = BTreeMap<(u64, usize), &'static str>;
/// Rows of text cells with their 1-based row numbers.
pub(super) type Rows = Vec<(u64, Vec<String>)>;

fn read_xlsx(path: &Path) -> Result<(Rows, Unreadable), FileError> {
    let unreadable_book =
        |e: String| FileError::invalid(path, Location::File, format!("unreadable workbook: {e}"));
    let is_zip = path.extension().is_some_and(|e| {
        ["xlsx", "xlsm", "xlam", "xlsb"]
            .iter()
            .any(|z| e.eq_ignore_ascii_case(z))
    });
    if is_zip {
        super::workbook_bounds::check_workbook_parts(path)?;
    }
    let mut workbook =
        calamine::open_workbook_auto(path).map_err(|e| unreadable_book(e.to_string()))?;
    let range = workbook
        .worksheet_range_at(0)
        .ok_or_else(|| unreadable_book("it has no worksheet".into()))?
        .map_err(|e| unreadable_book(e.to_string()))?;
    let mut unreadable = Unreadable::new();
    for (row, col, cell) in range.used_cells() {
        let kind = match cell {
            Data::DateTime(_) | Data::DateTimeIso(_) | Data::DurationIso(_) => DATE_CELL,
            Data::Error(_) => ERROR_CELL,
            _ => continue,
        };
        let (r, c) = absolute(&range, row, col);
        unreadable.insert((r, c), kind);
    }
    let first_sheet = workbook.sheet_names().first().cloned();
    if let Some(Ok(formulas)) = first_sheet.map(|name| workbook.worksheet_formula(&name)) {
        for (row, col, formula) in formulas.used_cells() {
            let (r, c) = absolute(&formulas, row, col);
            let value = range.get_value((r as u32 - 1, c as u32));
            if !formula.is_empty() && value.is_none_or(|v| cell_text(v).is_empty()) {
                unreadable.insert((r, c), FORMULA_WITHOUT_VALUE);
            }
        }
    }
    let first_row = range.start().map_or(0, |(r, _)| r);
    let first_col = range.start().map_or(0, |(_, c)| c) as usize;
    let rows = range
        .rows()
        .enumerate()
        .map(|(i, cells)| {
            let mut row: Vec<String> = vec![String::new(); first_col];
            row.extend(cells.iter().map(cell_text));
            (u64::from(first_row) + i as u64 + 1, row)
        })
        .filter(|(r, row)| {
            row.iter().any(|c| !c.is_empty()) || unreadable.keys().any(|(u, _)| u == r)
        })
        .collect();
    Ok((rows, unreadable))
}

/// A cell of `range` at (row, column) relative to its start, as a 1-based row and a
/// 0-based column of the worksheet.
fn absolute<T: calamine::CellType>(
    range: &calamine::Range<T>,
    row: usize,
    col: usize,
) -> (u64, usize) {
    let (r0, c0) = range.start().unwrap_or((0, 0));
    (u64::from(r0) + row as u64 + 1, c0 as usize + col)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_header_below_title_rows_is_found_and_the_titles_are_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("live.csv");
        std::fs::write(
            &path,
            "ARAT/FMA scores,,,,\nsession 2024,,,,\n\
             participant_id,condition_id,rater,item_id,score\nP01,C1,live,arat_01,3\n",
        )
        .unwrap();
        let sheet = read_sheet(&path).unwrap();
        assert_eq!(sheet.form, SheetForm::Long);
        assert_eq!(
            (sheet.header_row, sheet.title_rows.clone()),
            (3, vec![1, 2])
        );
        assert_eq!(
            sheet.rows,
            vec![(
                4,
                vec![
                    "P01".into(),
                    "C1".into(),
                    "live".into(),
                    "arat_01".into(),
                    "3".into()
                ]
            )]
        );
    }

    /// Formulas are covered by the bad-input matrix (tests/it/bad_input.rs), which can strip
    /// the saved value rust_xlsxwriter always writes.
    #[test]
    fn workbook_dates_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("P01.xlsx");
        let mut book = rust_xlsxwriter::Workbook::new();
        let sheet = book.add_worksheet();
        for (c, h) in [
            "participant_id",
            "condition_id",
            "rater",
            "arat_01",
            "arat_02",
            "arat_03",
        ]
        .iter()
        .enumerate()
        {
            sheet.write_string(0, c as u16, *h).unwrap();
        }
        for (c, v) in ["P01", "C1", "live"].iter().enumerate() {
            sheet.write_string(1, c as u16, *v).unwrap();
        }
        sheet.write_number(1, 3, 3.0).unwrap();
        let date = rust_xlsxwriter::ExcelDateTime::from_ymd(2024, 3, 5).unwrap();
        let format = rust_xlsxwriter::Format::new().set_num_format("yyyy-mm-dd");
        sheet
            .write_datetime_with_format(1, 4, &date, &format)
            .unwrap();
        sheet.write_number(1, 5, 2.0).unwrap();
        book.save(&path).unwrap();
        let read = read_sheet(&path).unwrap();
        assert_eq!(read.unreadable, BTreeMap::from([((2, 4), DATE_CELL)]));
    }

    #[test]
    fn a_sheet_without_a_header_is_not_a_score_sheet() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("notes.csv");
        std::fs::write(&path, "a,b\nc,d\n").unwrap();
        let err = read_sheet(&path).unwrap_err().to_string();
        assert!(
            err.contains("row 1") && err.contains("not a score sheet"),
            "{err}"
        );
    }
}
