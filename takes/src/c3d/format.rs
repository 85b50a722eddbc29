//! The C3D file format itself (c3d.org, "The C3D File Format User Guide"): the processor's
//! byte order and float encoding, the 512-byte header, the parameter section's records,
//! and the 3D point samples of the data section. Nothing here knows about takes.
//!
//! Where the header and a parameter disagree, the parameter wins: the header is the
//! format's redundant summary, kept for old software, and writers are known to leave it
//! stale (a Kyowa Dengyo file's header counts 11 points where `POINT:USED` and its data
//! hold 12). Each such disagreement is reported to the caller as a warning.

use std::collections::BTreeMap;

/// The processor that wrote the file: its integers' byte order and its float encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Processor {
    /// Little-endian, IEEE floats (type 84).
    Intel,
    /// Little-endian integers, VAX F-floats (type 85).
    Dec,
    /// Big-endian, IEEE floats (type 86; SGI/MIPS, old Macs).
    Mips,
}

impl Processor {
    /// From the parameter section's fourth byte, 83 + type.
    fn from_byte(b: u8) -> Option<Processor> {
        match b {
            84 => Some(Processor::Intel),
            85 => Some(Processor::Dec),
            86 => Some(Processor::Mips),
            _ => None,
        }
    }

    fn i16(self, b: [u8; 2]) -> i16 {
        match self {
            Processor::Mips => i16::from_be_bytes(b),
            _ => i16::from_le_bytes(b),
        }
    }

    fn u16(self, b: [u8; 2]) -> u16 {
        self.i16(b) as u16
    }

    /// A DEC F-float is an IEEE single with its 16-bit halves swapped and an exponent
    /// bias two higher: swap, then divide by 4 (exact).
    fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            Processor::Dec => f32::from_le_bytes([b[2], b[3], b[0], b[1]]) / 4.0,
        }
    }
}

/// A view of the file's bytes that reads numbers in its processor's format; `None` past
/// the end.
#[derive(Clone, Copy)]
pub struct Bytes<'a> {
    pub bytes: &'a [u8],
    pub processor: Processor,
}

impl<'a> Bytes<'a> {
    fn array<const N: usize>(&self, at: usize) -> Option<[u8; N]> {
        self.bytes.get(at..at.checked_add(N)?)?.try_into().ok()
    }
    pub fn i8(&self, at: usize) -> Option<i8> {
        self.bytes.get(at).map(|&b| b as i8)
    }
    pub fn u8(&self, at: usize) -> Option<u8> {
        self.bytes.get(at).copied()
    }
    pub fn i16(&self, at: usize) -> Option<i16> {
        Some(self.processor.i16(self.array(at)?))
    }
    pub fn u16(&self, at: usize) -> Option<u16> {
        Some(self.processor.u16(self.array(at)?))
    }
    pub fn f32(&self, at: usize) -> Option<f32> {
        Some(self.processor.f32(self.array(at)?))
    }
}

/// The header block's fields a reader uses (words numbered from 1 as in the C3D guide).
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// Word 2: 3D points per frame.
    pub points: u16,
    /// Word 3: analog samples per 3D frame, all channels together.
    pub analog_per_frame: u16,
    /// Words 4 and 5: the first and last frame numbers.
    pub first_frame: u16,
    pub last_frame: u16,
    /// Words 7–8: the point scale; negative for float samples.
    pub scale: f32,
    /// Word 9: the 512-byte block the data section starts at (1-based).
    pub data_block: u16,
    /// Word 10: analog samples per channel per 3D frame.
    pub analog_per_channel: u16,
    /// Words 11–12: the 3D frame rate, Hz.
    pub rate: f32,
}

/// Why a file is not a C3D file a reader can use.
pub type FormatError = String;

/// The processor and the parameter section's bounds, from the header's first byte and
/// the section's own 4-byte preamble.
pub fn open(bytes: &[u8]) -> Result<(Bytes<'_>, Header, std::ops::Range<usize>), FormatError> {
    if bytes.len() < 512 || bytes[1] != 0x50 {
        return Err("not a C3D file: the header's second byte must be 0x50".into());
    }
    let start = (usize::from(bytes[0]).max(1) - 1) * 512;
    let processor = bytes
        .get(start + 3)
        .and_then(|&b| Processor::from_byte(b))
        .ok_or("the parameter section names no processor (its 4th byte must be 84 Intel, 85 DEC or 86 MIPS)")?;
    let file = Bytes { bytes, processor };
    let word = |n: usize| file.u16((n - 1) * 2).unwrap_or(0);
    let float = |n: usize| file.f32((n - 1) * 2).unwrap_or(0.0);
    let header = Header {
        points: word(2),
        analog_per_frame: word(3),
        first_frame: word(4),
        last_frame: word(5),
        scale: float(7),
        data_block: word(9),
        analog_per_channel: word(10),
        rate: float(11),
    };
    // The section runs for the blocks its preamble counts, up to the data section where
    // that comes after it (writers are known to miscount the blocks).
    let counted = start + 4 + usize::from(bytes[start + 2]).max(1) * 512 - 4;
    let data = (usize::from(header.data_block).max(1) - 1) * 512;
    let end = if data > start { data } else { counted }.min(bytes.len());
    Ok((file, header, start + 4..end.max(start + 4)))
}

/// A parameter's data, typed as its record declares.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Chars(Vec<u8>),
    Bytes(Vec<u8>),
    Integers(Vec<i16>),
    Floats(Vec<f32>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Dimensions, first varying fastest (a string array is `[length, count]`).
    pub dimensions: Vec<usize>,
    pub value: Value,
}

impl Parameter {
    /// The first element as a number, whatever its type (an integer read signed).
    pub fn number(&self) -> Option<f64> {
        match &self.value {
            Value::Integers(v) => v.first().map(|&i| f64::from(i)),
            Value::Floats(v) => v.first().map(|&f| f64::from(f)),
            Value::Bytes(v) => v.first().map(|&b| f64::from(b as i8)),
            Value::Chars(_) => None,
        }
    }

    /// The first element as a count: integers are read unsigned, as the guide has counts
    /// above 32 767 stored in 16 bits; a float is taken if it is a whole number ≥ 0.
    pub fn count(&self) -> Option<usize> {
        match &self.value {
            Value::Integers(v) => v.first().map(|&i| usize::from(i as u16)),
            Value::Floats(v) => v
                .first()
                .filter(|f| f.is_finite() && **f >= 0.0 && f.fract() == 0.0)
                .map(|&f| f as usize),
            Value::Bytes(v) => v.first().map(|&b| usize::from(b)),
            Value::Chars(_) => None,
        }
    }

    /// A character parameter as strings: one per column of its first dimension, with the
    /// padding writers leave (spaces, NULs) trimmed from the end.
    pub fn strings(&self) -> Vec<String> {
        let Value::Chars(chars) = &self.value else {
            return vec![];
        };
        let width = self
            .dimensions
            .first()
            .copied()
            .unwrap_or(chars.len())
            .max(1);
        chars
            .chunks(width)
            .map(|c| {
                String::from_utf8_lossy(c)
                    .trim_end_matches([' ', '\0'])
                    .trim_start()
                    .to_string()
            })
            .collect()
    }
}

/// Every parameter of the file, by (GROUP, NAME) in upper case.
#[derive(Debug, Default)]
pub struct Parameters {
    by_name: BTreeMap<(String, String), Parameter>,
    /// Names repeated within a group: the first is kept, as ezc3d keeps it.
    pub repeated: Vec<String>,
}

impl Parameters {
    pub fn get(&self, group: &str, name: &str) -> Option<&Parameter> {
        self.by_name.get(&(group.to_string(), name.to_string()))
    }
}

/// Walks the parameter section's records: each one a signed name length (negative when
/// locked), a signed id (negative for a group, else the parameter's group), the name, a
/// signed 16-bit offset from itself to the next record (0 on the last), then for a
/// parameter its type (-1 char, 1 byte, 2 integer, 4 float), dimensions and data. A record
/// that points backwards or runs past the section is a malformed section; a zero name
/// length or id ends the walk.
pub fn parameters(
    file: Bytes<'_>,
    section: std::ops::Range<usize>,
) -> Result<Parameters, FormatError> {
    let mut groups: BTreeMap<u8, String> = BTreeMap::new();
    let mut records: Vec<(u8, String, Parameter)> = Vec::new();
    let mut at = section.start;
    let malformed = |at: usize, why: &str| {
        format!("the parameter section is malformed: the record at byte {at} {why}")
    };
    while at + 2 <= section.end {
        let (length, id) = (file.i8(at).unwrap_or(0), file.i8(at + 1).unwrap_or(0));
        if length == 0 || id == 0 {
            break;
        }
        let name_end = at + 2 + usize::from(length.unsigned_abs());
        let name = file
            .bytes
            .get(at + 2..name_end)
            .filter(|_| name_end + 2 <= section.end)
            .ok_or_else(|| malformed(at, "runs past the section"))?;
        let name = String::from_utf8_lossy(name).trim().to_ascii_uppercase();
        let offset = file.i16(name_end).unwrap_or(0);
        if offset < 0 {
            return Err(malformed(
                at,
                &format!("points backwards (offset {offset})"),
            ));
        }
        let body = name_end + 2;
        let next = name_end + usize::from(offset as u16);
        if id < 0 {
            groups.entry(id.unsigned_abs()).or_insert(name);
        } else {
            let parameter = parameter(file, body, section.end).ok_or_else(|| {
                malformed(at, &format!("({name}) holds more data than the section"))
            })?;
            records.push((id as u8, name, parameter));
        }
        if offset == 0 {
            break;
        }
        at = next;
    }
    let mut out = Parameters::default();
    for (group, name, parameter) in records {
        let group = groups
            .get(&group)
            .cloned()
            .unwrap_or_else(|| format!("#{group}"));
        match out.by_name.entry((group, name)) {
            std::collections::btree_map::Entry::Occupied(first) => {
                let (group, name) = first.key();
                out.repeated.push(format!("{group}:{name}"));
            }
            std::collections::btree_map::Entry::Vacant(slot) => {
                slot.insert(parameter);
            }
        }
    }
    Ok(out)
}

/// A parameter's type, dimensions and data from `at`, all within `end`.
fn parameter(file: Bytes<'_>, at: usize, end: usize) -> Option<Parameter> {
    let kind = file.i8(at)?;
    let rank = usize::from(file.u8(at + 1)?);
    let dimensions: Vec<usize> = file
        .bytes
        .get(at + 2..at + 2 + rank)?
        .iter()
        .map(|&d| usize::from(d))
        .collect();
    let elements = dimensions
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))?;
    let width = usize::from(kind.unsigned_abs());
    let data = at + 2 + rank;
    let data_end = data.checked_add(elements.checked_mul(width)?)?;
    if data_end > end {
        return None;
    }
    let raw = &file.bytes[data..data_end];
    let value = match kind {
        -1 => Value::Chars(raw.to_vec()),
        1 => Value::Bytes(raw.to_vec()),
        2 => Value::Integers(
            raw.chunks_exact(2)
                .map(|c| file.processor.i16([c[0], c[1]]))
                .collect(),
        ),
        4 => Value::Floats(
            raw.chunks_exact(4)
                .map(|c| file.processor.f32([c[0], c[1], c[2], c[3]]))
                .collect(),
        ),
        _ => return None,
    };
    Some(Parameter { dimensions, value })
}

/// One 3D point sample: its coordinates in the file's units and whether the file marks it
/// valid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub xyz: [f64; 3],
    /// The camera/residual word: its high byte the cameras that saw the point, its low
    /// byte the residual (unsigned, times |scale|); the whole word negative (−1) marks the
    /// sample invalid.
    pub word: i32,
}

impl Sample {
    /// Valid when the word is not negative and the coordinates are numbers (a float file
    /// may hold NaN where a writer meant "no sample").
    pub fn is_valid(&self) -> bool {
        self.word >= 0 && self.xyz.iter().all(|v| v.is_finite())
    }
}

/// How the data section's samples are laid out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    pub start: usize,
    pub frames: usize,
    pub points: usize,
    /// Analog samples per frame, all channels together, stored after each frame's points.
    pub analog_per_frame: usize,
    /// Negative: float samples; positive: integers times the scale.
    pub scale: f64,
}

impl Layout {
    pub fn sample_bytes(&self) -> usize {
        if self.scale < 0.0 {
            4
        } else {
            2
        }
    }

    pub fn frame_bytes(&self) -> usize {
        (self.points * 4 + self.analog_per_frame) * self.sample_bytes()
    }

    /// The byte after the last frame, if it does not overflow.
    pub fn end(&self) -> Option<usize> {
        self.frames
            .checked_mul(self.frame_bytes())?
            .checked_add(self.start)
    }

    /// The sample of `point` in `frame`; the caller has checked `end()` against the file.
    pub fn sample(&self, file: Bytes<'_>, frame: usize, point: usize) -> Sample {
        let at = self.start + frame * self.frame_bytes() + point * 4 * self.sample_bytes();
        if self.scale < 0.0 {
            let v = |i: usize| f64::from(file.f32(at + 4 * i).unwrap_or(f32::NAN));
            // The word is stored as a float holding its integer value. Only a negative
            // one is invalid: an EVaRT writer's 1.7e38 is no 32-bit integer, but it is
            // not negative (the `c3d` package's int32 cast wraps it to "invalid").
            let w = v(3);
            Sample {
                xyz: [v(0), v(1), v(2)],
                word: if w >= 0.0 {
                    w.min(f64::from(i32::MAX)) as i32
                } else {
                    -1
                },
            }
        } else {
            let v = |i: usize| file.i16(at + 2 * i).unwrap_or(-1);
            let scale = self.scale.abs();
            Sample {
                xyz: [0, 1, 2].map(|i| f64::from(v(i)) * scale),
                word: i32::from(v(3)),
            }
        }
    }
}
