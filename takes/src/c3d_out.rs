//! C3D output (`convert --out FILE.c3d`, `synth --take-format c3d`): Intel byte order,
//! float points in mm, frames numbered from 1, a missing sample as residual −1 — the
//! layout Vicon Nexus and Motive write. Frames stream out one at a time.
//!
//! Written here rather than with the c3dio crate's writer, which lays out the parameter groups in
//! `HashMap` order (a different file on every run, where synth and convert must give the
//! same bytes for the same input) and holds the whole take in memory.

use std::io::{self, Write};

const BLOCK: usize = 512;
/// The processor byte of the parameter section: 84 = Intel.
const INTEL: u8 = 84;
/// C3D's header counts frames in 16 bits, and a parameter's dimensions in 8.
pub const MAX_FRAMES: usize = u16::MAX as usize;
pub const MAX_POINTS: usize = u8::MAX as usize;
const MAX_LABEL: usize = 255;

/// What a C3D file declares before its frames.
pub struct C3dLayout<'a> {
    pub labels: &'a [String],
    pub rate_hz: f64,
    pub frames: usize,
    /// `PROCESSING` parameters (Vicon's subject measurements: `RShoulderOffset`, …), mm.
    pub processing: &'a [(&'a str, f64)],
}

impl C3dLayout<'_> {
    /// Why a take does not fit C3D's fixed-width fields, if it does not.
    pub fn refusal(&self) -> Option<String> {
        if self.frames == 0 || self.frames > MAX_FRAMES {
            return Some(format!(
                "a C3D file holds 1 to {MAX_FRAMES} frames; this take has {}",
                self.frames
            ));
        }
        if self.labels.len() > MAX_POINTS {
            return Some(format!(
                "a C3D file's POINT:LABELS holds at most {MAX_POINTS} markers; this take has {}",
                self.labels.len()
            ));
        }
        if let Some(l) = self
            .labels
            .iter()
            .find(|l| l.len() > MAX_LABEL || !l.is_ascii())
        {
            return Some(format!(
                "marker label `{l}` does not fit C3D (ASCII, at most {MAX_LABEL} characters)"
            ));
        }
        None
    }
}

/// Writes a C3D file frame by frame; `finish` checks that every declared frame came.
pub struct C3dWriter<W: Write> {
    out: W,
    points: usize,
    remaining: usize,
    written: usize,
    frame: Vec<u8>,
}

impl<W: Write> C3dWriter<W> {
    pub fn new(mut out: W, layout: &C3dLayout) -> io::Result<Self> {
        if let Some(why) = layout.refusal() {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, why));
        }
        // The section's size does not depend on the DATA_START value it holds.
        let data_start = 2 + parameter_section(layout, 0).len() / BLOCK;
        let parameters = parameter_section(layout, data_start);
        out.write_all(&header(layout, data_start))?;
        out.write_all(&parameters)?;
        Ok(C3dWriter {
            out,
            points: layout.labels.len(),
            remaining: layout.frames,
            written: 0,
            frame: Vec::with_capacity(16 * layout.labels.len()),
        })
    }

    /// One frame: a position in mm per label, `None` where the marker is missing.
    pub fn frame(&mut self, points: &[Option<[f64; 3]>]) -> io::Result<()> {
        if points.len() != self.points || self.remaining == 0 {
            return Err(io::Error::other(
                "a C3D frame must give every declared marker, for no more than the declared frames",
            ));
        }
        self.frame.clear();
        for p in points {
            let words = match p {
                Some([x, y, z]) => [*x as f32, *y as f32, *z as f32, 0.0],
                None => [0.0, 0.0, 0.0, -1.0],
            };
            for w in words {
                self.frame.extend_from_slice(&w.to_le_bytes());
            }
        }
        self.out.write_all(&self.frame)?;
        self.written += self.frame.len();
        self.remaining -= 1;
        Ok(())
    }

    /// Pads the data to whole blocks and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        if self.remaining > 0 {
            return Err(io::Error::other(format!(
                "{} declared C3D frames were never written",
                self.remaining
            )));
        }
        let pad = (BLOCK - self.written % BLOCK) % BLOCK;
        self.out.write_all(&vec![0; pad])?;
        Ok(self.out)
    }
}

fn header(layout: &C3dLayout, data_start: usize) -> Vec<u8> {
    let mut h = vec![0u8; BLOCK];
    let mut put = |at: usize, bytes: &[u8]| h[at..at + bytes.len()].copy_from_slice(bytes);
    put(0, &[2, 0x50]);
    put(2, &(layout.labels.len() as u16).to_le_bytes());
    put(6, &1u16.to_le_bytes());
    put(8, &(layout.frames as u16).to_le_bytes());
    put(10, &10u16.to_le_bytes());
    put(12, &(-1.0f32).to_le_bytes());
    put(16, &(data_start as u16).to_le_bytes());
    put(20, &(layout.rate_hz as f32).to_le_bytes());
    h
}

/// The value of one parameter.
enum Value<'a> {
    Integer(i16),
    Float(f32),
    Text(&'a str),
    /// Fixed-width, space-padded strings: a 2-D character array.
    Texts(&'a [String]),
}

/// Parameter records as C3D lays them out: name, group id, offset to the next record,
/// type, dimensions, data, description.
struct Records(Vec<u8>);

impl Records {
    fn group(&mut self, id: u8, name: &str, description: &str) {
        let b = &mut self.0;
        b.push(name.len() as u8);
        b.push((id as i8).wrapping_neg() as u8);
        b.extend_from_slice(name.as_bytes());
        b.extend_from_slice(&((3 + description.len()) as u16).to_le_bytes());
        b.push(description.len() as u8);
        b.extend_from_slice(description.as_bytes());
    }

    fn parameter(&mut self, group: u8, name: &str, value: Value) {
        let (kind, dims, data): (i8, Vec<u8>, Vec<u8>) = match value {
            Value::Integer(v) => (2, vec![], v.to_le_bytes().to_vec()),
            Value::Float(v) => (4, vec![], v.to_le_bytes().to_vec()),
            Value::Text(s) => (-1, vec![s.len() as u8], s.as_bytes().to_vec()),
            Value::Texts(items) => {
                let width = items.iter().map(String::len).max().unwrap_or(0).max(1);
                let data = items
                    .iter()
                    .flat_map(|s| format!("{s:<width$}").into_bytes())
                    .collect();
                (-1, vec![width as u8, items.len() as u8], data)
            }
        };
        let b = &mut self.0;
        b.push(name.len() as u8);
        b.push(group);
        b.extend_from_slice(name.to_ascii_uppercase().as_bytes());
        let next = 2 + 1 + 1 + dims.len() + data.len() + 1;
        b.extend_from_slice(&(next as u16).to_le_bytes());
        b.push(kind as u8);
        b.push(dims.len() as u8);
        b.extend_from_slice(&dims);
        b.extend_from_slice(&data);
        b.push(0);
    }
}

const POINT: u8 = 1;
const ANALOG: u8 = 2;
const PROCESSING: u8 = 3;

/// The parameter section, padded to whole blocks; zeros after the last record end it.
fn parameter_section(layout: &C3dLayout, data_start: usize) -> Vec<u8> {
    let mut r = Records(Vec::new());
    let frames = layout.frames as u16 as i16;
    r.group(POINT, "POINT", "3-D point parameters");
    r.parameter(POINT, "USED", Value::Integer(layout.labels.len() as i16));
    r.parameter(POINT, "FRAMES", Value::Integer(frames));
    r.parameter(POINT, "SCALE", Value::Float(-1.0));
    r.parameter(POINT, "DATA_START", Value::Integer(data_start as i16));
    r.parameter(POINT, "RATE", Value::Float(layout.rate_hz as f32));
    r.parameter(POINT, "UNITS", Value::Text("mm"));
    r.parameter(POINT, "LABELS", Value::Texts(layout.labels));
    r.parameter(POINT, "DESCRIPTIONS", Value::Texts(layout.labels));
    r.group(ANALOG, "ANALOG", "analog data parameters");
    r.parameter(ANALOG, "USED", Value::Integer(0));
    r.parameter(ANALOG, "RATE", Value::Float(0.0));
    if !layout.processing.is_empty() {
        r.group(PROCESSING, "PROCESSING", "subject measurements");
        for (name, mm) in layout.processing {
            r.parameter(PROCESSING, name, Value::Float(*mm as f32));
        }
    }
    let records = r.0;
    let blocks = (4 + records.len() + 2).div_ceil(BLOCK);
    let mut section = vec![0u8; blocks * BLOCK];
    section[..4].copy_from_slice(&[1, 0x50, blocks as u8, INTEL]);
    section[4..4 + records.len()].copy_from_slice(&records);
    section
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c3d::parse_c3d;
    use std::path::Path;

    fn write(labels: &[String], frames: &[Vec<Option<[f64; 3]>>]) -> Vec<u8> {
        let layout = C3dLayout {
            labels,
            rate_hz: 120.0,
            frames: frames.len(),
            processing: &[
                ("RShoulderOffset", 41.5),
                ("RElbowWidth", 70.25),
                ("RWristWidth", 33.0),
                ("LShoulderOffset", 40.0),
            ],
        };
        let mut w = C3dWriter::new(Vec::new(), &layout).unwrap();
        for f in frames {
            w.frame(f).unwrap();
        }
        w.finish().unwrap()
    }

    #[test]
    fn a_written_file_reads_back_with_its_labels_rate_frames_and_gaps() {
        let labels = vec!["RSHO".to_string(), "CLAV".to_string()];
        let frames: Vec<Vec<Option<[f64; 3]>>> = (0..300)
            .map(|i| {
                let t = f64::from(i);
                vec![
                    Some([t, -2.5 * t, 1000.25]),
                    (i % 7 != 3).then_some([0.5, t * t, -t]),
                ]
            })
            .collect();
        let bytes = write(&labels, &frames);
        assert_eq!(bytes.len() % BLOCK, 0);
        let take = parse_c3d(Path::new("t.c3d"), &bytes).unwrap();
        assert_eq!(take.rate_hz, 120.0);
        assert_eq!(take.frames, (1..=300).collect::<Vec<i64>>());
        let got: Vec<&str> = take.markers.iter().map(|m| m.label.as_str()).collect();
        assert_eq!(got, ["RSHO", "CLAV"]);
        let right = take.subject_arms.right.expect("PROCESSING read back");
        assert_eq!(
            (
                right.shoulder_offset_mm,
                right.elbow_width_mm,
                right.wrist_width_mm
            ),
            (41.5, 70.25, 33.0)
        );
        assert_eq!(take.subject_arms.left, None, "a side needs all three");
        for (i, f) in frames.iter().enumerate() {
            for (m, want) in take.markers.iter().zip(f) {
                match want {
                    Some(p) => assert_eq!(m.position[i], p.map(|v| f64::from(v as f32))),
                    None => assert!(m.position[i].iter().all(|v| v.is_nan())),
                }
            }
        }
    }

    #[test]
    fn the_same_take_gives_the_same_bytes() {
        let labels = vec!["A".to_string()];
        let frames = vec![vec![Some([1.0, 2.0, 3.0])]; 5];
        assert_eq!(write(&labels, &frames), write(&labels, &frames));
    }

    #[test]
    fn what_c3d_cannot_hold_is_refused_before_anything_is_written() {
        let many: Vec<String> = (0..256).map(|i| format!("M{i}")).collect();
        let layout = |labels, frames| C3dLayout {
            labels,
            rate_hz: 100.0,
            frames,
            processing: &[],
        };
        let refusal = layout(&many, 10).refusal().unwrap();
        assert!(refusal.contains("at most 255 markers"), "{refusal}");
        let refusal = layout(&many[..1], 70_000).refusal().unwrap();
        assert!(refusal.contains("1 to 65535 frames"), "{refusal}");
        let mut w = C3dWriter::new(Vec::new(), &layout(&many[..1], 2)).unwrap();
        w.frame(&[None]).unwrap();
        assert!(w.finish().is_err(), "a frame short");
    }
}
