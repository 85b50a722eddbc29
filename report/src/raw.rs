//! `validate RAW --report`: the raw study's state before release — what validate found,
//! every take's QC timeline, and the raters' agreement — in the release report's figures.

use super::agreement::{self, Agreement, Confusion, KappaRow};
use super::page::{table, Page};
use super::qc::{self, QcMark, QcTake};
use super::svg::escape;
use schema::Rater;
use scores::kappa::agreement_table;
use std::collections::BTreeMap;
use validate::{CheckedStudy, TakeReport};

const WIDE: f64 = 1290.0;

pub fn raw_report(checked: &CheckedStudy) -> String {
    let r = &checked.report;
    let mut page = Page::new(&format!("{} — raw study report", r.study));
    page.section("overview", "Overview", &overview(checked));
    let takes: String = r.takes.iter().map(take).collect();
    page.section("qc", "QC per take", &takes);
    page.section(
        "agreement",
        "Agreement",
        &agreement::section(&agreement_of(checked)),
    );
    page.finish()
}

fn overview(checked: &CheckedStudy) -> String {
    let r = &checked.report;
    let verdict = if r.passed() {
        "<span class=\"badge pass\">passes validation</span>"
    } else {
        "<span class=\"badge fail\">fails validation</span>"
    };
    let rows = vec![
        vec!["study".into(), escape(&r.study)],
        vec!["verdict".into(), verdict.into()],
        vec!["participants".into(), r.participants.to_string()],
        vec![
            "sessions".into(),
            format!("{} ({} usable)", r.sessions, r.usable_sessions),
        ],
        vec!["takes checked".into(), r.takes.len().to_string()],
        vec!["errors".into(), r.errors.to_string()],
        vec!["warnings".into(), r.warnings.to_string()],
    ];
    let mut html = table(&["", ""], &rows, &[]);
    let mut problems: Vec<String> = r.consistency_errors.iter().map(|e| escape(e)).collect();
    problems.extend(
        r.orphan_takes
            .iter()
            .map(|t| format!("take not in sessions.csv: {}", escape(t))),
    );
    problems.extend(r.score_findings.iter().map(|f| escape(&f.to_string())));
    if !problems.is_empty() {
        html.push_str("<h3>Study and score-sheet findings</h3><ul>");
        for p in problems {
            html.push_str(&format!("<li>{p}</li>"));
        }
        html.push_str("</ul>");
    }
    html
}

fn take(t: &TakeReport) -> String {
    let user = format!("{}-{}", t.participant_id, t.condition_id);
    let mut html = format!(
        "<div class=\"user\" id=\"take-{id}\" data-user=\"{id}\"><h3>{id} · {}</h3>",
        escape(&t.take_file),
        id = escape(&user)
    );
    if let Some(e) = &t.read_error {
        html.push_str(&format!(
            "<p><span class=\"badge fail\">unreadable</span> {}</p>",
            escape(e)
        ));
    } else {
        let angles = t.angles.as_ref().map_or(String::new(), |a| {
            format!(
                "; angles usable {}, missing {}, gimbal lock {}, implausible {}",
                a.usable, a.missing, a.gimbal_lock, a.implausible
            )
        });
        html.push_str(&format!(
            "<p class=\"note\">{} frames, {} labelled markers, {} errors, {} warnings{angles}.</p>",
            t.frames, t.labeled_markers, t.errors, t.warnings
        ));
        let qc = QcTake {
            user,
            frames: t.frames as u64,
            rate_hz: None,
            marks: t
                .findings
                .iter()
                .map(|f| QcMark {
                    severity: f.severity,
                    check: f.check.to_string(),
                    marker: f.marker.clone().unwrap_or_default(),
                    frames: f.first_frame.zip(f.last_frame),
                    message: f.message.clone(),
                })
                .collect(),
        };
        html.push_str(&qc::timeline(&qc, WIDE));
    }
    html.push_str("</div>\n");
    html
}

fn agreement_of(checked: &CheckedStudy) -> Agreement {
    let rows = agreement_table(&checked.study, &checked.scores)
        .into_iter()
        .map(|a| KappaRow {
            scope: a.scope,
            n: a.kappa.n as u64,
            kappa: a.kappa.kappa,
            kappa_linear: a.kappa.kappa_linear,
            kappa_quadratic: a.kappa.kappa_quadratic,
            band: a.band.map(str::to_string),
        })
        .collect();
    let instrument: BTreeMap<&str, &str> = checked
        .study
        .items()
        .map(|(inst, _, item)| (item.id.as_str(), inst.id.as_str()))
        .collect();
    let mut pairs: BTreeMap<(&str, &str, &str), [Option<u8>; 2]> = BTreeMap::new();
    for s in &checked.scores.scores {
        let key = (
            s.participant.0.as_str(),
            s.condition.0.as_str(),
            s.item.as_str(),
        );
        let side = usize::from(s.rater == Rater::Video);
        pairs.entry(key).or_default()[side] = Some(s.score);
    }
    let confusion = Confusion::tally(pairs.into_iter().filter_map(
        |((_, _, item), [live, video])| Some((instrument.get(item)?.to_string(), live?, video?)),
    ));
    Agreement { rows, confusion }
}
