//! Score sheets: both forms and both file types read to the same scores; each broken rule
//! is reported with its file, row and column; Lyle's shortcut fills what an OT leaves out.

use ingest::study::Study;
use schema::raw::{Session, SessionStatus};
use schema::Severity;
use schema::{ConditionId, ParticipantId, Rater};
use scores::{check_sheets, read_sheet, score_vectors, ScoreSet, SessionList, SheetCheck};
use std::path::{Path, PathBuf};

fn study() -> Study {
    Study::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../ingest/recipes/datagrace/study.toml"
    )))
    .unwrap()
}

fn item_ids(study: &Study) -> Vec<String> {
    study.items().map(|(_, _, i)| i.id.clone()).collect()
}

fn session(p: &str, c: &str, status: SessionStatus) -> Session {
    Session {
        participant_id: ParticipantId(p.into()),
        condition_id: ConditionId(c.into()),
        order: 1,
        take_file: format!("takes/{p}_{c}.csv"),
        status,
        reason: if status == SessionStatus::Ok {
            String::new()
        } else {
            "technical error".into()
        },
        duplicate_of: String::new(),
    }
}

fn sessions() -> Vec<Session> {
    vec![
        session("P01", "C1", SessionStatus::Ok),
        session("P01", "C2", SessionStatus::Ok),
        session("P02", "C1", SessionStatus::Excluded),
    ]
}

/// Full marks on every item except a few, for one session and rater.
fn sheet_scores(study: &Study, rater: &str) -> Vec<(String, u8)> {
    study
        .items()
        .map(|(inst, _, item)| {
            let mut score = item.max(inst);
            if item.id == "fma_a_out_flexion_90_180"
                || (rater == "video" && item.id == "fma_d_time")
            {
                score = 1;
            }
            (item.id.clone(), score)
        })
        .collect()
}

fn long_csv(study: &Study) -> String {
    let mut text = String::from("participant_id,condition_id,rater,item_id,score\n");
    for c in ["C1", "C2"] {
        for rater in ["live", "video"] {
            for (item, score) in sheet_scores(study, rater) {
                text.push_str(&format!("P01,{c},{rater},{item},{score}\n"));
            }
        }
    }
    text
}

struct Files {
    _dir: tempfile::TempDir,
    path: PathBuf,
}

fn file(name: &str, text: &str) -> Files {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    Files { _dir: dir, path }
}

fn check(path: &Path) -> ScoreSet {
    let sessions = sessions();
    check_sheets(
        [read_sheet(path)],
        &study(),
        Some(SessionList {
            file: Path::new("sessions.csv"),
            sessions: &sessions,
        }),
    )
    .unwrap()
}

fn errors(set: &ScoreSet) -> Vec<String> {
    set.findings
        .iter()
        .filter(|f| f.severity == Severity::Error)
        .map(ToString::to_string)
        .collect()
}

#[test]
fn a_clean_long_sheet_gives_every_item_for_every_session_and_rater() {
    let study = study();
    let f = file("scores.csv", &long_csv(&study));
    let set = check(&f.path);
    assert!(set.findings.is_empty(), "{:?}", set.findings);
    assert_eq!(set.scores.len(), 2 * 2 * 46);
    let sigma = score_vectors(&study, &set);
    assert_eq!(sigma.len(), 2);
    let v = &sigma[0];
    assert_eq!(v.rater, Rater::Live);
    let k = v
        .items
        .iter()
        .position(|i| i == "fma_a_out_flexion_90_180")
        .unwrap();
    assert_eq!((v.scores[k], v.sigma[k]), (1, 0.5));
    assert_eq!(
        v.instruments,
        [("arat".to_string(), 39, 39), ("fma_ue".to_string(), 65, 66)]
    );
    assert_eq!(v.disagreements, [("fma_d_time".to_string(), 2, 1)]);
}

#[test]
fn each_broken_rule_is_reported_at_its_cell() {
    let study = study();
    let good = long_csv(&study);
    // Row numbers: the header is row 1; P01,C1,live,arat_01 is row 2, fma_a_reflex_flexors row 15.
    let cases: Vec<(&str, String, &str)> = vec![
        ("unknown item", good.replacen("P01,C1,live,arat_02,3", "P01,C1,live,arat_99,3", 1), "row 3, column `item_id`: item `arat_99` is not an item of study.toml"),
        ("4 on ARAT", good.replacen("P01,C1,live,arat_02,3", "P01,C1,live,arat_02,4", 1), "row 3, column `score`: `4` is not on the scale [0, 1, 2, 3] of item `arat_02`"),
        ("1 on a reflex item", good.replacen("P01,C1,live,fma_a_reflex_flexors,2", "P01,C1,live,fma_a_reflex_flexors,1", 1), "row 15, column `score`: `1` is not on the scale [0, 2] of item `fma_a_reflex_flexors`"),
        ("missing item", good.replacen("P01,C1,live,fma_c_mass_flexion,2\n", "", 1), "column `fma_c_mass_flexion`: item `fma_c_mass_flexion` has no score for P01-C1 (live)"),
        ("duplicate row", good.replacen("P01,C1,live,arat_02,3\n", "P01,C1,live,arat_02,3\nP01,C1,live,arat_02,3\n", 1), "row 4, column `score`: item `arat_02` of P01-C1 (live) is scored again; first at"),
        ("rater missing", good.lines().filter(|l| !l.starts_with("P01,C2,video")).map(|l| format!("{l}\n")).collect(), "sessions.csv: row 3, column `participant_id`: session P01-C2 has no scores from the video rater"),
        ("session not in sessions.csv", good.replace("P01,C2,", "P01,C3,"), "column `participant_id`: session P01-C3 is not in sessions.csv"),
        ("unknown condition", good.replacen("P01,C1,live,arat_01", "P01,C9,live,arat_01", 1), "row 2, column `condition_id`: condition `C9` is not in study.toml"),
        ("unknown rater", good.replacen("P01,C1,live,arat_01", "P01,C1,third,arat_01", 1), "row 2, column `rater`: rater `third` is neither `live` nor `video`"),
        ("a row wider than the header", good.replacen("P01,C1,live,arat_02,3", "P01,C1,live,arat_02,3,Ann", 1), "row 3: the row has 6 cells but the header has 5"),
        ("a column off the allow-list", good.replacen("score\n", "score,patient_name\n", 1), "row 1, column `patient_name`: column `patient_name` is not on the allow-list"),
    ];
    for (what, text, expected) in cases {
        let f = file("scores.csv", &text);
        let errs = errors(&check(&f.path));
        assert!(
            errs.iter().any(|e| e.contains(expected)),
            "{what}: expected `{expected}` in {errs:#?}"
        );
        assert!(
            errs.iter()
                .all(|e| e.contains("scores.csv") || e.contains("sessions.csv")),
            "{what}: every error names its file"
        );
    }
}

#[test]
fn a_rater_whose_every_score_is_off_the_scale_has_recorded_nothing() {
    let study = study();
    let text: String = long_csv(&study)
        .lines()
        .map(|l| match l.strip_prefix("P01,C2,video,") {
            Some(rest) => format!("P01,C2,video,{},9\n", rest.split(',').next().unwrap()),
            None => format!("{l}\n"),
        })
        .collect();
    let f = file("scores.csv", &text);
    let errs = errors(&check(&f.path));
    assert_eq!(
        errs.iter()
            .filter(|e| e.contains("`9` is not on the scale"))
            .count(),
        46
    );
    assert!(
        errs.iter()
            .any(|e| e.contains("session P01-C2 has no scores from the video rater")),
        "{errs:#?}"
    );
}

#[test]
fn scores_for_an_excluded_session_are_ignored_with_a_warning() {
    let study = study();
    let mut text = long_csv(&study);
    text.push_str("P02,C1,live,arat_01,3\n");
    let f = file("scores.csv", &text);
    let set = check(&f.path);
    assert!(errors(&set).is_empty());
    assert!(set
        .findings
        .iter()
        .any(|w| w.check == SheetCheck::ExcludedSession));
    assert!(set.scores.iter().all(|s| s.participant.0 == "P01"));
}

/// A wide sheet: one row per session and rater, shortcut items left blank, a notes column.
fn wide_rows(study: &Study) -> (Vec<String>, Vec<Vec<String>>) {
    let ids = item_ids(study);
    let mut header = vec![
        "participant_id".to_string(),
        "condition_id".into(),
        "rater".into(),
    ];
    header.extend(ids.iter().cloned());
    header.push("notes".into());
    let mut rows = Vec::new();
    for c in ["C1", "C2"] {
        for rater in ["live", "video"] {
            let mut row = vec!["P01".to_string(), c.to_string(), rater.to_string()];
            for (item, score) in sheet_scores(study, rater) {
                // ARAT items 2-6, 8-10, 18-19 are decided by item 1 of their subtest (3).
                let decided = [
                    "arat_02", "arat_03", "arat_04", "arat_05", "arat_06", "arat_08", "arat_09",
                    "arat_10", "arat_18", "arat_19",
                ];
                row.push(if decided.contains(&item.as_str()) {
                    String::new()
                } else {
                    score.to_string()
                });
            }
            row.push(if c == "C2" {
                "bands re-tensioned".into()
            } else {
                String::new()
            });
            rows.push(row);
        }
    }
    (header, rows)
}

#[test]
fn xlsx_and_csv_copies_of_a_sheet_give_the_same_sigma_as_the_long_form() {
    let study = study();
    let (header, rows) = wide_rows(&study);
    let dir = tempfile::tempdir().unwrap();
    let csv_path = dir.path().join("P01.csv");
    let mut text = header.join(",") + "\n";
    for r in &rows {
        text += &(r.join(",") + "\n");
    }
    std::fs::write(&csv_path, text).unwrap();
    let xlsx_path = dir.path().join("P01.xlsx");
    let mut wb = rust_xlsxwriter::Workbook::new();
    let ws = wb.add_worksheet();
    for (c, h) in header.iter().enumerate() {
        ws.write_string(0, c as u16, h).unwrap();
    }
    for (r, row) in rows.iter().enumerate() {
        for (c, cell) in row.iter().enumerate() {
            match cell.parse::<f64>() {
                Ok(v) if c >= 3 => ws
                    .write_number(r as u32 + 1, c as u16, v)
                    .map(drop)
                    .unwrap(),
                _ if cell.is_empty() => {}
                _ => ws
                    .write_string(r as u32 + 1, c as u16, cell)
                    .map(drop)
                    .unwrap(),
            }
        }
    }
    wb.save(&xlsx_path).unwrap();
    let long = file("long.csv", &long_csv(&study));

    let sigma = |path: &Path| score_vectors(&study, &check(path));
    let (from_csv, from_xlsx, from_long) = (sigma(&csv_path), sigma(&xlsx_path), sigma(&long.path));
    assert_eq!(from_csv, from_xlsx);
    assert_eq!(from_csv, from_long);
    let set = check(&xlsx_path);
    assert!(set.findings.is_empty(), "{:?}", set.findings);
    assert_eq!(
        set.scores.iter().filter(|s| s.from_shortcut).count(),
        4 * 10
    );
}

#[test]
fn a_recorded_score_that_contradicts_the_shortcut_is_kept_with_a_warning() {
    let study = study();
    let text = long_csv(&study).replacen("P01,C1,live,arat_03,3", "P01,C1,live,arat_03,2", 1);
    let f = file("scores.csv", &text);
    let set = check(&f.path);
    let warning = set
        .findings
        .iter()
        .find(|w| w.check == SheetCheck::ShortcutInconsistent)
        .expect("a warning");
    assert_eq!(
        (warning.severity, warning.row),
        (Severity::Warning, Some(4))
    );
    assert_eq!(
        set.score(
            &ParticipantId("P01".into()),
            &ConditionId("C1".into()),
            Rater::Live,
            "arat_03"
        ),
        Some(2)
    );
}

#[test]
fn personal_data_in_notes_is_flagged_where_it_is() {
    let study = study();
    let (header, mut rows) = wide_rows(&study);
    *rows[1].last_mut().unwrap() = "rescheduled: call Mrs Jones on 0161 496 0000".into();
    let mut text = header.join(",") + "\n";
    for r in &rows {
        text += &(r.join(",") + "\n");
    }
    let f = file("P01.csv", &text);
    let set = check(&f.path);
    let flagged: Vec<String> = set
        .findings
        .iter()
        .filter(|w| w.check == SheetCheck::PersonalData)
        .map(ToString::to_string)
        .collect();
    assert_eq!(flagged.len(), 2, "{flagged:?}");
    assert!(
        flagged[0].contains("row 3, column `notes`") && flagged[0].contains("a phone number"),
        "{flagged:?}"
    );
    assert!(flagged[1].contains("a person's name"));
}

/// The index every score lookup relies on: `ScoreSet::score` binary-searches the scores,
/// so they must be sorted by (participant, condition, rater, study item order) however the
/// sheets list them. Checked on 300 participants whose rows arrive in reverse.
#[test]
fn the_scores_of_a_large_study_are_indexed_for_binary_search() {
    let study = study();
    let order: std::collections::BTreeMap<String, usize> = item_ids(&study)
        .into_iter()
        .enumerate()
        .map(|(k, id)| (id, k))
        .collect();
    let participants: Vec<String> = (1..=300).map(|p| format!("P{p:03}")).collect();
    let mut rows = Vec::new();
    let mut sessions = Vec::new();
    for p in &participants {
        for c in ["C1", "C2"] {
            sessions.push(session(p, c, SessionStatus::Ok));
            for rater in ["live", "video"] {
                for (item, score) in sheet_scores(&study, rater) {
                    rows.push(format!("{p},{c},{rater},{item},{score}\n"));
                }
            }
        }
    }
    rows.reverse();
    let text = String::from("participant_id,condition_id,rater,item_id,score\n") + &rows.concat();
    let f = file("scores.csv", &text);
    let set = check_sheets(
        [read_sheet(&f.path)],
        &study,
        Some(SessionList {
            file: Path::new("sessions.csv"),
            sessions: &sessions,
        }),
    )
    .unwrap();
    assert!(errors(&set).is_empty(), "{:?}", errors(&set));
    assert_eq!(set.scores.len(), rows.len());
    let key = |s: &scores::ItemScore| {
        (
            s.participant.clone(),
            s.condition.clone(),
            s.rater,
            order[&s.item],
        )
    };
    assert!(set.scores.windows(2).all(|w| key(&w[0]) < key(&w[1])));
    let (p, c) = (ParticipantId("P150".into()), ConditionId("C2".into()));
    assert_eq!(set.score(&p, &c, Rater::Video, "fma_d_time"), Some(1));
    assert_eq!(set.score(&p, &c, Rater::Live, "fma_d_time"), Some(2));
}
