//! A raw study directory opened as a whole (docs/design.md §2): its definition, participants and
//! sessions, cross-checked so that every session names a known participant and condition
//! and every usable session has its take on disk.

use crate::cohort::{read_participants, read_sessions};
use crate::duplicates::{shared_takes, SharedTake, TakePrint};
use crate::study::Study;
use crate::{FileError, Location};
use schema::raw::{
    Participant, Session, SessionStatus, PARTICIPANTS_FILE, SCORES_DIR, SESSIONS_FILE, STUDY_FILE,
    TAKES_DIR,
};
use schema::{ConditionId, ParticipantId, UserId};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::{Component, Path, PathBuf};

/// Users whose takes are declared one recording, and the reasons given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DuplicateGroup {
    pub users: BTreeSet<UserId>,
    /// The declarations' reasons, each once, in sessions.csv order.
    pub reasons: Vec<String>,
}

#[derive(Debug, Clone)]
pub struct RawStudy {
    pub dir: PathBuf,
    pub study: Study,
    pub participants: Vec<Participant>,
    pub sessions: Vec<Session>,
    /// Score sheet files under scores/, sorted by name.
    pub score_sheets: Vec<PathBuf>,
    /// The first row of `participants` of each participant id.
    participant_rows: BTreeMap<ParticipantId, usize>,
}

impl RawStudy {
    pub fn open(dir: &Path) -> Result<RawStudy, FileError> {
        let study = Study::load(&dir.join(STUDY_FILE))?;
        let participants = read_participants(&dir.join(PARTICIPANTS_FILE))?;
        let sessions_path = dir.join(SESSIONS_FILE);
        let sessions = read_sessions(&sessions_path)?;
        let scores_dir = dir.join(SCORES_DIR);
        let mut score_sheets: Vec<PathBuf> = std::fs::read_dir(&scores_dir)
            .map_err(|e| FileError::io(&scores_dir, e))?
            .filter_map(|entry| entry.ok().map(|e| e.path()))
            .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("csv" | "xlsx")))
            .collect();
        if let Some(source) = &study.redcap {
            score_sheets.retain(|p| {
                ![&source.data, &source.dictionary]
                    .iter()
                    .any(|f| *p == dir.join(f))
            });
            score_sheets.push(dir.join(&source.data));
        }
        score_sheets.sort();
        let mut participant_rows = BTreeMap::new();
        for (row, p) in participants.iter().enumerate() {
            participant_rows
                .entry(p.participant_id.clone())
                .or_insert(row);
        }
        Ok(RawStudy {
            dir: dir.to_path_buf(),
            study,
            participants,
            sessions,
            score_sheets,
            participant_rows,
        })
    }

    /// Every file the scores come from: the sheets, and a REDCap source's export and
    /// dictionary.
    pub fn score_files(&self) -> Vec<PathBuf> {
        let mut files = self.score_sheets.clone();
        if let Some(source) = &self.study.redcap {
            files.push(self.dir.join(&source.dictionary));
        }
        files
    }

    /// The participant of `id` (the first, if participants.csv lists it twice).
    pub fn participant(&self, id: &ParticipantId) -> Option<&Participant> {
        self.participant_rows
            .get(id)
            .map(|&row| &self.participants[row])
    }

    /// Every way participants.csv and sessions.csv disagree with each other, with
    /// study.toml, or with the takes on disk.
    pub fn consistency(&self) -> Vec<FileError> {
        let participants_path = self.dir.join(PARTICIPANTS_FILE);
        let sessions_path = self.dir.join(SESSIONS_FILE);
        let mut problems = Vec::new();
        // Each check looks rows up in maps of the rows before it: linear × log, where
        // scanning the earlier rows made a study of n sessions cost n².
        for (i, p) in self.participants.iter().enumerate() {
            if self.participant_rows[&p.participant_id] != i {
                problems.push(FileError::invalid(
                    &participants_path,
                    Location::cell(i as u64 + 2, "participant_id"),
                    format!("participant `{}` is listed twice", p.participant_id),
                ));
            }
        }
        let mut takes_named: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
        let mut user_rows: BTreeMap<(&ParticipantId, &ConditionId), usize> = BTreeMap::new();
        for (i, s) in self.sessions.iter().enumerate() {
            let row = i as u64 + 2;
            if let Err(e) = check_session(
                &self.dir,
                &sessions_path,
                row,
                s,
                &self.study,
                &self.participant_rows,
            ) {
                problems.push(e);
            }
            if let Err(rule) = self.check_declared_duplicate(s) {
                problems.push(FileError::invalid(
                    &sessions_path,
                    Location::cell(row, "duplicate_of"),
                    rule,
                ));
            }
            let earlier = if s.take_file.is_empty() {
                &[][..]
            } else {
                let rows = takes_named.entry(s.take_file.as_str()).or_default();
                rows.push(i);
                &rows[..rows.len() - 1]
            };
            let undeclared = earlier
                .iter()
                .copied()
                .find(|&j| !self.declared_duplicate(&s.user(), &self.sessions[j].user()));
            if let Some(first) = undeclared {
                problems.push(FileError::invalid(
                    &sessions_path,
                    Location::cell(row, "take_file"),
                    format!(
                        "take `{}` is named by row {} too: two users cannot share a take \
                         (their frames would sit on both sides of a split) unless one \
                         declares it in `duplicate_of` with a reason",
                        s.take_file,
                        first + 2
                    ),
                ));
            }
            let first = *user_rows
                .entry((&s.participant_id, &s.condition_id))
                .or_insert(i);
            if first != i {
                problems.push(FileError::invalid(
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
        for sheet in self.score_files() {
            if let Err(target) = inside(&self.dir, &sheet) {
                problems.push(FileError::invalid(
                    sheet,
                    Location::File,
                    format!(
                        "a symlink to {target}, outside the study directory; copy the sheet \
                         into scores/ instead"
                    ),
                ));
            }
        }
        problems
    }

    /// Files in takes/ that no session names, by path relative to the study.
    pub fn orphan_takes(&self) -> Vec<String> {
        let named: BTreeSet<&str> = self.sessions.iter().map(|s| s.take_file.as_str()).collect();
        let Ok(entries) = std::fs::read_dir(self.dir.join(TAKES_DIR)) else {
            return vec![];
        };
        let mut orphans: Vec<String> = entries
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .map(|name| format!("{TAKES_DIR}/{name}"))
            .filter(|path| !named.contains(path.as_str()))
            .collect();
        orphans.sort();
        orphans
    }

    /// Whether the two users' takes are declared one recording (sessions.csv
    /// `duplicate_of`), directly or through other declarations ([`Self::duplicate_groups`]).
    pub fn declared_duplicate(&self, a: &UserId, b: &UserId) -> bool {
        self.duplicate_groups()
            .iter()
            .any(|g| g.users.contains(a) && g.users.contains(b))
    }

    /// The pairs of `takes` that hold one recording and that no session declares.
    pub fn undeclared_shared_takes(&self, takes: &[TakePrint]) -> Vec<SharedTake> {
        let groups = self.duplicate_groups();
        let declared = |a: &UserId, b: &UserId| {
            groups
                .iter()
                .any(|g| g.users.contains(a) && g.users.contains(b))
        };
        shared_takes(takes)
            .into_iter()
            .filter(|d| !declared(&d.first.1, &d.second.1))
            .collect()
    }

    /// The users whose takes sessions.csv declares one recording: each `duplicate_of`
    /// joins a session's user to the user it names, and joins chain, so three sessions
    /// sharing a recording need two declarations (A of B, C of B), not three. Each group's
    /// users are sorted, the groups by their first user.
    pub fn duplicate_groups(&self) -> Vec<DuplicateGroup> {
        let mut groups: Vec<DuplicateGroup> = Vec::new();
        for s in self.declared_duplicates() {
            let named = self.sessions.iter().map(Session::user);
            let Some(of) = named.into_iter().find(|u| u.to_string() == s.duplicate_of) else {
                continue;
            };
            let pair = [s.user(), of];
            let (joined, rest): (Vec<DuplicateGroup>, Vec<DuplicateGroup>) = groups
                .into_iter()
                .partition(|g| pair.iter().any(|u| g.users.contains(u)));
            let mut group = DuplicateGroup {
                users: BTreeSet::from(pair),
                reasons: Vec::new(),
            };
            for g in joined {
                group.users.extend(g.users);
                group.reasons.extend(g.reasons);
            }
            if !group.reasons.contains(&s.reason) {
                group.reasons.push(s.reason.clone());
            }
            groups = rest;
            groups.push(group);
        }
        groups.sort_by(|a, b| a.users.first().cmp(&b.users.first()));
        groups
    }

    /// The sessions that declare their take a duplicate of another user's.
    pub fn declared_duplicates(&self) -> impl Iterator<Item = &Session> {
        self.sessions.iter().filter(|s| !s.duplicate_of.is_empty())
    }

    /// A `duplicate_of` must name another usable session of the study, from a usable
    /// session, with the reason the take is shared.
    fn check_declared_duplicate(&self, s: &Session) -> Result<(), String> {
        if s.duplicate_of.is_empty() {
            return Ok(());
        }
        let of = &s.duplicate_of;
        if s.status != SessionStatus::Ok {
            return Err(format!(
                "an excluded session has no take to duplicate `{of}`; leave `duplicate_of` empty"
            ));
        }
        if *of == s.user().to_string() {
            return Err(format!("`{of}` is this session's own user"));
        }
        if !self.usable_sessions().any(|t| t.user().to_string() == *of) {
            return Err(format!(
                "`{of}` is not the user (participant-condition, e.g. `P01-C1`) of an ok \
                 session in {SESSIONS_FILE}"
            ));
        }
        if s.reason.trim().is_empty() {
            return Err(format!(
                "a declared duplicate of `{of}` needs a reason (column `reason`): the \
                 datasheet lists it"
            ));
        }
        Ok(())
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
    participants: &BTreeMap<ParticipantId, usize>,
) -> Result<(), FileError> {
    let cell = |column: &str| Location::cell(row, column);
    if !participants.contains_key(&s.participant_id) {
        return Err(FileError::invalid(
            file,
            cell("participant_id"),
            format!(
                "participant `{}` is not in {PARTICIPANTS_FILE}",
                s.participant_id
            ),
        ));
    }
    if study.condition(&s.condition_id).is_none() {
        return Err(FileError::invalid(
            file,
            cell("condition_id"),
            format!(
                "condition `{}` is not declared in {STUDY_FILE}",
                s.condition_id
            ),
        ));
    }
    match s.status {
        SessionStatus::Ok if s.take_file.is_empty() => Err(FileError::invalid(
            file,
            cell("take_file"),
            "an ok session needs a take file",
        )),
        SessionStatus::Ok => check_take_path(dir, &s.take_file)
            .map_err(|rule| FileError::invalid(file, cell("take_file"), rule)),
        SessionStatus::Excluded if s.reason.trim().is_empty() => Err(FileError::invalid(
            file,
            cell("reason"),
            "an excluded session needs a reason",
        )),
        _ => Ok(()),
    }
}

/// A take path must name a file inside the study directory, so the study can be archived
/// and rebuilt on its own: relative, without `..`, and not a symlink that leads outside.
fn check_take_path(dir: &Path, take: &str) -> Result<(), String> {
    let path = Path::new(take);
    if path.is_absolute() {
        return Err(format!(
            "`{take}` is an absolute path; name the take relative to the study directory \
             (takes/…) and copy it there"
        ));
    }
    if path.components().any(|c| c == Component::ParentDir) {
        return Err(format!(
            "`{take}` leaves the study directory (`..`); copy the take into takes/"
        ));
    }
    let full = dir.join(path);
    if !full.is_file() {
        return Err(format!("take `{take}` does not exist"));
    }
    inside(dir, &full).map_err(|target| {
        format!(
            "`{take}` is a symlink to {target}, outside the study directory; copy the take \
             into takes/ instead"
        )
    })
}

/// `Ok` when `path`, symlinks resolved, lies inside `dir`; otherwise where it leads.
fn inside(dir: &Path, path: &Path) -> Result<(), String> {
    let resolve = |p: &Path| std::fs::canonicalize(p).map_err(|e| format!("{}: {e}", p.display()));
    let (root, target) = (resolve(dir)?, resolve(path)?);
    if target.starts_with(&root) {
        Ok(())
    } else {
        Err(target.display().to_string())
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
