//! Checking score sheets against study.toml and sessions.csv, and expanding Lyle's ARAT
//! shortcut. Every finding names the file, row and column.

use super::sheet::{Sheet, SheetForm};
use super::{CellRef, ItemScore, SheetCheck, SheetFinding};
use ingest::pii::scan_free_text;
use ingest::study::{Shortcut, Study};
use ingest::FileError;
use schema::raw::{
    Session, SessionStatus, SCORE_LONG_COLUMNS, SCORE_WIDE_KEY_COLUMNS, SCORE_WIDE_NOTES_COLUMN,
};
use schema::Severity;
use schema::{ConditionId, ParticipantId, Rater};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// Checked scores: every item of every (session, rater) sheet, sorted by participant,
/// condition and rater, then in study item order (what [`ScoreSet::score`] looks up by).
#[derive(Debug, Clone, Serialize)]
pub struct ScoreSet {
    pub scores: Vec<ItemScore>,
    pub findings: Vec<SheetFinding>,
}

impl ScoreSet {
    pub fn errors(&self) -> usize {
        ingest::qc::errors_among(self.findings.iter().map(|f| f.severity))
    }

    pub fn warnings(&self) -> usize {
        self.findings.len() - self.errors()
    }

    /// The score a rater gave an item of a session.
    pub fn score(
        &self,
        participant: &ParticipantId,
        condition: &ConditionId,
        rater: Rater,
        item: &str,
    ) -> Option<u8> {
        self.sheet(participant, condition, rater)
            .iter()
            .find(|s| s.item == item)
            .map(|s| s.score)
    }

    /// The scores a rater gave a session, in study item order.
    pub fn sheet(
        &self,
        participant: &ParticipantId,
        condition: &ConditionId,
        rater: Rater,
    ) -> &[ItemScore] {
        // The scores are sorted by session and rater: find the sheet's block.
        fn sheet(s: &ItemScore) -> (&ParticipantId, &ConditionId, Rater) {
            (&s.participant, &s.condition, s.rater)
        }
        let wanted = (participant, condition, rater);
        let start = self.scores.partition_point(|s| sheet(s) < wanted);
        let len = self.scores[start..].partition_point(|s| sheet(s) == wanted);
        &self.scores[start..start + len]
    }
}

/// An item of the study, where it sits.
struct ItemInfo {
    order: usize,
    scale: Vec<u8>,
}

/// The study's items by id.
type Items<'s> = BTreeMap<&'s str, ItemInfo>;

/// The sessions the sheets are checked against, with the file they came from.
pub struct SessionList<'a> {
    pub file: &'a Path,
    pub sessions: &'a [Session],
}

type Key = (ParticipantId, ConditionId, Rater);

/// The sessions by participant and condition: each score row looks its session up in
/// log(sessions), not by a scan of them all (which made checking the sheets quadratic).
struct SessionIndex<'a> {
    file: &'a Path,
    by_key: BTreeMap<(&'a ParticipantId, &'a ConditionId), &'a Session>,
}

impl<'a> SessionIndex<'a> {
    fn new(list: &SessionList<'a>) -> SessionIndex<'a> {
        let mut by_key = BTreeMap::new();
        for s in list.sessions {
            by_key
                .entry((&s.participant_id, &s.condition_id))
                .or_insert(s);
        }
        SessionIndex {
            file: list.file,
            by_key,
        }
    }
}

struct Recorded {
    score: Option<u8>,
    cell: CellRef,
}

/// What one (session, rater) sheet recorded, by item order.
type SheetScores = Vec<Option<Recorded>>;

/// Every sheet's scores so far.
type RecordedSheets = BTreeMap<Key, SheetScores>;

/// Checks sheets as `sheets` reads them, one at a time: only the scores found so far are
/// held, not every sheet's text (a study of 11,000 participants has 88,000 sheets).
pub fn check_sheets(
    sheets: impl IntoIterator<Item = Result<Sheet, FileError>>,
    study: &Study,
    sessions: Option<SessionList>,
) -> Result<ScoreSet, FileError> {
    let items: Items = study
        .items()
        .enumerate()
        .map(|(order, (inst, _, item))| {
            (
                item.id.as_str(),
                ItemInfo {
                    order,
                    scale: item.scale(inst).to_vec(),
                },
            )
        })
        .collect();
    let mut findings = Vec::new();
    let mut recorded = RecordedSheets::new();
    let index = sessions.as_ref().map(SessionIndex::new);
    for sheet in sheets {
        read_rows(
            &sheet?,
            study,
            &items,
            index.as_ref(),
            &mut recorded,
            &mut findings,
        );
    }
    let mut scores = Vec::new();
    for (key, sheet) in &recorded {
        complete(study, key, sheet, &mut scores, &mut findings);
    }
    if let Some(list) = &sessions {
        check_raters(list, &recorded, &mut findings);
    }
    // In order by construction: the sheets by key, each sheet's items in study order.
    debug_assert!(scores.is_sorted_by_key(|s| (
        (&s.participant, &s.condition, s.rater),
        items[s.item.as_str()].order
    )));
    Ok(ScoreSet { scores, findings })
}

fn error(findings: &mut Vec<SheetFinding>, check: SheetCheck, cell: &CellRef, message: String) {
    findings.push(SheetFinding::at(Severity::Error, check, cell, message));
}

/// Column roles of a sheet, after the allow-list check.
enum Column {
    Participant,
    Condition,
    Rater,
    ItemId,
    Score,
    Notes,
    /// The item of this order.
    Item(usize),
}

fn columns(sheet: &Sheet, items: &Items, findings: &mut Vec<SheetFinding>) -> Vec<Option<Column>> {
    let at = |name: &str| CellRef {
        file: sheet.file.clone(),
        row: sheet.header_row,
        column: name.into(),
    };
    let mut seen: Vec<&str> = Vec::new();
    let mut out = Vec::new();
    for name in &sheet.header {
        if seen.contains(&name.as_str()) {
            error(
                findings,
                SheetCheck::DuplicateColumn,
                &at(name),
                "column appears twice".into(),
            );
            out.push(None);
            continue;
        }
        seen.push(name);
        let role = match name.as_str() {
            "participant_id" => Some(Column::Participant),
            "condition_id" => Some(Column::Condition),
            "rater" => Some(Column::Rater),
            "item_id" if sheet.form == SheetForm::Long => Some(Column::ItemId),
            "score" if sheet.form == SheetForm::Long => Some(Column::Score),
            n if n == SCORE_WIDE_NOTES_COLUMN => Some(Column::Notes),
            n if sheet.form == SheetForm::Wide => items.get(n).map(|i| Column::Item(i.order)),
            _ => None,
        };
        if role.is_none() {
            let allowed = match sheet.form {
                SheetForm::Long => format!(
                    "{}, {SCORE_WIDE_NOTES_COLUMN}",
                    SCORE_LONG_COLUMNS.join(", ")
                ),
                SheetForm::Wide => format!(
                    "{}, the item ids of study.toml, {SCORE_WIDE_NOTES_COLUMN}",
                    SCORE_WIDE_KEY_COLUMNS.join(", ")
                ),
            };
            error(
                findings,
                SheetCheck::ColumnNotAllowed,
                &at(name),
                format!("column `{name}` is not on the allow-list ({allowed}); remove it — it may carry personal data"),
            );
        }
        out.push(role);
    }
    out
}

fn read_rows(
    sheet: &Sheet,
    study: &Study,
    items: &Items,
    sessions: Option<&SessionIndex>,
    recorded: &mut RecordedSheets,
    findings: &mut Vec<SheetFinding>,
) {
    if let (Some(first), Some(last)) = (sheet.title_rows.first(), sheet.title_rows.last()) {
        let at = CellRef {
            file: sheet.file.clone(),
            row: *first,
            column: "".into(),
        };
        let rows = if first == last {
            format!("row {first}")
        } else {
            format!("rows {first}–{last}")
        };
        findings.push(SheetFinding::at(
            Severity::Warning,
            SheetCheck::TitleRows,
            &at,
            format!(
                "{rows} above the header (row {}) are read as a title and skipped",
                sheet.header_row
            ),
        ));
    }
    let roles = columns(sheet, items, findings);
    let position =
        |want: fn(&Column) -> bool| roles.iter().position(|r| r.as_ref().is_some_and(want));
    let key_columns = [
        position(|c| matches!(c, Column::Participant)),
        position(|c| matches!(c, Column::Condition)),
        position(|c| matches!(c, Column::Rater)),
    ];
    if key_columns.iter().any(Option::is_none) {
        return; // reported by the allow-list or form check
    }
    let names: Vec<Arc<str>> = sheet.header.iter().map(|h| Arc::from(h.as_str())).collect();
    // Item id and scale by study order: a cell finds its item by index, not by its id.
    let mut by_order: Vec<(&str, &[u8])> = vec![("", &[]); items.len()];
    for (id, info) in items {
        by_order[info.order] = (id, &info.scale);
    }
    for (row, cells) in &sheet.rows {
        let cell = |j: usize| CellRef {
            file: sheet.file.clone(),
            row: *row,
            column: names[j].clone(),
        };
        if cells.iter().skip(sheet.header.len()).any(|c| !c.is_empty()) {
            let at = CellRef {
                file: sheet.file.clone(),
                row: *row,
                column: "".into(),
            };
            let message = format!(
                "the row has {} cells but the header has {}",
                cells.len(),
                sheet.header.len()
            );
            error(findings, SheetCheck::RowTooWide, &at, message);
            continue;
        }
        let unreadable = |j: usize| sheet.unreadable.get(&(*row, j));
        for j in 0..sheet.header.len() {
            if let Some(problem) = unreadable(j) {
                error(
                    findings,
                    SheetCheck::UnreadableCell,
                    &cell(j),
                    problem.to_string(),
                );
            }
        }
        let text = |j: usize| cells.get(j).map(String::as_str).unwrap_or("");
        let Some(key) = row_key(study, &key_columns, &text, &cell, sessions, findings) else {
            continue;
        };
        // The row's sheet, looked up once for all its cells and put back after them.
        let mut scored = recorded.remove(&key);
        let mut keep = |order: usize, text: &str, cell: CellRef, findings: &mut _| {
            let (item, scale) = by_order[order];
            let found = Found {
                key: &key,
                item,
                order,
                scale,
                text,
                cell,
            };
            record(found, &mut scored, by_order.len(), findings)
        };
        for (j, role) in roles.iter().enumerate() {
            match role {
                Some(Column::Item(_)) if unreadable(j).is_some() => {}
                Some(Column::Notes) => {
                    for hit in scan_free_text(text(j)) {
                        findings.push(SheetFinding::at(
                            Severity::Warning,
                            SheetCheck::PersonalData,
                            &cell(j),
                            format!("the note looks like it holds {hit}; notes never enter a release, but remove it from the sheet"),
                        ));
                    }
                }
                Some(Column::Item(order)) => keep(*order, text(j), cell(j), findings),
                Some(Column::ItemId) => {
                    let item = text(j);
                    let score_at = position(|c| matches!(c, Column::Score)).unwrap_or(j);
                    if unreadable(score_at).is_some() {
                        continue;
                    }
                    match items.get(item) {
                        None => error(
                            findings,
                            SheetCheck::UnknownItem,
                            &cell(j),
                            format!("item `{item}` is not an item of study.toml"),
                        ),
                        Some(info) => keep(info.order, text(score_at), cell(score_at), findings),
                    }
                }
                _ => {}
            }
        }
        if let Some(sheet) = scored {
            recorded.insert(key, sheet);
        }
    }
}

fn row_key<'a>(
    study: &Study,
    [p, c, r]: &[Option<usize>; 3],
    text: &dyn Fn(usize) -> &'a str,
    cell: &dyn Fn(usize) -> CellRef,
    sessions: Option<&SessionIndex>,
    findings: &mut Vec<SheetFinding>,
) -> Option<Key> {
    let (p, c, r) = (p.unwrap(), c.unwrap(), r.unwrap());
    let participant = ParticipantId(text(p).to_string());
    let condition = ConditionId(text(c).to_string());
    if participant.0.is_empty() {
        error(
            findings,
            SheetCheck::MissingKey,
            &cell(p),
            "the participant id is empty".into(),
        );
        return None;
    }
    if study.condition(&condition).is_none() {
        error(
            findings,
            SheetCheck::UnknownCondition,
            &cell(c),
            format!("condition `{condition}` is not in study.toml"),
        );
        return None;
    }
    let rater = match Rater::parse(text(r)) {
        Some(rater) => rater,
        None => {
            let other = text(r);
            error(
                findings,
                SheetCheck::UnknownRater,
                &cell(r),
                format!("rater `{other}` is neither `live` nor `video`"),
            );
            return None;
        }
    };
    if let Some(list) = sessions {
        match list.by_key.get(&(&participant, &condition)) {
            None => {
                error(
                    findings,
                    SheetCheck::UnknownSession,
                    &cell(p),
                    format!(
                        "session {participant}-{condition} is not in {}",
                        list.file.display()
                    ),
                );
                return None;
            }
            Some(s) if s.status == SessionStatus::Excluded => {
                findings.push(SheetFinding::at(
                    Severity::Warning,
                    SheetCheck::ExcludedSession,
                    &cell(p),
                    format!(
                        "session {participant}-{condition} is excluded; its scores are ignored"
                    ),
                ));
                return None;
            }
            Some(_) => {}
        }
    }
    Some((participant, condition, rater))
}

/// A score found in a sheet: its session and rater, item, the item's scale, the cell's
/// text and where it is.
struct Found<'a> {
    key: &'a Key,
    item: &'a str,
    /// The item's place in study order.
    order: usize,
    scale: &'a [u8],
    text: &'a str,
    cell: CellRef,
}

/// Records `found` in its (session, rater) sheet, made with the sheet's first score,
/// unless it is off the scale or the item is scored already.
fn record(
    found: Found,
    sheet: &mut Option<SheetScores>,
    items: usize,
    findings: &mut Vec<SheetFinding>,
) {
    let Found {
        key,
        item,
        order,
        scale,
        text,
        cell,
    } = found;
    let score = if text.is_empty() {
        None
    } else {
        match text.parse::<u8>() {
            Ok(s) if scale.contains(&s) => Some(s),
            _ => {
                error(
                    findings,
                    SheetCheck::ScoreOutOfScale,
                    &cell,
                    format!("`{text}` is not on the scale {scale:?} of item `{item}`"),
                );
                return;
            }
        }
    };
    let slot = &mut sheet.get_or_insert_with(|| (0..items).map(|_| None).collect())[order];
    if let Some(first) = slot {
        error(
            findings,
            SheetCheck::DuplicateScore,
            &cell,
            format!(
                "item `{item}` of {}-{} ({}) is scored again; first at {} row {}",
                key.0,
                key.1,
                key.2,
                first.cell.file.display(),
                first.cell.row
            ),
        );
        return;
    }
    *slot = Some(Recorded { score, cell });
}

/// Fills the items Lyle's shortcut decides, warns where recorded scores contradict it,
/// and reports items that stay unscored.
fn complete(
    study: &Study,
    key: &Key,
    sheet: &SheetScores,
    scores: &mut Vec<ItemScore>,
    findings: &mut Vec<SheetFinding>,
) {
    // A (session, rater) is recorded with its first score, so it has a cell to point at:
    // that of the item whose id sorts first.
    let ids = study.items().map(|(_, _, item)| item.id.as_str());
    let Some(anchor) = ids
        .zip(sheet)
        .filter_map(|(id, r)| Some((id, r.as_ref()?)))
        .min_by_key(|(id, _)| *id)
        .map(|(_, r)| r.cell.clone())
    else {
        return;
    };
    let mut first_of_subtest = 0;
    for instrument in &study.instruments {
        for sub in &instrument.subtests {
            let at = &sheet[first_of_subtest..first_of_subtest + sub.items.len()];
            first_of_subtest += sub.items.len();
            let got = |k: usize| at[k].as_ref().and_then(|r| r.score);
            let top = sub.items[0].max(instrument);
            let decided = match (sub.shortcut, got(0)) {
                (Some(_), Some(first)) if first == top => Some(Fill::Max),
                (Some(Shortcut::Lyle), Some(_)) if sub.items.len() > 1 && got(1) == Some(0) => {
                    Some(Fill::Zero)
                }
                (Some(Shortcut::LyleSingleItem), Some(0)) => Some(Fill::Zero),
                _ => None,
            };
            for (k, item) in sub.items.iter().enumerate() {
                let max = item.max(instrument);
                let implied = decided.map(|d| if d == Fill::Max { max } else { 0 });
                let from_shortcut = got(k).is_none() && implied.is_some();
                let Some(score) = got(k).or(implied) else {
                    let cell = at[k].as_ref().map_or(anchor.clone(), |r| r.cell.clone());
                    let cell = CellRef {
                        column: item.id.as_str().into(),
                        ..cell
                    };
                    error(
                        findings,
                        SheetCheck::MissingItem,
                        &cell,
                        format!(
                            "item `{}` has no score for {}-{} ({})",
                            item.id, key.0, key.1, key.2
                        ),
                    );
                    continue;
                };
                if let (Some(implied), Some(given), Some(r)) = (implied, got(k), &at[k]) {
                    if implied != given && k > 0 {
                        findings.push(SheetFinding::at(
                            Severity::Warning,
                            SheetCheck::ShortcutInconsistent,
                            &r.cell,
                            format!(
                                "Lyle's shortcut on `{}` implies {implied} for `{}`, but {given} is recorded; the recorded score is kept",
                                sub.items[0].id, item.id
                            ),
                        ));
                    }
                }
                scores.push(ItemScore {
                    participant: key.0.clone(),
                    condition: key.1.clone(),
                    rater: key.2,
                    item: item.id.clone(),
                    score,
                    from_shortcut,
                });
            }
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Fill {
    Max,
    Zero,
}

fn check_raters(list: &SessionList, recorded: &RecordedSheets, findings: &mut Vec<SheetFinding>) {
    for (i, s) in list.sessions.iter().enumerate() {
        if s.status != SessionStatus::Ok {
            continue;
        }
        for rater in Rater::ALL {
            if !recorded.contains_key(&(s.participant_id.clone(), s.condition_id.clone(), rater)) {
                let cell = CellRef {
                    file: Arc::from(list.file),
                    row: i as u64 + 2,
                    column: "participant_id".into(),
                };
                error(
                    findings,
                    SheetCheck::MissingRater,
                    &cell,
                    format!(
                        "session {}-{} has no scores from the {rater} rater",
                        s.participant_id, s.condition_id
                    ),
                );
            }
        }
    }
}
