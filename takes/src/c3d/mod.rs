//! C3D files (c3d.org), the format every biomechanics lab can write (Vicon, Qualisys,
//! Motion Analysis, OptiTrack, Codamotion, ART, BKIN, The MotionMonitor…), read by
//! datagrace's own reader of the format (`format.rs`): Intel, DEC and SGI/MIPS processors,
//! integer and float points (integer ones times `POINT:SCALE`). Positions are taken to mm
//! from `POINT:UNITS` (mm, cm, m; a file without it is read as mm, with a warning); a
//! sample whose camera/residual word is negative is invalid and reads as missing; frames
//! are numbered from the header's first frame. Points that `POINT:ANGLES`, `FORCES`,
//! `MOMENTS`, `POWERS` or `SCALARS` list are model outputs, not markers, and are left out;
//! analog, force-plate and event parameters are never read, so no defect of theirs stops a
//! take. A label's subject prefix (`Skeleton_001:RELB`, `Jane:LASI`) is dropped with
//! `SUBJECTS:NAMES` and every other free text of the file: nothing but the marker names
//! leaves this reader (docs/design.md, "Privacy"). Old files repeat 4-letter labels (an
//! EVaRT trial has two `RKNE`, knee and medial knee): the second is `RKNE#2`.

mod format;

use super::{LengthUnit, MarkerKind, MarkerTrack, Take, TakeFormat};
use crate::arm::{ArmParameters, SubjectArms};
use crate::{FileError, Location, ReadValue, TakeWarning};
use format::{Bytes, Header, Layout, Parameters};
use std::path::Path;

/// The point groups whose labels are computed outputs rather than markers.
const MODEL_OUTPUTS: [&str; 5] = ["ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS"];

pub fn read_c3d(path: &Path) -> Result<Take, FileError> {
    let bytes = std::fs::read(path).map_err(|e| FileError::io(path, e))?;
    parse_c3d(path, &bytes)
}

fn invalid(path: &Path, rule: impl Into<String>) -> FileError {
    FileError::invalid(path, Location::File, rule)
}

/// Reads a C3D file's bytes; `path` names it in errors.
pub fn parse_c3d(path: &Path, bytes: &[u8]) -> Result<Take, FileError> {
    let unreadable = |e: String| invalid(path, format!("not a readable C3D file: {e}"));
    let (file, header, section) = format::open(bytes).map_err(unreadable)?;
    let parameters = format::parameters(file, section).map_err(unreadable)?;
    let (layout, mut warnings) =
        layout(&header, &parameters, bytes.len()).map_err(|e| invalid(path, e))?;
    if let Some(first) = parameters.repeated.first() {
        warnings.push(TakeWarning::RepeatedParameters {
            count: parameters.repeated.len(),
            first: first.to_string(),
        });
    }
    match layout.end() {
        Some(end) if end <= bytes.len() => {}
        _ => {
            return Err(invalid(
                path,
                format!(
                "the file promises {} frames of {} points and {} analog samples from byte {} on, \
                     {} bytes each, but has {} bytes: truncated or corrupt",
                layout.frames,
                layout.points,
                layout.analog_per_frame,
                layout.start,
                layout.frame_bytes(),
                bytes.len()
            ),
            ))
        }
    }
    let unit = unit(&parameters, &mut warnings).map_err(|e| invalid(path, e))?;
    let rate_hz = rate(&header, &parameters, &mut warnings).map_err(|e| invalid(path, e))?;
    let labels = labels(&parameters);
    if labels.len() < layout.points {
        return Err(invalid(
            path,
            format!(
                "POINT:LABELS names {} points, POINT:USED says {}",
                labels.len(),
                layout.points
            ),
        ));
    }
    let markers = markers(
        file,
        &layout,
        &labels,
        &model_outputs(&parameters),
        unit.to_mm(),
    );
    let first = i64::from(header.first_frame);
    Ok(Take {
        path: path.to_path_buf(),
        format: TakeFormat::C3d,
        rate_hz,
        declared_frames: None,
        declared_unit: unit,
        start_time: None,
        frames: (0..layout.frames as i64).map(|i| first + i).collect(),
        times: (0..layout.frames).map(|i| i as f64 / rate_hz).collect(),
        bones: vec![],
        rigid_bodies: vec![],
        markers,
        quality_columns: 0,
        subject_arms: subject_arms(&parameters),
        warnings,
    })
}

/// Where the samples are and how many: points from `POINT:USED`, frames from
/// `POINT:FRAMES` (`POINT:LONG_FRAMES` past 65 535), the analog samples between frames
/// from `ANALOG:USED` × the header's samples per channel, and the scale from
/// `POINT:SCALE`, each falling back to the header where the file has no such parameter.
///
/// Where a parameter and the header disagree, the parameter is read unless the data
/// section cannot hold the frames it implies and can hold the header's: then the
/// parameter is stale. Three corpus files show each case: The MotionMonitor writes its
/// channel count (16) where the header wants all analog samples per frame (16 × 7, which
/// the data holds); a golf swing's POINT:FRAMES says 515 where the header and the data
/// have 514; a Kyowa Dengyo file's POINT:USED says 12 where the header, POINT:LABELS and
/// the data have 11 (read as 12, its trajectories jump by metres from frame to frame).
fn layout(
    header: &Header,
    p: &Parameters,
    file_len: usize,
) -> Result<(Layout, Vec<TakeWarning>), String> {
    let count = |group: &str, name: &str| p.get(group, name).and_then(|x| x.count());
    if header.last_frame < header.first_frame && count("POINT", "FRAMES").is_none() {
        return Err(format!(
            "the header's last frame {} is before its first {}",
            header.last_frame, header.first_frame
        ));
    }
    let header_frames =
        usize::from(header.last_frame).saturating_sub(usize::from(header.first_frame)) + 1;
    let frames = count("POINT", "LONG_FRAMES")
        .filter(|&n| n > 65_535)
        .or(count("POINT", "FRAMES"));
    let analog = count("ANALOG", "USED").map(|c| c * usize::from(header.analog_per_channel));
    let fields = [
        (
            "POINT:USED",
            count("POINT", "USED"),
            usize::from(header.points),
        ),
        ("POINT:FRAMES", frames, header_frames),
        (
            "ANALOG:USED × samples per channel",
            analog,
            usize::from(header.analog_per_frame),
        ),
    ];
    let scale = p
        .get("POINT", "SCALE")
        .and_then(|s| s.number())
        .unwrap_or(f64::from(header.scale));
    if scale == 0.0 || !scale.is_finite() {
        return Err(format!(
            "the point scale {scale} is neither positive (integer samples) nor negative (float samples)"
        ));
    }
    let start = (usize::from(header.data_block).max(1) - 1) * 512;
    let layout_of = |values: [usize; 3]| Layout {
        start,
        points: values[0],
        frames: values[1],
        analog_per_frame: values[2],
        scale,
    };
    // Every mix of parameter and header values, the parameters' first, the fewest header
    // values next: the first whose frames the file holds.
    let mut mixes: Vec<[usize; 3]> = (0..8u8)
        .map(|mask| {
            let mut v = [0; 3];
            for (i, (_, parameter, header)) in fields.iter().enumerate() {
                v[i] = match parameter {
                    Some(p) if mask & (1 << i) == 0 => *p,
                    _ => *header,
                };
            }
            v
        })
        .collect();
    mixes.sort_by_key(|v| {
        v.iter()
            .zip(&fields)
            .filter(|(x, f)| f.1 != Some(**x))
            .count()
    });
    let chosen = mixes
        .iter()
        .find(|v| layout_of(**v).end().is_some_and(|end| end <= file_len))
        .copied()
        .unwrap_or(mixes[0]);
    let mut warnings = Vec::new();
    for (value, (name, parameter, header)) in chosen.iter().zip(&fields) {
        match parameter {
            Some(p) if p != header => warnings.push(TakeWarning::CountDisagrees {
                name,
                parameter: *p,
                header: *header,
                read: if p == value {
                    ReadValue::Parameter
                } else {
                    ReadValue::Header
                },
            }),
            _ => {}
        }
    }
    let header_scale = f64::from(header.scale);
    if header_scale != scale {
        // Integer samples are positions times the scale: two scales are two readings of
        // every position, and nothing in the file says which is true (the `c3d` package
        // refuses such a file too). Float samples only scale the residuals.
        if scale > 0.0 || header_scale > 0.0 {
            return Err(format!(
                "POINT:SCALE is {scale} but the header's scale is {header_scale}: integer positions would \
                 differ by a factor of {:.3} between them. Set both to the true scale (ezc3d or Mokka \
                 can edit a C3D file's parameters) and read the file again",
                (scale / header_scale).abs()
            ));
        }
        warnings.push(TakeWarning::ScaleDisagrees {
            parameter: scale,
            header: header_scale,
        });
    }
    Ok((layout_of(chosen), warnings))
}

/// `POINT:UNITS`, its padding trimmed; millimetres, with a warning, where the file has none.
fn unit(p: &Parameters, warnings: &mut Vec<TakeWarning>) -> Result<LengthUnit, String> {
    let Some(text) = p.get("POINT", "UNITS").map(|u| u.strings().concat()) else {
        warnings.push(TakeWarning::NoUnits);
        return Ok(LengthUnit::Millimeters);
    };
    LengthUnit::parse(text.trim())
        .ok_or_else(|| format!("POINT:UNITS is `{text}`; a take needs mm, cm or m"))
}

/// `POINT:RATE`, or the header's rate where the file has none.
fn rate(header: &Header, p: &Parameters, warnings: &mut Vec<TakeWarning>) -> Result<f64, String> {
    let header_rate = f64::from(header.rate);
    let rate = match p.get("POINT", "RATE").and_then(|r| r.number()) {
        Some(r) if (r - header_rate).abs() > 1e-3 * r.abs() => {
            warnings.push(TakeWarning::RateDisagrees {
                parameter: r,
                header: header_rate,
            });
            r
        }
        Some(r) => r,
        None => header_rate,
    };
    if rate.is_finite() && rate > 0.0 {
        Ok(rate)
    } else {
        Err(format!("the point rate {rate} is not a positive number"))
    }
}

/// `POINT:LABELS`, then `LABELS2`, `LABELS3` … for files of more than 255 points.
fn labels(p: &Parameters) -> Vec<String> {
    std::iter::once("LABELS".to_string())
        .chain((2..).map(|n| format!("LABELS{n}")))
        .map_while(|name| p.get("POINT", &name))
        .flat_map(|l| l.strings())
        .collect()
}

/// The labelled markers, model outputs left out; invalid samples are NaN.
fn markers(
    file: Bytes<'_>,
    layout: &Layout,
    labels: &[String],
    outputs: &[String],
    to_mm: f64,
) -> Vec<MarkerTrack> {
    let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
    let mut markers = Vec::new();
    for (column, raw_label) in labels.iter().take(layout.points).enumerate() {
        let name = marker_name(raw_label);
        if outputs.iter().any(|o| o == raw_label.trim() || *o == name) {
            continue;
        }
        let label = match seen
            .entry(name.clone())
            .and_modify(|n| *n += 1)
            .or_insert(1)
        {
            1 => name,
            n => format!("{name}#{n}"),
        };
        let position = (0..layout.frames)
            .map(|f| {
                let s = layout.sample(file, f, column);
                if s.is_valid() {
                    s.xyz.map(|v| v * to_mm)
                } else {
                    [f64::NAN; 3]
                }
            })
            .collect();
        markers.push(MarkerTrack {
            asset: None,
            label,
            kind: MarkerKind::Labeled,
            position,
        });
    }
    markers
}

/// `Skeleton_001:RELB` → `RELB`: the subject prefix goes, as it may be a person's name.
fn marker_name(label: &str) -> String {
    let label = label.trim();
    label.rsplit(':').next().unwrap_or(label).trim().to_string()
}

/// The labels `POINT:ANGLES` … `POINT:SCALARS` list.
fn model_outputs(p: &Parameters) -> Vec<String> {
    MODEL_OUTPUTS
        .iter()
        .filter_map(|group| p.get("POINT", group))
        .flat_map(|l| l.strings())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

/// Vicon's subject measurements in the PROCESSING group (RShoulderOffset, RElbowWidth,
/// RWristWidth, and the L… twins), mm: the arm measures of marker kinematics
/// (docs/design.md, "Joint centres from markers").
fn subject_arms(p: &Parameters) -> SubjectArms {
    let value = |name: String| p.get("PROCESSING", &name.to_ascii_uppercase())?.number();
    let side = |s: char| {
        Some(ArmParameters {
            shoulder_offset_mm: value(format!("{s}ShoulderOffset"))?,
            elbow_width_mm: value(format!("{s}ElbowWidth"))?,
            wrist_width_mm: value(format!("{s}WristWidth"))?,
        })
    };
    SubjectArms {
        right: side('R'),
        left: side('L'),
    }
}

#[cfg(test)]
mod tests {
    use super::parse_c3d;
    use std::path::Path;

    #[derive(Clone, Copy)]
    enum Cpu {
        Intel,
        Dec,
        Mips,
    }

    /// Numbers as each processor writes them.
    fn i16_bytes(cpu: Cpu, v: i16) -> [u8; 2] {
        match cpu {
            Cpu::Mips => v.to_be_bytes(),
            _ => v.to_le_bytes(),
        }
    }
    fn f32_bytes(cpu: Cpu, v: f32) -> [u8; 4] {
        match cpu {
            Cpu::Intel => v.to_le_bytes(),
            Cpu::Mips => v.to_be_bytes(),
            // A VAX F-float: four times the IEEE value, its 16-bit halves swapped.
            Cpu::Dec => {
                let b = (v * 4.0).to_le_bytes();
                [b[2], b[3], b[0], b[1]]
            }
        }
    }

    /// A parameter record: name length, group id, name, offset, type, dimensions, data,
    /// an empty description.
    fn record(cpu: Cpu, group: i8, name: &str, kind: i8, dims: &[u8], data: &[u8]) -> Vec<u8> {
        let mut body = vec![kind as u8, dims.len() as u8];
        body.extend(dims);
        body.extend(data);
        body.push(0);
        let mut r = vec![name.len() as u8, group as u8];
        r.extend(name.bytes());
        r.extend(i16_bytes(cpu, body.len() as i16 + 2));
        r.extend(body);
        r
    }

    /// A one-marker C3D file (`RELB`, mm, 100 Hz) whose frames have the given positions
    /// and camera/residual words; float samples where `scale` is negative.
    fn file(cpu: Cpu, scale: f32, frames: &[([f32; 3], i16)]) -> Vec<u8> {
        let int = |v: i16| i16_bytes(cpu, v).to_vec();
        let float = |v: f32| f32_bytes(cpu, v).to_vec();
        let mut header = vec![2u8, 0x50];
        for word in [1, 0, 1, frames.len() as i16, 0] {
            header.extend(int(word));
        }
        header.extend(float(scale));
        header.extend(int(4)); // data from block 4
        header.extend(int(0));
        header.extend(float(100.0));
        header.resize(512, 0);
        let mut section = vec![1, 0x50, 2, [84, 85, 86][cpu as usize]];
        let group = |id: i8, name: &str| {
            let mut r = vec![name.len() as u8, id as u8];
            r.extend(name.bytes());
            r.extend(i16_bytes(cpu, 3));
            r.push(0);
            r
        };
        section.extend(group(-1, "POINT"));
        section.extend(record(cpu, 1, "USED", 2, &[], &int(1)));
        section.extend(record(cpu, 1, "FRAMES", 2, &[], &int(frames.len() as i16)));
        section.extend(record(cpu, 1, "SCALE", 4, &[], &float(scale)));
        section.extend(record(cpu, 1, "RATE", 4, &[], &float(100.0)));
        section.extend(record(cpu, 1, "UNITS", -1, &[4], b"mm  "));
        section.extend(record(cpu, 1, "LABELS", -1, &[4, 1], b"RELB"));
        section.resize(1024, 0);
        let mut bytes = [header, section].concat();
        for &(xyz, word) in frames {
            for v in xyz {
                if scale < 0.0 {
                    bytes.extend(float(v));
                } else {
                    bytes.extend(int((v / scale) as i16));
                }
            }
            if scale < 0.0 {
                bytes.extend(float(f32::from(word)));
            } else {
                bytes.extend(int(word));
            }
        }
        bytes.resize(bytes.len().div_ceil(512) * 512, 0);
        bytes
    }

    /// Every camera/residual word a writer can give: cameras in the high byte, residual
    /// 0–255 in the low byte, and −1.
    fn words() -> Vec<i16> {
        let mut words: Vec<i16> = (0..=255).map(|r| r | 0x3F00).collect();
        words.extend([-1, 0x7F00 | 0xFF, -1]);
        words
    }

    #[test]
    fn a_sample_is_invalid_when_its_whole_camera_residual_word_is_negative_in_every_format() {
        let words = words();
        let frames: Vec<([f32; 3], i16)> = words
            .iter()
            .enumerate()
            .map(|(i, &w)| ([i as f32, 2.0 * i as f32, -(i as f32)], w))
            .collect();
        for cpu in [Cpu::Intel, Cpu::Dec, Cpu::Mips] {
            for scale in [-1.0f32, 0.5] {
                let take = parse_c3d(Path::new("t.c3d"), &file(cpu, scale, &frames)).unwrap();
                let relb = take.labeled_marker("RELB").unwrap();
                assert_eq!(relb.position.len(), words.len());
                for (i, (p, &w)) in relb.position.iter().zip(&words).enumerate() {
                    if w < 0 {
                        assert!(p.iter().all(|v| v.is_nan()), "frame {i} word {w}");
                    } else {
                        // Residual bytes of 128 and more are valid (c3dio read them as
                        // negative i8).
                        assert_eq!(
                            *p,
                            [i as f64, 2.0 * i as f64, -(i as f64)],
                            "frame {i} word {w:#x}"
                        );
                    }
                }
                assert_eq!(take.rate_hz, 100.0);
                assert!(take.warnings.is_empty(), "{:?}", take.warnings);
            }
        }
    }

    #[test]
    fn a_float_sample_with_coordinates_that_are_not_numbers_is_invalid() {
        let bytes = file(
            Cpu::Intel,
            -1.0,
            &[([f32::NAN, 1.0, 1.0], 0), ([1.0, 1.0, 1.0], 0)],
        );
        let take = parse_c3d(Path::new("t.c3d"), &bytes).unwrap();
        let p = &take.labeled_marker("RELB").unwrap().position;
        assert!(p[0].iter().all(|v| v.is_nan()));
        assert_eq!(p[1], [1.0; 3]);
    }

    #[test]
    fn a_data_section_shorter_than_its_frames_is_refused_not_read_short() {
        let frames = vec![([1.0f32; 3], 0i16); 300];
        let mut bytes = file(Cpu::Intel, -1.0, &frames);
        bytes.truncate(bytes.len() - 1024);
        let err = parse_c3d(Path::new("short.c3d"), &bytes)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("short.c3d") && err.contains("truncated"),
            "{err}"
        );
    }

    #[test]
    fn a_parameter_record_pointing_backwards_is_a_malformed_section() {
        let mut bytes = file(Cpu::Intel, -1.0, &[([1.0; 3], 0)]);
        // The POINT group's offset (bytes 7–8 of its record, after the 4-byte preamble).
        bytes[512 + 4 + 7..512 + 4 + 9].copy_from_slice(&(-1i16).to_le_bytes());
        let err = parse_c3d(Path::new("bad.c3d"), &bytes)
            .unwrap_err()
            .to_string();
        assert!(err.contains("C3D") && err.contains("backwards"), "{err}");
    }
}
