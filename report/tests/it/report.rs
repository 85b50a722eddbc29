//! `datagrace report` and `validate --report`: one self-contained page, the same bytes for
//! the same input, every user and section present, numbers that agree with the tables
//! they summarise; no report of a damaged release. Rendering in a real browser is checked
//! in CI (scripts/interop/report_browser.py).

use crate::common::{damaged_copy, shared_release};
use release_reader::read::Release;
use release_views::labels::{LabelBook, Union};
use report::{raw_report, release_report};

fn users_of(html: &str) -> Vec<&str> {
    html.split("data-user=\"")
        .skip(1)
        .map(|s| &s[..s.find('"').unwrap()])
        .collect()
}

#[test]
fn a_release_report_holds_every_section_and_user_and_is_the_same_bytes_twice() {
    let (_, built) = shared_release();
    let html = release_report(&built.dir).unwrap();
    assert_eq!(html, release_report(&built.dir).unwrap());
    for section in ["overview", "users", "cohort", "agreement", "splits"] {
        assert!(
            html.contains(&format!("data-section=\"{section}\"")),
            "{section}"
        );
    }
    let release = Release::open(&built.dir).unwrap();
    let takes = release.table(schema::Table::Takes).unwrap();
    assert_eq!(users_of(&html), takes.strings("user_id").unwrap());
    assert!(html.contains(&built.manifest_sha256));
    // Self-contained: nothing is fetched, and every figure says what it shows.
    assert!(!html.contains("src=") && !html.contains("href=\"http") && !html.contains("<script"));
    let figures = html.matches("<svg").count();
    assert!(figures > 6 * built.users);
    assert_eq!(html.matches("role=\"img\"><title>").count(), figures);
    assert_eq!(html.matches("</title><desc>").count(), figures);
}

#[test]
fn each_users_share_of_theta_union_is_its_inside_labels() {
    let (_, built) = shared_release();
    let html = release_report(&built.dir).unwrap();
    let release = Release::open(&built.dir).unwrap();
    let union = Union::read(&release).unwrap();
    let book = LabelBook::read(&release, &union).unwrap();
    assert_eq!(union.len(), built.union_points);
    for (user, truth) in book.users.iter().zip(&book.truth) {
        let inside = truth.count();
        let share = 100.0 * inside as f64 / union.len() as f64;
        let note = format!(
            "fROM {inside} mesh points ({share:.1} % of Θ_union's {})",
            union.len()
        );
        let block = &html[html.find(&format!("data-user=\"{user}\"")).unwrap()..];
        assert!(block[..2000].contains(&note), "{user}: {note}");
    }
}

#[test]
fn the_confusion_matrices_count_what_agreement_parquet_counts() {
    let (_, built) = shared_release();
    let html = release_report(&built.dir).unwrap();
    let release = Release::open(&built.dir).unwrap();
    let agreement = release.table(schema::Table::Agreement).unwrap();
    let (scopes, ids) = (
        agreement.strings("scope").unwrap(),
        agreement.strings("id").unwrap(),
    );
    let mut n = Vec::new();
    for batch in &agreement.batches {
        let col = batch.column_by_name("n").unwrap();
        let col = col
            .as_any()
            .downcast_ref::<arrow_array::UInt64Array>()
            .unwrap();
        n.extend(col.values().iter().copied());
    }
    let mut instruments = 0;
    for k in 0..scopes.len() {
        if scopes[k] == "instrument" {
            instruments += 1;
            let caption = format!("{}: ", ids[k]);
            let at = html.find(&format!("<figcaption>{caption}")).unwrap();
            let tail = &html[at..at + 200];
            assert!(
                tail.contains(&format!(" of {} item scores agree", n[k])),
                "{tail}"
            );
        }
    }
    assert_eq!(instruments, 2);
}

#[test]
fn a_damaged_release_gets_no_report() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, built) = shared_release();
    let copy = damaged_copy(&built.dir, tmp.path(), "labels.parquet", 2);
    let e = release_report(&copy).unwrap_err().to_string();
    assert!(
        e.contains("fails verify") && e.contains("labels.parquet"),
        "{e}"
    );
}

#[test]
fn a_raw_study_report_shows_every_take_and_the_agreement_validate_computes() {
    let (dir, _) = shared_release();
    let checked = validate::check_study(&dir.path().join("raw")).unwrap();
    let html = raw_report(&checked);
    for section in ["overview", "qc", "agreement"] {
        assert!(
            html.contains(&format!("data-section=\"{section}\"")),
            "{section}"
        );
    }
    let takes: Vec<String> = checked
        .report
        .takes
        .iter()
        .map(|t| format!("{}-{}", t.participant_id, t.condition_id))
        .collect();
    assert_eq!(users_of(&html), takes);
    let table = scores::kappa::agreement_table(&checked.study, &checked.scores);
    let overall = &table[0];
    let row = format!(
        "<td>all items</td><td class=\"num\">{}</td><td class=\"num\">{:.3}</td>",
        overall.kappa.n,
        overall.kappa.kappa.unwrap()
    );
    assert!(html.contains(&row), "{row}");
    assert_eq!(html, raw_report(&checked));
}
