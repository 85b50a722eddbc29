//! C3D files (c3d.org), the format every biomechanics lab can write (Vicon, Qualisys,
//! Motion Analysis, OptiTrack, Codamotion), read with the `c3dio` crate: Intel, DEC and
//! SGI/MIPS processors, integer and float points (integer ones times `POINT:SCALE`).
//! Positions are taken to mm from `POINT:UNITS` (mm, cm, m); a sample whose residual is
//! negative is invalid and reads as missing; frames are numbered from the header's first
//! frame; labels beyond the header's point count (`POINT:USED`) are ignored. Points that
//! `POINT:ANGLES`, `FORCES`, `MOMENTS`, `POWERS` or `SCALARS` list are model outputs, not
//! markers, and are left out. A label's subject prefix (`Skeleton_001:RELB`,
//! `Jane:LASI`) is dropped with `SUBJECTS:NAMES` and every other free text of the file:
//! nothing but the marker names leaves this reader (SPEC §2). Old files repeat 4-letter
//! labels (an EVaRT trial has two `RKNE`, knee and medial knee): the second is `RKNE#2`.

use super::{LengthUnit, MarkerKind, MarkerTrack, Take, TakeFormat};
use crate::marker_model::{ArmParameters, SubjectArms};
use crate::{IngestError, Location};
use c3dio::C3d;
use std::path::Path;

/// The point groups whose labels are computed outputs rather than markers.
const MODEL_OUTPUTS: [&str; 5] = ["ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS"];

pub fn read_c3d(path: &Path) -> Result<Take, IngestError> {
    let bytes = std::fs::read(path).map_err(|e| IngestError::io(path, e))?;
    parse_c3d(path, &bytes)
}

fn invalid(path: &Path, rule: impl Into<String>) -> IngestError {
    IngestError::invalid(path, Location::File, rule)
}

/// Reads a C3D file's bytes; `path` names it in errors.
pub fn parse_c3d(path: &Path, bytes: &[u8]) -> Result<Take, IngestError> {
    let promised = check_sections(path, bytes)?;
    let c3d = guarded(|| C3d::from_bytes(bytes).map_err(|e| describe(&e)))
        .ok_or_else(|| {
            invalid(
                path,
                "a malformed C3D file: its sections do not fit together",
            )
        })?
        .map_err(|e| invalid(path, format!("not a readable C3D file: {e}")))?;
    let points = &c3d.points;
    let unit_text: String = points.units.iter().collect::<String>().trim().to_string();
    let unit = LengthUnit::parse(&unit_text).ok_or_else(|| {
        invalid(
            path,
            format!("POINT:UNITS is `{unit_text}`; a take needs mm, cm or m"),
        )
    })?;
    let rate_hz = f64::from(points.frame_rate);
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(invalid(
            path,
            format!("the point rate {rate_hz} is not a positive number"),
        ));
    }
    let used = points.cols();
    if points.labels.len() < used {
        return Err(invalid(
            path,
            format!(
                "POINT:LABELS names {} points, the header says {used}",
                points.labels.len()
            ),
        ));
    }
    if points.rows() < promised {
        return Err(invalid(
            path,
            format!(
                "POINT:FRAMES or the data section gives {} frames, the header {promised}",
                points.rows()
            ),
        ));
    }
    let outputs = model_outputs(&c3d);
    let scale = unit.to_mm();
    let frames = points.rows();
    let mut markers = Vec::new();
    let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
    for (column, raw_label) in points.labels.iter().take(used).enumerate() {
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
        let position = (0..frames)
            .map(|f| {
                let p = &points.points[(f, column)];
                if p.residual < 0.0 {
                    [f64::NAN; 3]
                } else {
                    p.point.map(|v| f64::from(v) * scale)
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
    let first = i64::from(points.first_frame);
    Ok(Take {
        path: path.to_path_buf(),
        format: TakeFormat::C3d,
        rate_hz,
        declared_frames: None,
        declared_unit: unit,
        start_time: None,
        frames: (0..frames as i64).map(|i| first + i).collect(),
        times: (0..frames).map(|i| i as f64 / rate_hz).collect(),
        bones: vec![],
        rigid_bodies: vec![],
        markers,
        quality_columns: 0,
        subject_arms: subject_arms(&c3d),
    })
}

/// The parser's error in words, for the ones a damaged or unusual file meets.
fn describe(e: &c3dio::C3dParseError) -> String {
    use c3dio::C3dParseError::*;
    match e {
        FrameRateMismatch(header, parameter) => {
            format!("the header's point rate {header} Hz disagrees with POINT:RATE {parameter} Hz")
        }
        ScaleFactorMismatch(header, parameter) => {
            format!("the header's point scale {header} disagrees with POINT:SCALE {parameter}")
        }
        InvalidParameterData | InvalidParameterFormat(_) | InvalidNextParameter => {
            format!("the parameter section is malformed ({e:?})")
        }
        MissingGroup(g) | GroupNotFound(g) => format!("the parameter group {g} is missing"),
        MissingParameter(p) | RequiredParameterNotFound(p) => {
            format!("the parameter {p} is missing")
        }
        other => format!("{other:?}"),
    }
}

/// `Skeleton_001:RELB` → `RELB`: the subject prefix goes, as it may be a person's name.
fn marker_name(label: &str) -> String {
    let label = label.trim();
    label.rsplit(':').next().unwrap_or(label).trim().to_string()
}

/// The labels `POINT:ANGLES` … `POINT:SCALARS` list.
fn model_outputs(c3d: &C3d) -> Vec<String> {
    MODEL_OUTPUTS
        .iter()
        .filter_map(|group| c3d.parameters.get("POINT", group))
        .flat_map(|p| Vec::<String>::try_from(p).unwrap_or_default())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

/// The header's pointers and counts checked against the file's length before the parser
/// trusts them (it would otherwise allocate what a corrupt header claims, or quietly
/// keep the frames a truncated file still has): byte 1 is the C3D key 0x50, the parameter
/// section names a known processor, the data section holds every frame the header
/// promises, and `ANALOG:USED` channels fill the header's analog samples. Returns the
/// header's frame count.
fn check_sections(path: &Path, bytes: &[u8]) -> Result<usize, IngestError> {
    if bytes.len() < 512 || bytes[1] != 0x50 {
        return Err(invalid(
            path,
            "not a C3D file: the header's second byte must be 0x50",
        ));
    }
    let parameters = (usize::from(bytes[0]).max(1) - 1) * 512;
    let processor = bytes
        .get(parameters + 3)
        .and_then(|p| p.checked_sub(83))
        .filter(|p| (1..=3).contains(p))
        .ok_or_else(|| {
            invalid(
                path,
                "the parameter section names no processor (Intel, DEC or MIPS)",
            )
        })?;
    let big_endian = processor == 3;
    // The header is 512 bytes long, checked above.
    let word = |at: usize| usize::from(word_at(bytes, at, big_endian).unwrap_or(0));
    let (points, analog, first, last) = (word(2), word(4), word(6), word(8));
    if last < first {
        return Err(invalid(
            path,
            format!("the header's last frame {last} is before its first {first}"),
        ));
    }
    // The scale's sign says float (negative) or integer samples; its sign bit sits in
    // byte 15 (Intel), 13 (DEC, word-swapped) or 12 (MIPS).
    let sign_byte = [15, 13, 12][usize::from(processor) - 1];
    let sample = if bytes[sign_byte] & 0x80 != 0 { 4 } else { 2 };
    let frames = last - first + 1;
    let per_frame = (points * 4 + analog) * sample;
    let data = (word(16).max(1) - 1) * 512;
    let needed = data + frames * per_frame;
    if per_frame == 0 || needed > bytes.len() {
        return Err(invalid(
            path,
            format!(
                "the header promises {frames} frames of {points} points and {analog} analog samples \
                 ({needed} bytes from the data section on), the file has {} bytes: truncated or corrupt",
                bytes.len()
            ),
        ));
    }
    let (channels, per_channel) = (analog_channels(bytes, word(16), big_endian), word(18));
    if channels * per_channel != analog {
        return Err(invalid(
            path,
            format!(
                "ANALOG:USED gives {channels} channels of {per_channel} samples per point frame, \
                 the header {analog} analog samples per frame: they must agree"
            ),
        ));
    }
    Ok(frames)
}

/// The largest channel count among the parameter section's `ANALOG:USED` records (0 if
/// none), found by walking the records as c3dio does — from the file's second block, each
/// record pointing to the next — so that the analog table c3dio sizes from it (frames ×
/// samples per channel × channels) is checked against the header before it is allocated.
/// A walk that leaves the section stops; c3dio refuses such a section itself.
fn analog_channels(bytes: &[u8], data_block: usize, big_endian: bool) -> usize {
    let section = bytes
        .get(512..(data_block.max(1) - 1) * 512)
        .unwrap_or_default();
    let word = |at: usize| word_at(section, at, big_endian);
    let (mut analog_groups, mut used) = (Vec::new(), Vec::new());
    let mut at = 4;
    while let (Some(&length), Some(&id)) = (section.get(at), section.get(at + 1)) {
        let id = id as i8;
        let name_end = at + 2 + usize::from((length as i8).unsigned_abs());
        let (Some(name), Some(offset)) = (section.get(at + 2..name_end), word(name_end)) else {
            break;
        };
        if id == 0 {
            break;
        } else if id < 0 && name == b"ANALOG" {
            analog_groups.push(id.unsigned_abs());
        } else if id > 0 && name.eq_ignore_ascii_case(b"USED") {
            used.extend(single_integer(section, name_end + 2, word).map(|v| (id as u8, v)));
        }
        at = name_end + usize::from(offset);
    }
    used.iter()
        .filter(|(group, _)| analog_groups.contains(group))
        .map(|&(_, v)| usize::from(v))
        .max()
        .unwrap_or(0)
}

/// The 16-bit word at `at`, in the file's byte order.
fn word_at(bytes: &[u8], at: usize, big_endian: bool) -> Option<u16> {
    let pair = [*bytes.get(at)?, *bytes.get(at + 1)?];
    Some(if big_endian {
        u16::from_be_bytes(pair)
    } else {
        u16::from_le_bytes(pair)
    })
}

/// The value of a parameter record's data if it is one 16-bit integer (type 2, one element).
fn single_integer(section: &[u8], at: usize, word: impl Fn(usize) -> Option<u16>) -> Option<u16> {
    let (kind, rank) = (*section.get(at)? as i8, usize::from(*section.get(at + 1)?));
    let one_element = section.get(at + 2..at + 2 + rank)?.iter().all(|&d| d == 1);
    (kind == 2 && one_element).then(|| word(at + 2 + rank))?
}

/// Runs the parser with its panics caught (a bug of a malformed file's making must be an
/// error, not a crash) and unreported: the panic hook stays quiet on this thread meanwhile.
fn guarded<T>(parse: impl FnOnce() -> T) -> Option<T> {
    use std::cell::Cell;
    use std::panic::{catch_unwind, AssertUnwindSafe};
    thread_local!(static QUIET: Cell<bool> = const { Cell::new(false) });
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                previous(info);
            }
        }));
    });
    QUIET.with(|q| q.set(true));
    let result = catch_unwind(AssertUnwindSafe(parse)).ok();
    QUIET.with(|q| q.set(false));
    result
}

/// Vicon's subject measurements in the PROCESSING group (RShoulderOffset, RElbowWidth,
/// RWristWidth, and the L… twins), mm: the arm measures of marker kinematics (SPEC §3b).
fn subject_arms(c3d: &C3d) -> SubjectArms {
    let value = |name: String| {
        let p = c3d
            .parameters
            .get("PROCESSING", &name.to_ascii_uppercase())?;
        f32::try_from(p)
            .map(f64::from)
            .ok()
            .or_else(|| i16::try_from(p).ok().map(f64::from))
    };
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
    use super::analog_channels;

    /// A parameter record as C3D lays it out: name length, id (negative for a group),
    /// name, offset to the next record, then a parameter's type, dimensions and data.
    fn record(id: i8, name: &str, body: &[u8]) -> Vec<u8> {
        let mut r = vec![name.len() as u8, id as u8];
        r.extend(name.bytes());
        r.extend((body.len() as u16 + 3).to_le_bytes());
        r.extend(body);
        r.push(0); // no description
        r
    }

    /// An integer parameter of the given dimensions, every element `value`.
    fn integers(group: i8, name: &str, dimensions: &[u8], value: i16) -> Vec<u8> {
        let elements: usize = dimensions.iter().map(|&d| usize::from(d)).product();
        let mut body = vec![2, dimensions.len() as u8];
        body.extend(dimensions);
        body.extend(value.to_le_bytes().repeat(elements));
        record(group, name, &body)
    }

    /// A header block, then a parameter section holding `records`, Intel order.
    fn file(records: &[Vec<u8>]) -> (Vec<u8>, usize) {
        let mut bytes = vec![0u8; 512];
        bytes.extend([1, 0x50, 1, 84]);
        bytes.extend(records.concat());
        bytes.resize(bytes.len().div_ceil(512) * 512, 0);
        let data_block = bytes.len() / 512 + 1;
        (bytes, data_block)
    }

    #[test]
    fn analog_channels_are_the_analog_groups_used_count_and_nothing_else() {
        let (bytes, data) = file(&[
            record(-1, "POINT", &[]),
            record(-2, "ANALOG", &[]),
            integers(1, "USED", &[], 36),
            integers(2, "USED", &[], 16),
        ]);
        assert_eq!(analog_channels(&bytes, data, false), 16);
        let (no_analog, data) = file(&[record(-1, "POINT", &[]), integers(1, "USED", &[], 36)]);
        assert_eq!(analog_channels(&no_analog, data, false), 0);
    }

    #[test]
    fn a_fuzzed_input_with_a_used_array_of_nine_255_dimensions_is_no_channel_count() {
        // The product of its dimensions overflows 64 bits; c3dio refuses a USED that is
        // not one integer, so it sizes nothing by it.
        let (bytes, data) = file(&[
            record(-2, "ANALOG", &[]),
            integers(2, "USED", &[1, 1], 8),
            record(2, "USED", &[[2, 9].as_slice(), &[255; 9]].concat()),
        ]);
        assert_eq!(analog_channels(&bytes, data, false), 8);
    }
}
