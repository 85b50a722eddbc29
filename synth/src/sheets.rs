//! Score sheets as OTs keep them. Most participants' scores go to long-form CSVs, one per
//! rater (`scores/live.csv`, `scores/video.csv`); every fourth participant (P03, P07, …)
//! has a wide-form workbook `scores/P03.xlsx` instead — one row per session and rater, one
//! column per item, shortcut items left blank, a notes column — as a clinic's sheet looks.

use super::scores::shortcut_blanks;
use super::take::RecordedSession;
use crate::SynthError;
use ingest::study::Study;
use rust_xlsxwriter::{DocProperties, ExcelDateTime, Workbook};
use schema::raw::{ItemScore, SCORES_DIR, SCORE_WIDE_KEY_COLUMNS, SCORE_WIDE_NOTES_COLUMN};
use schema::Rater;
use std::path::Path;

/// Participants whose sheets are workbooks rather than CSV rows.
pub fn keeps_workbook(participant_index: usize) -> bool {
    participant_index % 4 == 2
}

/// Benign session notes an OT writes; never personal data.
const NOTES: [&str; 4] = [
    "",
    "bands re-tensioned between trials",
    "participant asked for a short rest",
    "",
];

/// Writes all score sheets; returns their paths relative to the study directory.
pub fn write_score_sheets(
    dir: &Path,
    study: &Study,
    recorded: &[RecordedSession],
) -> Result<Vec<String>, SynthError> {
    let mut files = Vec::new();
    for (r, rater) in Rater::ALL.iter().enumerate() {
        let name = format!("{SCORES_DIR}/{rater}.csv");
        let rows = recorded
            .iter()
            .filter(|s| !keeps_workbook(s.participant_index))
            .flat_map(|s| item_scores(study, s, *rater, &s.scores[r]));
        super::write_csv(&dir.join(&name), rows.collect::<Vec<_>>().iter())?;
        files.push(name);
    }
    let mut workbook_people: Vec<usize> = recorded
        .iter()
        .map(|s| s.participant_index)
        .filter(|&p| keeps_workbook(p))
        .collect();
    workbook_people.dedup();
    for p in workbook_people {
        let sessions: Vec<&RecordedSession> = recorded
            .iter()
            .filter(|s| s.participant_index == p)
            .collect();
        let name = format!("{SCORES_DIR}/{}.xlsx", sessions[0].session.participant_id);
        write_workbook(&dir.join(&name), study, &sessions)?;
        files.push(name);
    }
    Ok(files)
}

fn item_scores<'a>(
    study: &'a Study,
    s: &'a RecordedSession,
    rater: Rater,
    scores: &'a [u8],
) -> impl Iterator<Item = ItemScore> + 'a {
    study
        .items()
        .zip(scores)
        .map(move |((_, _, item), &score)| ItemScore {
            participant_id: s.session.participant_id.clone(),
            condition_id: s.session.condition_id.clone(),
            rater,
            item_id: item.id.clone(),
            score,
        })
}

fn write_workbook(
    path: &Path,
    study: &Study,
    sessions: &[&RecordedSession],
) -> Result<(), SynthError> {
    let xlsx = |source| SynthError::Xlsx {
        path: path.to_path_buf(),
        source,
    };
    let mut workbook = Workbook::new();
    // A fixed creation date keeps the file byte-identical between runs.
    let created = ExcelDateTime::from_ymd(2024, 3, 4).map_err(xlsx)?;
    workbook.set_properties(&DocProperties::new().set_creation_datetime(&created));
    let sheet = workbook.add_worksheet();
    sheet.set_name("scores").map_err(xlsx)?;
    let items: Vec<&str> = study.items().map(|(_, _, i)| i.id.as_str()).collect();
    let header = SCORE_WIDE_KEY_COLUMNS
        .iter()
        .copied()
        .chain(items.iter().copied())
        .chain([SCORE_WIDE_NOTES_COLUMN]);
    for (c, name) in header.enumerate() {
        sheet.write_string(0, c as u16, name).map_err(xlsx)?;
    }
    let mut row = 1u32;
    for s in sessions {
        for (r, rater) in Rater::ALL.iter().enumerate() {
            let scores = &s.scores[r];
            let keys = [
                s.session.participant_id.0.as_str(),
                s.session.condition_id.0.as_str(),
                rater.as_str(),
            ];
            for (c, key) in keys.iter().enumerate() {
                sheet.write_string(row, c as u16, *key).map_err(xlsx)?;
            }
            let blanks = shortcut_blanks(study, scores);
            for (k, (&score, blank)) in scores.iter().zip(blanks).enumerate() {
                if !blank {
                    sheet
                        .write_number(row, (keys.len() + k) as u16, score as f64)
                        .map_err(xlsx)?;
                }
            }
            let note = NOTES[(row as usize + s.session.order as usize) % NOTES.len()];
            if !note.is_empty() {
                sheet
                    .write_string(row, (keys.len() + items.len()) as u16, note)
                    .map_err(xlsx)?;
            }
            row += 1;
        }
    }
    workbook.save(path).map_err(xlsx)
}
