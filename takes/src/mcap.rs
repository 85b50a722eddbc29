//! MCAP takes with datagrace's channels (schema::mcap, docs/mcap.md): bones as
//! `foxglove.FrameTransforms`, markers as `datagrace.LabeledMarkers`, JSON encoded, metres.
//! Frames are the messages' sequence numbers; a frame is one bones message and one markers
//! message with the same sequence number.

use super::{LengthUnit, MarkerKind, MarkerTrack, RigidTrack, Take, TakeFormat};
use crate::{FileError, Location};
use schema::mcap::{BONES_TOPIC, MARKERS_TOPIC, TAKE_METADATA};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Deserialize)]
struct Transforms {
    transforms: Vec<Transform>,
}

#[derive(Deserialize)]
struct Transform {
    child_frame_id: String,
    translation: Xyz,
    rotation: Xyzw,
}

#[derive(Deserialize, Clone, Copy)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Deserialize)]
struct Xyzw {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Deserialize)]
struct Markers {
    markers: Vec<Marker>,
}

#[derive(Deserialize)]
struct Marker {
    label: String,
    kind: String,
    position: Option<Xyz>,
}

/// One frame as the messages give it.
#[derive(Default)]
struct FrameData {
    time_ns: u64,
    bones: Option<Vec<Transform>>,
    markers: Option<Vec<Marker>>,
}

pub fn read_mcap(path: &Path) -> Result<Take, FileError> {
    let bytes = std::fs::read(path).map_err(|e| FileError::io(path, e))?;
    let bad = |location: Location, rule: String| FileError::invalid(path, location, rule);
    let mut frames: BTreeMap<u32, FrameData> = BTreeMap::new();
    if let Some((byte, rule)) = super::mcap_records::record_problem(&bytes) {
        return Err(bad(Location::Byte(byte), rule));
    }
    let stream = mcap::MessageStream::new(&bytes)
        .map_err(|e| bad(Location::File, format!("not a readable MCAP file: {e}")))?;
    for (n, message) in stream.enumerate() {
        let at = || Location::Message(n as u64 + 1);
        let message = message.map_err(|e| bad(at(), e.to_string()))?;
        let topic = message.channel.topic.as_str();
        if topic != BONES_TOPIC && topic != MARKERS_TOPIC {
            continue;
        }
        let frame = frames.entry(message.sequence).or_default();
        frame.time_ns = message.log_time;
        let invalid = |e: serde_json::Error| bad(at(), format!("on {topic}: {e}"));
        if topic == BONES_TOPIC {
            let t: Transforms = serde_json::from_slice(&message.data).map_err(invalid)?;
            frame.bones = Some(t.transforms);
        } else {
            let m: Markers = serde_json::from_slice(&message.data).map_err(invalid)?;
            frame.markers = Some(m.markers);
        }
    }
    if frames.is_empty() {
        return Err(bad(
            Location::File,
            format!("no messages on {BONES_TOPIC} or {MARKERS_TOPIC}"),
        ));
    }
    let settings = metadata(&bytes);
    let rate_hz = settings
        .get("rate_hz")
        .and_then(|r| r.parse::<f64>().ok())
        .filter(|r| r.is_finite() && *r > 0.0)
        .ok_or_else(|| {
            bad(
                Location::File,
                format!("the `{TAKE_METADATA}` metadata record must give a positive rate_hz"),
            )
        })?;
    assemble(path, frames, rate_hz, &settings)
}

fn metadata(bytes: &[u8]) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    if let Ok(reader) = mcap::read::LinearReader::new(bytes) {
        for record in reader.flatten() {
            if let mcap::records::Record::Metadata(m) = record {
                if m.name == TAKE_METADATA {
                    out = m.metadata;
                }
            }
        }
    }
    out
}

fn assemble(
    path: &Path,
    frames: BTreeMap<u32, FrameData>,
    rate_hz: f64,
    settings: &BTreeMap<String, String>,
) -> Result<Take, FileError> {
    let n = frames.len();
    let mut bones: Vec<RigidTrack> = Vec::new();
    let mut markers: Vec<MarkerTrack> = Vec::new();
    let mut take = Take {
        path: path.to_path_buf(),
        format: TakeFormat::Mcap,
        rate_hz,
        declared_frames: settings.get("declared_frames").and_then(|d| d.parse().ok()),
        declared_unit: LengthUnit::Meters,
        start_time: settings.get("start_time").cloned(),
        frames: Vec::with_capacity(n),
        times: Vec::with_capacity(n),
        bones: Vec::new(),
        rigid_bodies: Vec::new(),
        markers: Vec::new(),
        quality_columns: 0,
        warnings: vec![],
        subject_arms: Default::default(),
    };
    let mm = |p: Xyz| [p.x * 1000.0, p.y * 1000.0, p.z * 1000.0];
    for (i, (frame, data)) in frames.into_iter().enumerate() {
        take.frames.push(i64::from(frame));
        take.times.push(data.time_ns as f64 / 1e9);
        for t in data.bones.unwrap_or_default() {
            let (asset, name) = t
                .child_frame_id
                .split_once(':')
                .unwrap_or(("", &t.child_frame_id));
            let k = match bones
                .iter()
                .position(|b| b.asset == asset && b.name == name)
            {
                Some(k) => k,
                None => {
                    bones.push(RigidTrack {
                        asset: asset.into(),
                        name: name.into(),
                        parent: None,
                        rotation: vec![[f64::NAN; 4]; i],
                        position: vec![[f64::NAN; 3]; i],
                    });
                    bones.len() - 1
                }
            };
            let values = [
                t.rotation.x,
                t.rotation.y,
                t.rotation.z,
                t.rotation.w,
                t.translation.x,
                t.translation.y,
                t.translation.z,
            ];
            if values.iter().any(|v| !v.is_finite()) {
                return Err(FileError::invalid(
                    path,
                    Location::Frame(u64::from(frame)),
                    format!("bone `{}` has a non-finite value", t.child_frame_id),
                ));
            }
            bones[k].rotation.resize(i, [f64::NAN; 4]);
            bones[k].position.resize(i, [f64::NAN; 3]);
            bones[k]
                .rotation
                .push([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w]);
            bones[k].position.push(mm(t.translation));
        }
        for m in data.markers.unwrap_or_default() {
            let Some(kind) = MarkerKind::ALL
                .into_iter()
                .find(|k| k.mcap_name() == m.kind)
            else {
                return Err(FileError::invalid(
                    path,
                    Location::Frame(u64::from(frame)),
                    format!("unknown marker kind `{}`", m.kind),
                ));
            };
            let (asset, label) = match m.label.split_once(':') {
                Some((a, l)) if kind != MarkerKind::Unlabeled => {
                    (Some(a.to_string()), l.to_string())
                }
                _ => (None, m.label.clone()),
            };
            let k = match markers
                .iter()
                .position(|t| t.kind == kind && t.asset == asset && t.label == label)
            {
                Some(k) => k,
                None => {
                    markers.push(MarkerTrack {
                        asset,
                        label,
                        kind,
                        position: vec![[f64::NAN; 3]; i],
                    });
                    markers.len() - 1
                }
            };
            let p = m.position.map_or([f64::NAN; 3], mm);
            if m.position.is_some() && p.iter().any(|v| !v.is_finite()) {
                return Err(FileError::invalid(
                    path,
                    Location::Frame(u64::from(frame)),
                    format!("marker `{}` has a non-finite position", m.label),
                ));
            }
            markers[k].position.resize(i, [f64::NAN; 3]);
            markers[k].position.push(p);
        }
    }
    for b in &mut bones {
        b.rotation.resize(n, [f64::NAN; 4]);
        b.position.resize(n, [f64::NAN; 3]);
    }
    for m in &mut markers {
        m.position.resize(n, [f64::NAN; 3]);
    }
    take.bones = bones;
    take.markers = markers;
    Ok(take)
}
