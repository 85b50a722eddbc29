//! `datagrace validate`: a whole raw study checked at once — the consistency of its
//! tables, its score sheets, and, for every usable session, that the take reads, its marker QC, and how many
//! of its frames give usable angles. Problems are collected, not stopped at.

use ingest::angles::study_take_angles;
use ingest::coordinates::coordinate_angles;
use ingest::duplicates::TakePrint;
use ingest::qc::{check_take, Finding};
use ingest::study::Study;
use ingest::{FileError, RawStudy};
use rayon::prelude::*;
use schema::raw::SESSIONS_FILE;
use schema::Severity;
use schema::UserId;
use scores::report::study_scores;
use scores::ScoreSet;
use scores::SheetFinding;
use serde::Serialize;
use std::fmt;
use std::path::Path;
use takes::{read_recording, Recording};

#[derive(Debug, Clone, Serialize)]
pub struct ValidationReport {
    pub study: String,
    pub participants: usize,
    pub sessions: usize,
    pub usable_sessions: usize,
    /// Problems between study.toml, participants.csv, sessions.csv and the files on disk.
    pub consistency_errors: Vec<String>,
    /// Files in takes/ that no session names: warnings, as they are not released.
    pub orphan_takes: Vec<String>,
    /// Problems in the score sheets (docs/scores.md).
    pub score_findings: Vec<SheetFinding>,
    pub takes: Vec<TakeReport>,
    pub errors: usize,
    pub warnings: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct TakeReport {
    pub take_file: String,
    pub participant_id: String,
    pub condition_id: String,
    /// Why the take could not be read or its angles computed.
    pub read_error: Option<String>,
    pub frames: usize,
    pub labeled_markers: usize,
    pub gaps: usize,
    pub findings: Vec<Finding>,
    pub errors: usize,
    pub warnings: usize,
    pub angles: Option<AngleCounts>,
    /// The take's digest and angle fingerprint, for the duplicate check across users.
    #[serde(skip)]
    pub print: Option<TakePrint>,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct AngleCounts {
    pub usable: usize,
    pub missing: usize,
    pub gimbal_lock: usize,
    pub implausible: usize,
}

impl ValidationReport {
    pub fn passed(&self) -> bool {
        self.errors == 0
    }
}

pub fn validate_study(dir: &Path) -> Result<ValidationReport, FileError> {
    Ok(check_study(dir)?.report)
}

/// A raw study's validation with what it read to get there: the study and the checked
/// item scores (for a report of the agreement before release).
pub struct CheckedStudy {
    pub report: ValidationReport,
    pub study: Study,
    pub scores: ScoreSet,
}

pub fn check_study(dir: &Path) -> Result<CheckedStudy, FileError> {
    let raw = RawStudy::open(dir)?;
    let mut consistency_errors: Vec<String> =
        raw.consistency().iter().map(ToString::to_string).collect();
    let scores = study_scores(&raw)?;
    let sessions: Vec<_> = raw
        .usable_sessions()
        .filter(|s| !s.take_file.is_empty())
        .collect();
    let takes: Vec<TakeReport> = sessions
        .par_iter()
        .map(|s| {
            let user = UserId {
                participant: s.participant_id.clone(),
                condition: s.condition_id.clone(),
            };
            check_one(&raw, &s.take_file, user)
        })
        .collect();
    let prints: Vec<TakePrint> = takes.iter().filter_map(|t| t.print.clone()).collect();
    consistency_errors.extend(raw.undeclared_shared_takes(&prints).iter().map(|d| {
        format!(
            "{}: {d}; two users cannot share a recording (if deliberate, declare it: \
             `duplicate_of` and `reason`, docs/raw-study.md)",
            dir.join(SESSIONS_FILE).display()
        )
    }));
    let orphan_takes = raw.orphan_takes();
    let take_errors: usize = takes
        .iter()
        .map(|t| t.errors + usize::from(t.read_error.is_some()))
        .sum();
    let report = ValidationReport {
        study: raw.study.study.name.clone(),
        participants: raw.participants.len(),
        sessions: raw.sessions.len(),
        usable_sessions: raw.usable_sessions().count(),
        errors: consistency_errors.len() + take_errors + scores.errors(),
        warnings: takes.iter().map(|t| t.warnings).sum::<usize>()
            + scores.warnings()
            + orphan_takes.len(),
        consistency_errors,
        orphan_takes,
        score_findings: scores.findings.clone(),
        takes,
    };
    Ok(CheckedStudy {
        report,
        study: raw.study,
        scores,
    })
}

fn check_one(raw: &RawStudy, take_file: &str, user: UserId) -> TakeReport {
    let path = &raw.dir.join(take_file);
    let mut report = TakeReport {
        take_file: take_file.to_string(),
        participant_id: user.participant.0.clone(),
        condition_id: user.condition.0.clone(),
        read_error: None,
        frames: 0,
        labeled_markers: 0,
        gaps: 0,
        findings: vec![],
        errors: 0,
        warnings: 0,
        angles: None,
        print: None,
    };
    let recording = match read_recording(path) {
        Ok(recording) => recording,
        Err(e) => {
            report.read_error = Some(e.to_string());
            return report;
        }
    };
    let series = match &recording {
        Recording::Angles(table) => {
            report.frames = table.values.len();
            return report;
        }
        Recording::Coordinates(table) => {
            report.frames = table.times.len();
            coordinate_angles(table, &raw.study)
        }
        Recording::Take(take) => {
            let qc = check_take(take, &raw.study);
            report.frames = take.frame_count();
            report.labeled_markers = qc.markers.len();
            report.gaps = qc.markers.iter().map(|m| m.gap_count).sum();
            report.errors = qc.errors();
            report.warnings = qc.warnings();
            report.findings = qc.findings;
            study_take_angles(take, &raw.study, raw.participant(&user.participant))
        }
    };
    match series {
        Ok(series) => {
            match schema::digest::file_sha256(path) {
                Ok((sha256, _)) => {
                    report.print = Some(TakePrint::new(take_file, user, sha256, &series))
                }
                Err(e) => report.read_error = Some(format!("{}: {e}", path.display())),
            }
            report.angles = Some(AngleCounts {
                usable: series.usable_frames(),
                missing: series.count(|f| f.missing),
                gimbal_lock: series.count(|f| f.gimbal_lock),
                implausible: series.count(|f| f.implausible),
            })
        }
        Err(e) => report.read_error = Some(e.to_string()),
    }
    report
}

impl fmt::Display for ValidationReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: {} participants, {} sessions ({} usable)",
            self.study, self.participants, self.sessions, self.usable_sessions
        )?;
        for e in &self.consistency_errors {
            writeln!(f, "error: {e}")?;
        }
        for t in &self.orphan_takes {
            writeln!(
                f,
                "warning: {t} is in takes/ but no session names it; it is not released"
            )?;
        }
        for finding in &self.score_findings {
            writeln!(f, "{finding}")?;
        }
        writeln!(
            f,
            "{:<22} {:>7} {:>7} {:>5} {:>6} {:>8} {:>8}  worst finding",
            "take", "frames", "markers", "gaps", "errors", "warnings", "usable%"
        )?;
        for t in &self.takes {
            let usable = t
                .angles
                .map(|a| format!("{:.1}", 100.0 * a.usable as f64 / t.frames.max(1) as f64))
                .unwrap_or_else(|| "-".into());
            let worst = t
                .read_error
                .clone()
                .or_else(|| {
                    t.findings
                        .first()
                        .map(|x| format!("{} {}: {}", x.severity.name(), x.check, x.message))
                })
                .unwrap_or_default();
            let name = Path::new(&t.take_file)
                .file_name()
                .map_or(t.take_file.clone(), |n| n.to_string_lossy().into_owned());
            writeln!(
                f,
                "{name:<22} {:>7} {:>7} {:>5} {:>6} {:>8} {usable:>8}  {worst}",
                t.frames,
                t.labeled_markers,
                t.gaps,
                t.errors + usize::from(t.read_error.is_some()),
                t.warnings
            )?;
        }
        for t in self.takes.iter().filter(|t| t.errors > 0) {
            for x in t.findings.iter().filter(|x| x.severity == Severity::Error) {
                writeln!(f, "error: {}: {}", t.take_file, x.message)?;
            }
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
