//! Item-level OT score sheets (docs/scores.md): reading long- and wide-form sheets from
//! CSV and XLSX, checking them against the instruments of study.toml and the sessions,
//! Lyle's ARAT shortcut, inter-rater agreement (Cohen's kappa), each user's score vector
//! σ, and the guard that keeps personal data out.

mod check;
pub mod kappa;
pub mod redcap;
pub mod report;
mod sheet;
mod sigma;
mod workbook_bounds;

pub use check::{check_sheets, ScoreSet, SessionList};
pub use sheet::{read_sheet, Sheet, SheetForm};
pub use sigma::{score_vectors, ScoreVector};

use schema::Severity;
use schema::{ConditionId, ParticipantId, Rater};
use serde::Serialize;
use std::path::Path;
use std::sync::Arc;

/// One item score, with the cell it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ItemScore {
    pub participant: ParticipantId,
    pub condition: ConditionId,
    pub rater: Rater,
    pub item: String,
    pub score: u8,
    /// Filled in from Lyle's shortcut rather than recorded.
    pub from_shortcut: bool,
}

/// Where a value sits: file, 1-based row (header = 1), column name. The file is shared by
/// every cell of its sheet: a study's sheets hold millions of cells at scale.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CellRef {
    pub file: Arc<Path>,
    pub row: u64,
    /// Shared by the column's cells, as the file is by the sheet's.
    pub column: Arc<str>,
}

/// A problem in a score sheet.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SheetFinding {
    pub severity: Severity,
    pub check: SheetCheck,
    pub file: String,
    pub row: Option<u64>,
    pub column: Option<String>,
    pub message: String,
}

impl SheetFinding {
    fn at(severity: Severity, check: SheetCheck, cell: &CellRef, message: String) -> SheetFinding {
        SheetFinding {
            severity,
            check,
            file: cell.file.display().to_string(),
            row: (cell.row > 0).then_some(cell.row),
            column: (!cell.column.is_empty()).then(|| cell.column.to_string()),
            message,
        }
    }
}

/// A score-sheet check (docs/scores.md), named as `validate --json` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SheetCheck {
    ColumnNotAllowed,
    DuplicateColumn,
    DuplicateScore,
    MissingItem,
    MissingKey,
    MissingRater,
    RowTooWide,
    ScoreOutOfScale,
    UnknownCondition,
    UnknownItem,
    UnknownRater,
    UnknownSession,
    UnreadableCell,
    TitleRows,
    PersonalData,
    ExcludedSession,
    ShortcutInconsistent,
}

impl SheetCheck {
    /// Its machine-readable name: `unknown_item`, `missing_rater`, ….
    pub fn name(self) -> &'static str {
        use SheetCheck::*;
        match self {
            ColumnNotAllowed => "column_not_allowed",
            DuplicateColumn => "duplicate_column",
            DuplicateScore => "duplicate_score",
            MissingItem => "missing_item",
            MissingKey => "missing_key",
            MissingRater => "missing_rater",
            RowTooWide => "row_too_wide",
            ScoreOutOfScale => "score_out_of_scale",
            UnknownCondition => "unknown_condition",
            UnknownItem => "unknown_item",
            UnknownRater => "unknown_rater",
            UnknownSession => "unknown_session",
            UnreadableCell => "unreadable_cell",
            TitleRows => "title_rows",
            PersonalData => "personal_data",
            ExcludedSession => "excluded_session",
            ShortcutInconsistent => "shortcut_inconsistent",
        }
    }
}

impl std::fmt::Display for SheetCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::fmt::Display for SheetFinding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.severity.name(), self.file)?;
        match (&self.row, &self.column) {
            (Some(r), Some(c)) => write!(f, ": row {r}, column `{c}`")?,
            (Some(r), None) => write!(f, ": row {r}")?,
            _ => {}
        }
        write!(f, ": {}", self.message)
    }
}
