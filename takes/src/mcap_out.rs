//! MCAP output with datagrace's take channels (schema::mcap, docs/mcap.md), frame by frame:
//! `synth --take-format mcap` and `convert --out FILE.mcap`. Also the pieces every MCAP
//! datagrace writes shares: JSON timestamps and error conversion.

use super::{MarkerKind, Take};
use crate::FileError;
use schema::mcap::{
    BONES_SCHEMA, BONES_TOPIC, FRAME_TRANSFORMS_JSON_SCHEMA, LABELED_MARKERS_JSON_SCHEMA,
    MARKERS_SCHEMA, MARKERS_TOPIC, TAKE_METADATA,
};
use std::collections::BTreeMap;
use std::io::{self, Seek, Write};
use std::path::Path;

/// `{sec, nsec}` of seconds from the start of a take.
pub fn time_json(t: f64) -> serde_json::Value {
    let ns = nanoseconds(t);
    serde_json::json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

pub fn nanoseconds(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

pub fn mcap_error(e: mcap::McapError) -> io::Error {
    io::Error::other(e.to_string())
}

/// What an MCAP take declares before its frames.
pub struct McapTakeLayout {
    pub rate_hz: f64,
    /// The `take_metadata` record's other entries (take_name, start_time, declared_frames).
    pub metadata: BTreeMap<String, String>,
    /// Bone frame ids, `Asset:Bone`.
    pub bones: Vec<String>,
    /// Marker labels (`Asset:Label`, or a bare label) and kinds.
    pub markers: Vec<(String, MarkerKind)>,
}

/// One bone in one frame: quaternion x, y, z, w and origin in mm.
pub type BonePose = ([f64; 4], [f64; 3]);

pub struct McapTakeWriter<W: Write + Seek> {
    writer: mcap::Writer<W>,
    bones_channel: u16,
    markers_channel: u16,
    layout: McapTakeLayout,
}

impl<W: Write + Seek> McapTakeWriter<W> {
    pub fn new(out: W, mut layout: McapTakeLayout) -> io::Result<Self> {
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .create(out)
            .map_err(mcap_error)?;
        let none = BTreeMap::new();
        let mut channel = |schema, json: &str, topic| {
            let id = writer
                .add_schema(schema, "jsonschema", json.as_bytes())
                .map_err(mcap_error)?;
            writer
                .add_channel(id, topic, "json", &none)
                .map_err(mcap_error)
        };
        let bones_channel = channel(BONES_SCHEMA, FRAME_TRANSFORMS_JSON_SCHEMA, BONES_TOPIC)?;
        let markers_channel = channel(MARKERS_SCHEMA, LABELED_MARKERS_JSON_SCHEMA, MARKERS_TOPIC)?;
        let mut metadata = std::mem::take(&mut layout.metadata);
        metadata.insert("rate_hz".into(), layout.rate_hz.to_string());
        writer
            .write_metadata(&mcap::records::Metadata {
                name: TAKE_METADATA.into(),
                metadata,
            })
            .map_err(mcap_error)?;
        Ok(McapTakeWriter {
            writer,
            bones_channel,
            markers_channel,
            layout,
        })
    }

    /// One frame: a pose per declared bone and a position (mm) per declared marker, `None`
    /// where missing. `sequence` is the frame number.
    pub fn frame(
        &mut self,
        sequence: u32,
        time_s: f64,
        bones: &[Option<BonePose>],
        markers: &[Option<[f64; 3]>],
    ) -> io::Result<()> {
        let stamp = time_json(time_s);
        let transforms: Vec<serde_json::Value> = self
            .layout
            .bones
            .iter()
            .zip(bones)
            .filter_map(|(name, pose)| Some((name, pose.as_ref()?)))
            .map(|(name, (q, p))| {
                serde_json::json!({
                    "timestamp": stamp, "parent_frame_id": "world", "child_frame_id": name,
                    "translation": metres(p),
                    "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
                })
            })
            .collect();
        let markers: Vec<serde_json::Value> = self
            .layout
            .markers
            .iter()
            .zip(markers)
            .map(|((label, kind), p)| {
                serde_json::json!({"label": label, "kind": kind.mcap_name(), "position": p.as_ref().map(metres)})
            })
            .collect();
        let ns = nanoseconds(time_s);
        for (channel_id, body) in [
            (
                self.bones_channel,
                serde_json::json!({"transforms": transforms}),
            ),
            (
                self.markers_channel,
                serde_json::json!({"timestamp": stamp, "markers": markers}),
            ),
        ] {
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence,
                log_time: ns,
                publish_time: ns,
            };
            let bytes = serde_json::to_vec(&body).map_err(io::Error::other)?;
            self.writer
                .write_to_known_channel(&header, &bytes)
                .map_err(mcap_error)?;
        }
        Ok(())
    }

    pub fn finish(mut self) -> io::Result<()> {
        self.writer.finish().map_err(mcap_error).map(drop)
    }
}

fn metres(p: &[f64; 3]) -> serde_json::Value {
    serde_json::json!({"x": p[0] / 1000.0, "y": p[1] / 1000.0, "z": p[2] / 1000.0})
}

/// `take` as an MCAP take: every bone and every marker (all kinds, with their assets).
/// Rigid bodies have no channel; the count left out is returned.
pub fn write_take_mcap(take: &Take, path: &Path) -> Result<usize, FileError> {
    let named = |asset: &Option<String>, label: &str| match asset {
        Some(a) => format!("{a}:{label}"),
        None => label.to_string(),
    };
    let mut metadata = BTreeMap::new();
    if let Some(start) = &take.start_time {
        metadata.insert("start_time".to_string(), start.clone());
    }
    let layout = McapTakeLayout {
        rate_hz: take.rate_hz,
        metadata,
        bones: take
            .bones
            .iter()
            .map(|b| format!("{}:{}", b.asset, b.name))
            .collect(),
        markers: take
            .markers
            .iter()
            .map(|m| (named(&m.asset, &m.label), m.kind))
            .collect(),
    };
    let present = |p: [f64; 3]| p.iter().all(|v| v.is_finite()).then_some(p);
    schema::output::write_atomically(path, |w| {
        let mut out = McapTakeWriter::new(w, layout)?;
        let mut bones = Vec::with_capacity(take.bones.len());
        let mut markers = Vec::with_capacity(take.markers.len());
        for (row, (&frame, &time)) in take.frames.iter().zip(&take.times).enumerate() {
            let sequence = u32::try_from(frame).map_err(|_| {
                io::Error::other(format!(
                    "frame {frame} is not an MCAP sequence number (0 to 2³²−1)"
                ))
            })?;
            bones.clear();
            bones.extend(take.bones.iter().map(|b| {
                let q = b.rotation[row];
                let p = present(b.position[row])?;
                q.iter().all(|v| v.is_finite()).then_some((q, p))
            }));
            markers.clear();
            markers.extend(take.markers.iter().map(|m| present(m.position[row])));
            out.frame(sequence, time, &bones, &markers)?;
        }
        out.finish()
    })?;
    Ok(take.rigid_bodies.len())
}
