//! The take file formats synth can write: Motive CSV 1.24 (the default, as DataGRACE
//! recorded), TRC (markers only, as Motive's OpenSim export), and MCAP with datagrace's
//! channels (schema::mcap). All stream frame by frame.

use super::body::{MarkerPlacement, Pose};
use super::motive_csv::{MotiveWriter, TakeSettings};
use ingest::take::mcap_out::{mcap_error, nanoseconds, time_json};
use ingest::take::push_fixed6;
use nalgebra::Vector3;
use schema::mcap::{
    BONES_SCHEMA, BONES_TOPIC, FRAME_TRANSFORMS_JSON_SCHEMA, LABELED_MARKERS_JSON_SCHEMA,
    MARKERS_SCHEMA, MARKERS_TOPIC, TAKE_METADATA,
};
use schema::Bone;
use std::collections::BTreeMap;
use std::io::{self, BufWriter, Seek, Write};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TakeFileFormat {
    #[default]
    MotiveCsv,
    Trc,
    Mcap,
}

impl TakeFileFormat {
    pub const ALL: [TakeFileFormat; 3] = [
        TakeFileFormat::MotiveCsv,
        TakeFileFormat::Trc,
        TakeFileFormat::Mcap,
    ];

    /// The name `--take-format` takes.
    pub fn name(self) -> &'static str {
        match self {
            TakeFileFormat::MotiveCsv => "motive-csv",
            TakeFileFormat::Trc => "trc",
            TakeFileFormat::Mcap => "mcap",
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            TakeFileFormat::MotiveCsv => "csv",
            TakeFileFormat::Trc => "trc",
            TakeFileFormat::Mcap => "mcap",
        }
    }
}

/// One frame of a take as the generator produced it.
pub struct FrameRecord<'a> {
    pub frame: u32,
    pub time_s: f64,
    pub pose: &'a Pose,
    /// Where the skeleton solver puts each marker.
    pub expected: &'a [Vector3<f64>],
    /// What the cameras saw under each label (`None` = occluded).
    pub measured: &'a [Option<Vector3<f64>>],
}

pub trait TakeSink {
    fn frame(&mut self, f: &FrameRecord) -> io::Result<()>;
    fn finish(self: Box<Self>) -> io::Result<()>;
}

pub fn open_sink(
    format: TakeFileFormat,
    file: std::fs::File,
    settings: &TakeSettings,
    markers: &[MarkerPlacement],
) -> io::Result<Box<dyn TakeSink + Send>> {
    let out = BufWriter::with_capacity(1 << 20, file);
    Ok(match format {
        TakeFileFormat::MotiveCsv => Box::new(MotiveWriter::new(out, settings, markers)?),
        TakeFileFormat::Trc => Box::new(TrcWriter::new(out, settings, markers)?),
        TakeFileFormat::Mcap => Box::new(McapTakeWriter::new(out, settings, markers)?),
    })
}

impl<W: Write + Send> TakeSink for MotiveWriter<W> {
    fn frame(&mut self, f: &FrameRecord) -> io::Result<()> {
        MotiveWriter::frame(self, f.frame, f.time_s, f.pose, f.expected, f.measured)
    }

    fn finish(self: Box<Self>) -> io::Result<()> {
        MotiveWriter::finish(*self).map(drop)
    }
}

/// TRC as Motive exports it: tab-separated, millimetres, labelled markers only.
struct TrcWriter<W: Write> {
    out: W,
    line: Vec<u8>,
}

impl<W: Write> TrcWriter<W> {
    fn new(mut out: W, s: &TakeSettings, markers: &[MarkerPlacement]) -> io::Result<Self> {
        let n = markers.len();
        write!(out, "PathFileType\t4\t(X/Y/Z)\t{}.trc\r\n", s.take_name)?;
        write!(out, "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\r\n")?;
        write!(
            out,
            "{0}\t{0}\t{1}\t{n}\tmm\t{0}\t0\t{1}\r\n",
            s.rate, s.total_frames
        )?;
        let labels: Vec<&str> = markers.iter().map(|m| m.label.as_str()).collect();
        write!(out, "Frame#\tTime\t{}\r\n", labels.join("\t\t\t"))?;
        let axes: Vec<String> = (1..=n).map(|i| format!("X{i}\tY{i}\tZ{i}")).collect();
        write!(out, "\t\t{}\r\n\r\n", axes.join("\t"))?;
        Ok(TrcWriter {
            out,
            line: Vec::with_capacity(4096),
        })
    }
}

impl<W: Write + Send> TakeSink for TrcWriter<W> {
    fn frame(&mut self, f: &FrameRecord) -> io::Result<()> {
        let line = &mut self.line;
        line.clear();
        line.extend_from_slice(format!("{}\t", f.frame).as_bytes());
        push_fixed6(line, f.time_s);
        for m in f.measured {
            for k in 0..3 {
                line.push(b'\t');
                if let Some(p) = m {
                    push_fixed6(line, p[k]);
                }
            }
        }
        line.extend_from_slice(b"\r\n");
        self.out.write_all(line)
    }

    fn finish(mut self: Box<Self>) -> io::Result<()> {
        self.out.flush()
    }
}

/// MCAP with one bones message and one markers message per frame (docs/mcap.md).
struct McapTakeWriter<W: Write + Seek> {
    writer: mcap::Writer<W>,
    bones_channel: u16,
    markers_channel: u16,
    bone_names: Vec<String>,
    marker_names: Vec<String>,
}

impl<W: Write + Seek> McapTakeWriter<W> {
    fn new(out: W, s: &TakeSettings, markers: &[MarkerPlacement]) -> io::Result<Self> {
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .create(out)
            .map_err(mcap_error)?;
        let none = BTreeMap::new();
        let bones_schema = writer
            .add_schema(
                BONES_SCHEMA,
                "jsonschema",
                FRAME_TRANSFORMS_JSON_SCHEMA.as_bytes(),
            )
            .map_err(mcap_error)?;
        let markers_schema = writer
            .add_schema(
                MARKERS_SCHEMA,
                "jsonschema",
                LABELED_MARKERS_JSON_SCHEMA.as_bytes(),
            )
            .map_err(mcap_error)?;
        let bones_channel = writer
            .add_channel(bones_schema, BONES_TOPIC, "json", &none)
            .map_err(mcap_error)?;
        let markers_channel = writer
            .add_channel(markers_schema, MARKERS_TOPIC, "json", &none)
            .map_err(mcap_error)?;
        let metadata = BTreeMap::from([
            ("rate_hz".to_string(), s.rate.to_string()),
            ("take_name".to_string(), s.take_name.clone()),
            ("start_time".to_string(), s.start_time.clone()),
            ("declared_frames".to_string(), s.total_frames.to_string()),
        ]);
        writer
            .write_metadata(&mcap::records::Metadata {
                name: TAKE_METADATA.into(),
                metadata,
            })
            .map_err(mcap_error)?;
        let bone_names = Bone::UPPER_BODY
            .iter()
            .map(|b| match b {
                Bone::Hip => format!("{0}:{0}", s.asset),
                other => format!("{}:{}", s.asset, other.motive_name()),
            })
            .collect();
        let marker_names = markers
            .iter()
            .map(|m| format!("{}:{}", s.asset, m.label))
            .collect();
        Ok(McapTakeWriter {
            writer,
            bones_channel,
            markers_channel,
            bone_names,
            marker_names,
        })
    }
}

fn metres(p: &Vector3<f64>) -> serde_json::Value {
    serde_json::json!({"x": p.x / 1000.0, "y": p.y / 1000.0, "z": p.z / 1000.0})
}

impl<W: Write + Seek + Send> TakeSink for McapTakeWriter<W> {
    fn frame(&mut self, f: &FrameRecord) -> io::Result<()> {
        let stamp = time_json(f.time_s);
        let transforms: Vec<serde_json::Value> = f
            .pose
            .rotation
            .iter()
            .zip(&f.pose.position)
            .zip(&self.bone_names)
            .map(|((q, p), name)| {
                let c = q.coords;
                let s = if c.w < 0.0 { -1.0 } else { 1.0 };
                serde_json::json!({
                    "timestamp": stamp, "parent_frame_id": "world", "child_frame_id": name,
                    "translation": metres(p),
                    "rotation": {"x": s * c.x, "y": s * c.y, "z": s * c.z, "w": s * c.w},
                })
            })
            .collect();
        let mut markers: Vec<serde_json::Value> = Vec::with_capacity(2 * f.measured.len());
        for (name, m) in self.marker_names.iter().zip(f.measured) {
            markers.push(serde_json::json!({"label": name, "kind": "labeled", "position": m.as_ref().map(metres)}));
        }
        for (name, e) in self.marker_names.iter().zip(f.expected) {
            markers.push(
                serde_json::json!({"label": name, "kind": "bone_marker", "position": metres(e)}),
            );
        }
        let ns = nanoseconds(f.time_s);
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
                sequence: f.frame,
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

    fn finish(mut self: Box<Self>) -> io::Result<()> {
        self.writer.finish().map_err(mcap_error).map(drop)
    }
}
