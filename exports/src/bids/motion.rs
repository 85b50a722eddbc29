//! One user's recording as BIDS motion (BEP029, BIDS 1.9): `_motion.tsv` (no header; one
//! row per frame of frames.parquet, in its order), `_channels.tsv` naming its columns, and
//! `_motion.json`. Numbers are printed as Rust prints an f64, the shortest text that
//! reads back as the same value; a null angle is `n/a`.

use arrow_array::cast::AsArray;
use arrow_array::types::Float64Type;
use arrow_array::{Array, RecordBatch};
use release_views::ResearchError;
use serde_json::json;
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

/// The frame flags of frames.parquet, each a MISC channel of 0/1.
pub const FLAGS: [&str; 4] = ["missing", "gimbal_lock", "implausible", "usable"];

/// A column of `_motion.tsv` as `_channels.tsv` describes it.
pub struct Channel {
    pub name: String,
    /// BIDS `component`: the axis the angle turns about, `n/a` where none is defined.
    pub component: &'static str,
    pub kind: &'static str,
    pub tracked_point: String,
    pub units: &'static str,
    pub description: String,
}

/// The joint being measured, the axis (ISB, Wu et al. 2005) and what the angle is, of each
/// ISB DOF column: the shoulder's Y-X-Y sequence of the humerus relative to the thorax,
/// the elbow's flexion about the forearm's Z axis.
const ISB: [(&str, &str, &str, &str); 4] = [
    (
        "plane_of_elevation_deg",
        "Shoulder",
        "y",
        "plane of elevation: first rotation of the humerus about the thorax's Y axis (ISB Y-X-Y)",
    ),
    (
        "elevation_deg",
        "Shoulder",
        "x",
        "elevation: second rotation, about the floating X axis (ISB Y-X-Y)",
    ),
    (
        "axial_rotation_deg",
        "Shoulder",
        "y",
        "axial rotation: third rotation, about the humerus's Y axis (ISB Y-X-Y)",
    ),
    (
        "elbow_flexion_deg",
        "Elbow",
        "z",
        "elbow flexion about the forearm's Z axis (ISB)",
    ),
];

/// The channels of every recording: the frame time, the four angles, the four flags.
/// `side` prefixes tracked points (`Right`, `Left` or empty).
pub fn channels(dofs: &[String], side: &str) -> Vec<Channel> {
    let mut out = vec![Channel {
        name: "latency".into(),
        component: "n/a",
        kind: "LATENCY",
        tracked_point: "n/a".into(),
        units: "s",
        description: "time of the frame from the start of the take (frames.parquet time_s)".into(),
    }];
    for dof in dofs {
        let known = ISB.iter().find(|(column, ..)| column == dof);
        let (joint, component, what) = match known {
            Some((_, joint, axis, what)) => (*joint, *axis, what.to_string()),
            None => {
                let joint = if dof.starts_with("elbow") {
                    "Elbow"
                } else {
                    "Shoulder"
                };
                (
                    joint,
                    "n/a",
                    format!("joint angle `{dof}` of the release's convention"),
                )
            }
        };
        out.push(Channel {
            name: dof.trim_end_matches("_deg").to_string(),
            component,
            kind: "JNTANG",
            tracked_point: format!("{side}{joint}"),
            units: "deg",
            description: format!("{what}; frames.parquet {dof}, n/a where a bone is missing"),
        });
    }
    for flag in FLAGS {
        out.push(Channel {
            name: flag.into(),
            component: "n/a",
            kind: "MISC",
            tracked_point: "n/a".into(),
            units: "n/a",
            description: format!("frame flag `{flag}` of frames.parquet: 1 set, 0 not"),
        });
    }
    out
}

pub fn channels_tsv(channels: &[Channel]) -> String {
    let mut out = String::from("name\tcomponent\ttype\ttracked_point\tunits\tdescription\n");
    for c in channels {
        let _ = writeln!(
            out,
            "{}\t{}\t{}\t{}\t{}\t{}",
            c.name, c.component, c.kind, c.tracked_point, c.units, c.description
        );
    }
    out
}

/// What `_motion.json` says of a recording.
pub struct Recording<'a> {
    pub task: &'a str,
    pub rate_hz: f64,
    pub frames: u64,
    pub tracking_system: &'a str,
    pub manufacturer: Option<&'a str>,
    pub condition: &'a str,
    pub convention: &'a str,
}

pub fn motion_json(r: &Recording, channels: &[Channel]) -> serde_json::Value {
    let count = |kind: &str| channels.iter().filter(|c| c.kind == kind).count();
    let tracked: std::collections::BTreeSet<&str> = channels
        .iter()
        .filter(|c| c.kind == "JNTANG")
        .map(|c| c.tracked_point.as_str())
        .collect();
    let mut doc = json!({
        "TaskName": r.task,
        "TaskDescription": format!(
            "Free exploration of the arm's functional range of motion under mobility \
             condition {} (resistance bands). Joint angles in degrees, convention {}{}; \
             computed by datagrace from the take, frames.parquet row for row.",
            r.condition,
            r.convention,
            if r.convention == "isb" {
                ": the shoulder is the humerus relative to the thorax in the ISB Y-X-Y \
                 sequence (plane of elevation, elevation, axial rotation), the elbow its \
                 flexion (Wu et al. 2005)"
            } else {
                ""
            }
        ),
        "SamplingFrequency": r.rate_hz,
        "RecordingDuration": r.frames as f64 / r.rate_hz,
        "TrackingSystemName": r.tracking_system,
        "MotionChannelCount": channels.len(),
        "JNTANGChannelCount": count("JNTANG"),
        "LATENCYChannelCount": count("LATENCY"),
        "MISCChannelCount": count("MISC"),
        "TrackedPointsCount": tracked.len(),
        "MissingValues": "n/a",
        "SubjectArtefactDescription": "n/a",
    });
    if let Some(m) = r.manufacturer {
        doc["Manufacturer"] = json!(m);
    }
    doc
}

/// Appends a batch's rows (all of one user) to `_motion.tsv`, columns in channel order.
pub fn write_rows(
    out: &mut impl Write,
    batch: &RecordBatch,
    dofs: &[String],
    path: &Path,
) -> Result<(), ResearchError> {
    let float = |name: &str| {
        batch
            .column_by_name(name)
            .and_then(|c| c.as_primitive_opt::<Float64Type>())
            .ok_or_else(|| ResearchError::refused(path, format!("no number column `{name}`")))
    };
    let time = float("time_s")?;
    let angles = dofs
        .iter()
        .map(|d| float(d))
        .collect::<Result<Vec<_>, _>>()?;
    let flags = FLAGS
        .iter()
        .map(|f| {
            batch
                .column_by_name(f)
                .and_then(|c| c.as_boolean_opt())
                .ok_or_else(|| ResearchError::refused(path, format!("no flag column `{f}`")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut line = String::new();
    for i in 0..batch.num_rows() {
        line.clear();
        number(&mut line, time, i);
        for a in &angles {
            line.push('\t');
            number(&mut line, a, i);
        }
        for f in &flags {
            line.push_str(if f.is_valid(i) && f.value(i) {
                "\t1"
            } else {
                "\t0"
            });
        }
        line.push('\n');
        out.write_all(line.as_bytes())
            .map_err(|e| ResearchError::io(path, e))?;
    }
    Ok(())
}

/// Shortest round-trip text of a value; `n/a` for null or NaN.
fn number(line: &mut String, values: &arrow_array::Float64Array, i: usize) {
    let v = values.value(i);
    if values.is_null(i) || v.is_nan() {
        line.push_str("n/a");
    } else {
        let _ = write!(line, "{v}");
    }
}
