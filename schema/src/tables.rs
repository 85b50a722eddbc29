//! The release tables (docs/design.md §9): every column's name, type, nullability, unit and
//! description, defined once. Writers build their batches against these schemas; verify
//! fingerprints them.

use arrow_schema::{DataType, Field, Schema};
use std::collections::HashMap;

fn col(name: &str, ty: DataType, unit: &str, description: &str) -> Field {
    Field::new(name, ty, false).with_metadata(HashMap::from([
        ("unit".to_string(), unit.to_string()),
        ("description".to_string(), description.to_string()),
    ]))
}

fn nullable(field: Field) -> Field {
    field.with_nullable(true)
}

fn text(name: &str, description: &str) -> Field {
    col(name, DataType::Utf8, "", description)
}

/// The column every per-user table keys its rows by: participant and condition, `P01-C2`.
pub const USER_ID: &str = "user_id";
/// The participant of a row (participants, sessions and every per-user table).
pub const PARTICIPANT_ID: &str = "participant_id";
/// The condition of a row (conditions, sessions and every per-user table).
pub const CONDITION_ID: &str = "condition_id";
/// A point of the Θ_bound mesh (grid.parquet, labels.parquet, predictions).
pub const GRID_ID: &str = "grid_id";
/// Whether a mesh point lies in Θ_union (grid.parquet).
pub const IN_UNION: &str = "in_union";
/// Whether a mesh point lies in the user's fROM (labels.parquet, predictions).
pub const LABEL: &str = "label";
/// A take's file format and version (takes).
pub const FORMAT: &str = "format";
/// A take's declared frame rate (takes).
pub const RATE_HZ: &str = "rate_hz";
/// Rows in a take (takes).
pub const FRAMES: &str = "frames";
/// Frames of a take with usable angles (takes).
pub const USABLE_FRAMES: &str = "usable_frames";
/// A QC finding's severity (marker_qc).
pub const SEVERITY: &str = "severity";
/// A QC finding's check (marker_qc).
pub const CHECK: &str = "check";
/// Who scored (scores).
pub const RATER: &str = "rater";
/// An item's instrument (scores).
pub const INSTRUMENT: &str = "instrument";
/// An item of study.toml (scores, score_vectors).
pub const ITEM_ID: &str = "item_id";
/// An item score (scores, score_vectors).
pub const SCORE: &str = "score";
/// An item's place in σ (score_vectors).
pub const POSITION: &str = "position";
/// A score scaled into σ (score_vectors).
pub const SIGMA: &str = "sigma";
/// What an agreement row covers (agreement).
pub const SCOPE: &str = "scope";
/// The instrument, participant or item of an agreement row's scope (agreement).
pub const SCOPE_ID: &str = "id";
/// The paired ratings of an agreement row (agreement).
pub const PAIRED_RATINGS: &str = "n";
/// Unweighted Cohen's kappa (agreement).
pub const KAPPA: &str = "kappa";
/// Linearly weighted kappa (agreement).
pub const KAPPA_LINEAR: &str = "kappa_linear";
/// Quadratically weighted kappa (agreement).
pub const KAPPA_QUADRATIC: &str = "kappa_quadratic";
/// The Landis & Koch band of the unweighted kappa (agreement).
pub const BAND: &str = "band";
/// A split scheme (splits).
pub const SCHEME: &str = "scheme";
/// A seeded scheme's seed (splits).
pub const SEED: &str = "seed";
/// A fold of a scheme (splits).
pub const FOLD: &str = "fold";

fn user_columns() -> Vec<Field> {
    vec![
        text(USER_ID, "participant and condition, `P01-C2`"),
        text(PARTICIPANT_ID, "pseudonymous participant id"),
        text(CONDITION_ID, "mobility condition of study.toml"),
    ]
}

fn deg(name: &str, description: &str) -> Field {
    col(name, DataType::Float64, "deg", description)
}

/// A table of a release. Every property of a table is an exhaustive match here, so a new
/// table cannot be half-registered: the compiler asks for its name, key, description,
/// schema and writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Table {
    Participants,
    Conditions,
    Sessions,
    Takes,
    MarkerQc,
    Frames,
    Scores,
    ScoreVectors,
    Agreement,
    FromModels,
    Grid,
    Labels,
    Splits,
}

impl Table {
    /// Every table, in manifest order.
    pub const ALL: [Table; 13] = [
        Table::Participants,
        Table::Conditions,
        Table::Sessions,
        Table::Takes,
        Table::MarkerQc,
        Table::Frames,
        Table::Scores,
        Table::ScoreVectors,
        Table::Agreement,
        Table::FromModels,
        Table::Grid,
        Table::Labels,
        Table::Splits,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Table::Participants => "participants",
            Table::Conditions => "conditions",
            Table::Sessions => "sessions",
            Table::Takes => "takes",
            Table::MarkerQc => "marker_qc",
            Table::Frames => "frames",
            Table::Scores => "scores",
            Table::ScoreVectors => "score_vectors",
            Table::Agreement => "agreement",
            Table::FromModels => "from_models",
            Table::Grid => "grid",
            Table::Labels => "labels",
            Table::Splits => "splits",
        }
    }

    /// The table's file in a release directory.
    pub fn file_name(self) -> String {
        format!("{}.parquet", self.name())
    }

    pub fn from_name(name: &str) -> Option<Table> {
        Table::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The table whose file a release lists as `path`.
    pub fn from_file_name(path: &str) -> Option<Table> {
        Table::from_name(path.strip_suffix(".parquet")?)
    }

    /// The columns that identify a row: what `diff` matches rows on.
    pub fn key(self) -> &'static [&'static str] {
        match self {
            Table::Participants => &[PARTICIPANT_ID],
            Table::Conditions => &[CONDITION_ID],
            Table::Sessions | Table::Takes => &[USER_ID],
            Table::MarkerQc => &[USER_ID, CHECK, "marker", "first_frame"],
            Table::Frames => &[USER_ID, "frame"],
            Table::Scores => &[USER_ID, RATER, ITEM_ID],
            Table::ScoreVectors => &[USER_ID, ITEM_ID],
            Table::Agreement => &[SCOPE, SCOPE_ID],
            Table::FromModels => &[USER_ID, "support_index"],
            Table::Grid => &[GRID_ID],
            Table::Labels => &[USER_ID, GRID_ID],
            Table::Splits => &[SCHEME, SEED, FOLD, USER_ID],
        }
    }

    /// Columns whose values (almost) never repeat, so dictionary encoding only costs.
    pub fn unique_columns(self) -> &'static [&'static str] {
        match self {
            Table::Frames => &["frame", "time_s"],
            Table::Grid | Table::Labels => &[GRID_ID],
            _ => &[],
        }
    }

    /// What the table holds, in a sentence.
    pub fn description(self) -> &'static str {
        match self {
            Table::Participants => "Pseudonymous participants with allow-listed demographics.",
            Table::Conditions => {
                "Mobility conditions: resistance-band configuration and what it restricts."
            }
            Table::Sessions => {
                "Every participant-condition session, its order and whether it was excluded."
            }
            Table::Takes => "The motion capture take of each user, with its source SHA-256.",
            Table::MarkerQc => "Marker quality-control findings of every take.",
            Table::Frames => "Joint angles of every frame with their flags.",
            Table::Scores => "Item-level OT scores of both raters.",
            Table::ScoreVectors => "Each user's score vector σ.",
            Table::Agreement => "Live-video inter-rater agreement (Cohen's kappa) at every scope.",
            Table::FromModels => {
                "Each user's one-class SVM: support vectors, coefficients, ρ, γ, ν."
            }
            Table::Grid => "The Θ_bound mesh: grid_id → joint angles, with Θ_union membership.",
            Table::Labels => "fROM membership of every user at every Θ_union point.",
            Table::Splits => {
                "The test users of every fold of every split scheme and seed; a fold trains on every \
                 other user (within-condition: of the test user's condition)."
            }
        }
    }

    /// The table's columns, with the release's four DOF column names.
    pub fn schema(self, dofs: &[&str; 4]) -> Schema {
        Schema::new(fields(self, dofs))
    }
}

impl std::fmt::Display for Table {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The columns of one frame's joint angles and flags, after whatever identifies the take:
/// shared by the release's `frames` table and `datagrace angles --out FILE.parquet`.
pub fn frame_columns(dofs: &[&str; 4]) -> Vec<Field> {
    let mut f = vec![
        col("frame", DataType::Int64, "", "frame number in the take"),
        col(
            "time_s",
            DataType::Float64,
            "s",
            "time from the start of the take",
        ),
    ];
    f.extend(
        dofs.iter()
            .map(|d| nullable(deg(d, "joint angle; null where a bone is missing"))),
    );
    f.extend([
        col(
            "missing",
            DataType::Boolean,
            "",
            "a bone the angles need is missing",
        ),
        col(
            "gimbal_lock",
            DataType::Boolean,
            "",
            "shoulder at gimbal lock",
        ),
        col(
            "implausible",
            DataType::Boolean,
            "",
            "an angle lies outside the plausible range",
        ),
        col("usable", DataType::Boolean, "", "used for fROM fitting"),
    ]);
    f
}

fn fields(table: Table, dofs: &[&str; 4]) -> Vec<Field> {
    match table {
        Table::Participants => vec![
            text(PARTICIPANT_ID, "pseudonymous participant id"),
            text("sex", "female, male or other"),
            text("age_band", "five-year age band"),
            col("height_cm", DataType::Float64, "cm", "standing height"),
            text("handedness", "right, left or ambidextrous"),
        ],
        Table::Conditions => vec![
            text(CONDITION_ID, "condition id"),
            text("label", "short description"),
            text(
                "bands",
                "resistance bands as `from→to strength placement`, `;`-separated",
            ),
            text(
                "restricts",
                "restricted motions as `motion:effect`, `;`-separated",
            ),
            text(
                "clinical_patterns",
                "clinical presentations the condition resembles, `;`-separated",
            ),
        ],
        Table::Sessions => {
            let mut f = user_columns();
            f.extend([
                col(
                    "order",
                    DataType::UInt32,
                    "",
                    "position in the participant's randomised condition order",
                ),
                text("status", "ok or excluded"),
                text(
                    "reason",
                    "why the session was excluded, or why its take duplicates another \
                     user's; empty otherwise",
                ),
                text(
                    "duplicate_of",
                    "the user whose take this session's take deliberately duplicates, as \
                     sessions.csv declares it; empty for none",
                ),
            ]);
            f
        }
        Table::Takes => {
            let mut f = user_columns();
            f.extend([
                text("take_file", "take path in the raw study"),
                text("sha256", "SHA-256 of the take file"),
                text(FORMAT, "file format and version"),
                col(RATE_HZ, DataType::Float64, "Hz", "declared frame rate"),
                col(FRAMES, DataType::UInt64, "", "rows in the take"),
                col(
                    USABLE_FRAMES,
                    DataType::UInt64,
                    "",
                    "frames used for fROM fitting",
                ),
            ]);
            f
        }
        Table::MarkerQc => {
            let mut f = user_columns();
            f.extend([
                text(SEVERITY, "error or warning"),
                text(CHECK, "QC check (docs/qc.md)"),
                nullable(text("marker", "marker label, pair `A|B`, or `asset:bone`")),
                nullable(col(
                    "first_frame",
                    DataType::Int64,
                    "",
                    "first frame concerned",
                )),
                nullable(col(
                    "last_frame",
                    DataType::Int64,
                    "",
                    "last frame concerned",
                )),
                col(
                    "value",
                    DataType::Float64,
                    "",
                    "measured value, in the check's unit",
                ),
                col(
                    "threshold",
                    DataType::Float64,
                    "",
                    "threshold the value broke",
                ),
                text("unit", "unit of value and threshold"),
                text("message", "the finding in words"),
            ]);
            f
        }
        Table::Frames => {
            let mut f = user_columns();
            f.extend(frame_columns(dofs));
            f
        }
        Table::Scores => {
            let mut f = user_columns();
            f.extend([
                text(
                    RATER,
                    "live (the OT who ran the session) or video (a second, blind OT)",
                ),
                text(INSTRUMENT, "instrument id"),
                text(ITEM_ID, "item id of study.toml"),
                col(SCORE, DataType::UInt8, "points", "item score"),
                col(
                    "from_shortcut",
                    DataType::Boolean,
                    "",
                    "filled in by Lyle's ARAT shortcut",
                ),
            ]);
            f
        }
        Table::ScoreVectors => {
            let mut f = user_columns();
            f.extend([
                text(ITEM_ID, "item id, in study order"),
                col(POSITION, DataType::UInt32, "", "position of the item in σ"),
                col(SCORE, DataType::UInt8, "points", "the policy rater's score"),
                col(
                    SIGMA,
                    DataType::Float64,
                    "",
                    "score divided by the item's maximum, in [0, 1]",
                ),
            ]);
            f
        }
        Table::Agreement => vec![
            text(SCOPE, "overall, instrument, participant or item"),
            text(
                SCOPE_ID,
                "instrument, participant or item id; empty for overall",
            ),
            col(PAIRED_RATINGS, DataType::UInt64, "", "paired ratings"),
            col("observed", DataType::Float64, "", "observed agreement p_o"),
            col("expected", DataType::Float64, "", "chance agreement p_e"),
            nullable(col(
                KAPPA,
                DataType::Float64,
                "",
                "Cohen's kappa; null when undefined",
            )),
            nullable(col(
                KAPPA_LINEAR,
                DataType::Float64,
                "",
                "linearly weighted kappa",
            )),
            nullable(col(
                KAPPA_QUADRATIC,
                DataType::Float64,
                "",
                "quadratically weighted kappa",
            )),
            nullable(text(BAND, "Landis & Koch band of the unweighted kappa")),
        ],
        Table::FromModels => {
            let mut f = user_columns();
            f.push(col(
                "support_index",
                DataType::UInt32,
                "",
                "support vector number within the user's model",
            ));
            f.extend(dofs.iter().map(|d| deg(d, "support vector coordinate")));
            f.extend([
                col("alpha", DataType::Float64, "", "dual coefficient αᵢ"),
                col("rho", DataType::Float64, "", "offset ρ of the user's model"),
                col("gamma", DataType::Float64, "1/deg²", "RBF kernel width γ"),
                col("nu", DataType::Float64, "", "ν"),
            ]);
            f
        }
        Table::Grid => {
            let mut f = vec![col(
                GRID_ID,
                DataType::UInt32,
                "",
                "Θ_bound mesh point id; the last DOF varies fastest",
            )];
            f.extend(dofs.iter().map(|d| deg(d, "joint angle at the mesh point")));
            f.push(col(
                IN_UNION,
                DataType::Boolean,
                "",
                "inside at least one user's fROM (Θ_union)",
            ));
            f
        }
        Table::Labels => vec![
            text(USER_ID, "participant and condition"),
            col(GRID_ID, DataType::UInt32, "", "Θ_union mesh point id"),
            col(
                LABEL,
                DataType::Boolean,
                "",
                "the point lies in the user's fROM",
            ),
        ],
        Table::Splits => {
            let mut f = vec![
                text(
                    SCHEME,
                    "leave-one-user-out, held-out-participant, held-out-condition, \
                     within-condition or benchmark (docs/splits.md)",
                ),
                nullable(col(
                    SEED,
                    DataType::UInt32,
                    "",
                    "seed of the random draw; null for schemes without one",
                )),
                col(
                    FOLD,
                    DataType::UInt32,
                    "",
                    "fold number within the scheme and seed",
                ),
            ];
            f.extend(user_columns());
            f
        }
    }
}
