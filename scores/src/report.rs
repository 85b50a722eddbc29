//! `datagrace kappa`: read score sheets (a raw study's, or files given), check them, and
//! report live–video agreement at every scope (docs/scores.md has the JSON form).

use super::kappa::{agreement_table, ScopeAgreement};

use super::{check_sheets, read_sheet, score_vectors, ScoreSet, SessionList, SheetFinding};
use ingest::study::Study;
use ingest::{FileError, RawStudy};
use schema::agreement::Scope;
use schema::Severity;
use serde::Serialize;
use std::fmt;
use std::path::PathBuf;

#[derive(Debug, Clone, Serialize)]
pub struct KappaReport {
    pub sheets: Vec<String>,
    pub scores: usize,
    pub users: usize,
    /// Items where the raters disagree, over all users.
    pub disagreements: usize,
    pub agreement: Vec<ScopeAgreement>,
    pub findings: Vec<SheetFinding>,
    pub errors: usize,
    pub warnings: usize,
}

/// The score sheets of a raw study, checked against its sessions.
pub fn study_scores(raw: &RawStudy) -> Result<ScoreSet, FileError> {
    let item_ids: Vec<&str> = raw
        .study
        .items()
        .map(|(_, _, item)| item.id.as_str())
        .collect();
    let sheets = raw.score_sheets.iter().map(|p| match &raw.study.redcap {
        Some(source) if *p == raw.dir.join(&source.data) => {
            super::redcap::redcap_sheet(&raw.dir, source, &item_ids)
        }
        _ => read_sheet(p),
    });
    let sessions_file = raw.dir.join(schema::raw::SESSIONS_FILE);
    check_sheets(
        sheets,
        &raw.study,
        Some(SessionList {
            file: &sessions_file,
            sessions: &raw.sessions,
        }),
    )
}

/// Score sheet files checked against a study alone (no sessions to check).
pub fn file_scores(files: &[PathBuf], study: &Study) -> Result<ScoreSet, FileError> {
    check_sheets(files.iter().map(|p| read_sheet(p)), study, None)
}

pub fn kappa_report(study: &Study, set: &ScoreSet, sheets: &[PathBuf]) -> KappaReport {
    let agreement = agreement_table(study, set);
    let vectors = score_vectors(study, set);
    let gated = |s: Severity| agreement.iter().filter(|a| a.gate == Some(s)).count();
    let sheet_errors = set.errors();
    KappaReport {
        sheets: sheets.iter().map(|p| p.display().to_string()).collect(),
        scores: set.scores.len(),
        users: vectors.len(),
        disagreements: vectors.iter().map(|v| v.disagreements.len()).sum(),
        errors: sheet_errors + gated(Severity::Error),
        warnings: set.warnings() + gated(Severity::Warning),
        findings: set.findings.clone(),
        agreement,
    }
}

/// `kappa RAW` or `kappa SHEET...`.
pub fn kappa_for(
    inputs: &[PathBuf],
    study_for_files: impl FnOnce() -> Result<Study, FileError>,
) -> Result<(Study, KappaReport), FileError> {
    if let [dir] = inputs {
        if dir.is_dir() {
            let raw = RawStudy::open(dir)?;
            let set = study_scores(&raw)?;
            let report = kappa_report(&raw.study, &set, &raw.score_sheets);
            return Ok((raw.study, report));
        }
    }
    let study = study_for_files()?;
    let set = file_scores(inputs, &study)?;
    let report = kappa_report(&study, &set, inputs);
    Ok((study, report))
}

impl KappaReport {
    pub fn passed(&self) -> bool {
        self.errors == 0
    }
}

fn show(v: Option<f64>) -> String {
    v.map_or("undefined".into(), |k| format!("{k:.3}"))
}

impl fmt::Display for KappaReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} sheets, {} item scores, {} users, {} disagreements",
            self.sheets.len(),
            self.scores,
            self.users,
            self.disagreements
        )?;
        writeln!(
            f,
            "{:<12} {:<8} {:>6} {:>6} {:>6} {:>9} {:>9} {:>9}  band",
            "scope", "id", "n", "p_o", "p_e", "kappa", "linear", "quadratic"
        )?;
        let mut undefined_items = 0;
        for a in &self.agreement {
            if let Scope::Item(_) = a.scope {
                undefined_items += usize::from(a.kappa.kappa.is_none());
                continue;
            }
            let (scope, id) = (a.scope.kind(), a.scope.id());
            let gate = match a.gate {
                Some(s) => format!("  ({} by the release policy)", s.name()),
                None => String::new(),
            };
            writeln!(
                f,
                "{scope:<12} {id:<8} {:>6} {:>6.3} {:>6.3} {:>9} {:>9} {:>9}  {}{gate}",
                a.kappa.n,
                a.kappa.observed,
                a.kappa.expected,
                show(a.kappa.kappa),
                show(a.kappa.kappa_linear),
                show(a.kappa.kappa_quadratic),
                a.band.unwrap_or("-"),
            )?;
        }
        let items = self
            .agreement
            .iter()
            .filter(|a| matches!(a.scope, Scope::Item(_)))
            .count();
        writeln!(f, "items: {items} (per-item kappa in --json; {undefined_items} undefined: one category for both raters)")?;
        for finding in &self.findings {
            writeln!(f, "{finding}")?;
        }
        write!(
            f,
            "{}: {}, {}",
            if self.passed() { "passed" } else { "failed" },
            schema::counted(self.errors, "error"),
            schema::counted(self.warnings, "warning")
        )
    }
}
