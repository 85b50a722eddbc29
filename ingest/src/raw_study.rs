//! A raw study directory opened as a whole (SPEC §2): its definition, participants and
//! sessions, cross-checked so that every session names a known participant and condition
//! and every usable session has its take on disk.

use crate::cohort::{read_participants, read_sessions};
use crate::study::Study;
use crate::{IngestError, Location};
use schema::raw::{
    Participant, Session, SessionStatus, PARTICIPANTS_FILE, SCORES_DIR, SESSIONS_FILE, STUDY_FILE,
};
use std::fmt;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone)]
pub struct RawStudy {
    pub dir: PathBuf,
    pub study: Study,
    pub participants: Vec<Participant>,
    pub sessions: Vec<Session>,
    /// Score sheet files under scores/, sorted by name.
    pub score_sheets: Vec<PathBuf>,
}

impl RawStudy {
    pub fn open(dir: &Path) -> Result<RawStudy, IngestError> {
        let study = Study::load(&dir.join(STUDY_FILE))?;
        let participants = read_participants(&dir.join(PARTICIPANTS_FILE))?;
        let sessions_path = dir.join(SESSIONS_FILE);
        let sessions = read_sessions(&sessions_path)?;
        let scores_dir = dir.join(SCORES_DIR);
        let mut score_sheets: Vec<PathBuf> = std::fs::read_dir(&scores_dir)
            .map_err(|e| IngestError::io(&scores_dir, e))?
            .filter_map(|entry| entry.ok().map(|e| e.path()))
            .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("csv" | "xlsx")))
            .collect();
        score_sheets.sort();
        Ok(RawStudy {
            dir: dir.to_path_buf(),
            study,
            participants,
            sessions,
            score_sheets,
        })
    }

    /// Every way participants.csv and sessions.csv disagree with each other, with
    /// study.toml, or with the takes on disk.
    pub fn consistency(&self) -> Vec<IngestError> {
        let participants_path = self.dir.join(PARTICIPANTS_FILE);
        let sessions_path = self.dir.join(SESSIONS_FILE);
        let mut problems = Vec::new();
        for (i, p) in self.participants.iter().enumerate() {
            if self.participants[..i]
                .iter()
                .any(|q| q.participant_id == p.participant_id)
            {
                problems.push(IngestError::invalid(
                    &participants_path,
                    Location::Cell {
                        row: i as u64 + 2,
                        column: "participant_id".into(),
                    },
                    format!("participant `{}` is listed twice", p.participant_id),
                ));
            }
        }
        for (i, s) in self.sessions.iter().enumerate() {
            let row = i as u64 + 2;
            if let Err(e) = check_session(
                &self.dir,
                &sessions_path,
                row,
                s,
                &self.study,
                &self.participants,
            ) {
                problems.push(e);
            }
            let same = |t: &Session| {
                t.participant_id == s.participant_id && t.condition_id == s.condition_id
            };
            if let Some(first) = self.sessions[..i].iter().position(same) {
                problems.push(IngestError::invalid(
                    &sessions_path,
                    Location::Row(row),
                    format!(
                        "participant `{}` has condition `{}` twice (first at row {})",
                        s.participant_id,
                        s.condition_id,
                        first + 2
                    ),
                ));
            }
        }
        problems
    }

    pub fn usable_sessions(&self) -> impl Iterator<Item = &Session> {
        self.sessions
            .iter()
            .filter(|s| s.status == SessionStatus::Ok)
    }
}

fn check_session(
    dir: &Path,
    file: &Path,
    row: u64,
    s: &Session,
    study: &Study,
    participants: &[Participant],
) -> Result<(), IngestError> {
    let cell = |column: &str| Location::Cell {
        row,
        column: column.into(),
    };
    if !participants
        .iter()
        .any(|p| p.participant_id == s.participant_id)
    {
        return Err(IngestError::invalid(
            file,
            cell("participant_id"),
            format!(
                "participant `{}` is not in {PARTICIPANTS_FILE}",
                s.participant_id
            ),
        ));
    }
    if study.condition(&s.condition_id).is_none() {
        return Err(IngestError::invalid(
            file,
            cell("condition_id"),
            format!(
                "condition `{}` is not declared in {STUDY_FILE}",
                s.condition_id
            ),
        ));
    }
    match s.status {
        SessionStatus::Ok if s.take_file.is_empty() => Err(IngestError::invalid(
            file,
            cell("take_file"),
            "an ok session needs a take file",
        )),
        SessionStatus::Ok if !dir.join(&s.take_file).is_file() => Err(IngestError::invalid(
            file,
            cell("take_file"),
            format!("take `{}` does not exist", s.take_file),
        )),
        SessionStatus::Excluded if s.reason.trim().is_empty() => Err(IngestError::invalid(
            file,
            cell("reason"),
            "an excluded session needs a reason",
        )),
        _ => Ok(()),
    }
}

impl fmt::Display for RawStudy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let info = &self.study.study;
        writeln!(f, "  study {} ({})", info.name, info.dataset_id)?;
        writeln!(
            f,
            "  participants {}, sessions {}, usable users {}",
            self.participants.len(),
            self.sessions.len(),
            self.usable_sessions().count()
        )?;
        for c in &self.study.conditions {
            let users = self
                .usable_sessions()
                .filter(|s| s.condition_id == c.id)
                .count();
            writeln!(f, "  {} {:<38} {users} users", c.id, c.label)?;
        }
        for s in self
            .sessions
            .iter()
            .filter(|s| s.status == SessionStatus::Excluded)
        {
            writeln!(
                f,
                "  excluded {}-{}: {}",
                s.participant_id, s.condition_id, s.reason
            )?;
        }
        write!(f, "  score sheets {}", self.score_sheets.len())
    }
}
