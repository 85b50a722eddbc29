use serde::{Deserialize, Serialize};
use std::fmt;

/// Pseudonymous participant id (`P01`, `P02`, …). Never a name or record number.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ParticipantId(pub String);

/// Condition id as declared in study.toml (`C1`…`C4` for DataGRACE).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ConditionId(pub String);

/// A "user" of the fROM model: one participant under one condition (`P01-C2`).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct UserId {
    pub participant: ParticipantId,
    pub condition: ConditionId,
}

/// Who scored a session: the OT who ran it live, or a second OT scoring the video blind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Rater {
    Live,
    Video,
}

impl ParticipantId {
    /// The id of the `index`-th participant (0-based): `P01`, `P02`, …
    pub fn numbered(index: usize) -> Self {
        ParticipantId(format!("P{:02}", index + 1))
    }
}

impl Rater {
    pub const ALL: [Rater; 2] = [Rater::Live, Rater::Video];

    pub fn as_str(self) -> &'static str {
        match self {
            Rater::Live => "live",
            Rater::Video => "video",
        }
    }

    pub fn parse(name: &str) -> Option<Rater> {
        Rater::ALL.into_iter().find(|r| r.as_str() == name)
    }
}

impl fmt::Display for ParticipantId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl fmt::Display for ConditionId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl fmt::Display for UserId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}-{}", self.participant, self.condition)
    }
}

/// As the tables' `user_id` column writes it: `P01-C2`.
impl Serialize for UserId {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl fmt::Display for Rater {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}
