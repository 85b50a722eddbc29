//! What an export holds and how it is written.

/// What rows an export holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// The paper's classification set: `user_id, role, sigma_<item>…, θ…, label` for
    /// every user of the fold × every Θ_union point.
    Classification,
    /// The fold's users' frames (angles and flags) with their role.
    Frames,
    /// The fold's users' item-level scores (both raters) with their role.
    Scores,
}

impl View {
    pub const ALL: [View; 3] = [View::Classification, View::Frames, View::Scores];

    pub fn name(self) -> &'static str {
        match self {
            View::Classification => "classification",
            View::Frames => "frames",
            View::Scores => "scores",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Parquet,
    Csv,
    /// Arrow IPC file.
    Arrow,
    /// Newline-delimited JSON.
    Jsonl,
    /// A directory with one MCAP file per user (docs/mcap.md), whatever the view.
    Mcap,
}

impl Format {
    pub const ALL: [Format; 5] = [
        Format::Parquet,
        Format::Csv,
        Format::Arrow,
        Format::Jsonl,
        Format::Mcap,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Format::Parquet => "parquet",
            Format::Csv => "csv",
            Format::Arrow => "arrow",
            Format::Jsonl => "jsonl",
            Format::Mcap => "mcap",
        }
    }
}
