//! File names, row types and column names of a raw study directory (docs/design.md §2,
//! docs/raw-study.md). The row types are the columns: their field names are the headers.

use crate::{ConditionId, ParticipantId, Rater, UserId};
use serde::{Deserialize, Serialize};

pub const STUDY_FILE: &str = "study.toml";
pub const PARTICIPANTS_FILE: &str = "participants.csv";
pub const SESSIONS_FILE: &str = "sessions.csv";
pub const TAKES_DIR: &str = "takes";
pub const SCORES_DIR: &str = "scores";
/// Ground truth written by `datagrace synth`; not part of a raw study.
pub const TRUTH_DIR: &str = "truth";

/// One row of participants.csv. Its columns are the allow-list: any other column may
/// carry personal data and is refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Participant {
    pub participant_id: ParticipantId,
    pub sex: Sex,
    /// Five-year band such as `20-24`; exact ages are not kept.
    pub age_band: String,
    pub height_cm: f64,
    pub handedness: Handedness,
    /// The measured arm's Plug-in Gait subject parameters, mm, for kinematics from
    /// markers (docs/design.md §5): optional columns, never published.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shoulder_offset_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elbow_width_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wrist_width_mm: Option<f64>,
}

/// The optional participants.csv columns: the arm's subject parameters.
pub const PARTICIPANT_OPTIONAL_COLUMNS: [&str; 3] =
    ["shoulder_offset_mm", "elbow_width_mm", "wrist_width_mm"];

pub const PARTICIPANT_COLUMNS: [&str; 5] = [
    "participant_id",
    "sex",
    "age_band",
    "height_cm",
    "handedness",
];

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sex {
    Female,
    Male,
    Other,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Handedness {
    Right,
    Left,
    Ambidextrous,
}

/// One row of sessions.csv: a participant recorded under one condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Session {
    pub participant_id: ParticipantId,
    pub condition_id: ConditionId,
    /// Position of the condition in the participant's randomised order, from 1.
    pub order: u32,
    /// Take path relative to the study directory; empty when there is no take.
    pub take_file: String,
    pub status: SessionStatus,
    /// Why a session is excluded, or why its take duplicates another user's; empty
    /// otherwise.
    pub reason: String,
    /// The user (`P01-C1`) whose take this session's take deliberately duplicates (the
    /// same recording filed under two conditions, say), declared with a reason; empty for
    /// none. An optional column: the duplicate checks refuse any undeclared sharing.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub duplicate_of: String,
}

impl Session {
    pub fn user(&self) -> UserId {
        UserId {
            participant: self.participant_id.clone(),
            condition: self.condition_id.clone(),
        }
    }
}

pub const SESSION_COLUMNS: [&str; 6] = [
    "participant_id",
    "condition_id",
    "order",
    "take_file",
    "status",
    "reason",
];

/// Columns sessions.csv may leave out.
pub const SESSION_OPTIONAL_COLUMNS: [&str; 1] = ["duplicate_of"];

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SessionStatus {
    Ok,
    Excluded,
}

/// One row of a long-form score sheet: one item scored by one rater for one session.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ItemScore {
    pub participant_id: ParticipantId,
    pub condition_id: ConditionId,
    pub rater: Rater,
    pub item_id: String,
    pub score: u8,
}

pub const SCORE_LONG_COLUMNS: [&str; 5] = [
    "participant_id",
    "condition_id",
    "rater",
    "item_id",
    "score",
];

/// The leading columns of a wide-form score sheet (one row per session and rater, one
/// column per item id after these, then an optional free-text `notes` column).
pub const SCORE_WIDE_KEY_COLUMNS: [&str; 3] = ["participant_id", "condition_id", "rater"];
pub const SCORE_WIDE_NOTES_COLUMN: &str = "notes";
