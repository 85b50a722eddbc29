//! Motive CSV exports, format versions 1.21–1.25 (SPEC §3). The file is read row by row;
//! columns are keyed by (Type, Name, component, axis) because names collide across types.
//!
//! Tolerated as Motive writes them: CRLF or LF, quoted ids, empty cells (occlusion),
//! trailing blank cells, a UTF-8 BOM, localised start times, the 1.21 layout without row
//! labels, the 1.25 Parent row, quality columns (Mean Marker Error, Error Per Marker,
//! Marker Quality), and a `Total Exported Frames` that disagrees with the rows (rows are
//! counted). Refused with a reason: other rotation types than Quaternion, Local coordinate
//! space, unknown length units, a malformed header, and any cell that is not a finite
//! number where one is expected.

use super::lines::{DelimitedLines, LineError};
use super::number::parse_cell;
use super::{LengthUnit, MarkerKind, MarkerTrack, RigidTrack, Take, TakeFormat};
use crate::{IngestError, Location};
use std::path::Path;

const SUPPORTED: [&str; 5] = ["1.21", "1.22", "1.23", "1.24", "1.25"];
const QUALITY_COMPONENTS: [&str; 3] = ["Mean Marker Error", "Error Per Marker", "Marker Quality"];

/// The header rows between the settings row and the axis row, by role.
struct Header {
    /// Line of the Type row, where column errors are reported.
    type_line: u64,
    types: Vec<String>,
    names: Vec<String>,
    parents: Option<Vec<String>>,
    components: Vec<String>,
    axes: Vec<String>,
}

/// What a run of columns holds.
enum ChannelKind {
    Rotation,
    Position,
    Quality,
}

struct Channel {
    kind: ChannelKind,
    /// First column (0-based) of the run.
    first: usize,
    target: Target,
}

enum Target {
    Bone(usize),
    RigidBody(usize),
    Marker(usize),
    Ignored,
}

pub fn read_motive_csv(path: &Path) -> Result<Take, IngestError> {
    let file = std::fs::File::open(path).map_err(|e| IngestError::io(path, e))?;
    let mut lines = DelimitedLines::new(std::io::BufReader::with_capacity(1 << 20, file), b',');
    let advance = |lines: &mut DelimitedLines<_>| lines.advance().map_err(|e| line_error(path, e));

    if !advance(&mut lines)? {
        return Err(IngestError::invalid(
            path,
            Location::File,
            "the file is empty",
        ));
    }
    let settings = Settings::parse(path, &lines.fields())?;
    let mut header_rows: Vec<(u64, Vec<String>)> = Vec::new();
    loop {
        if !advance(&mut lines)? {
            return Err(IngestError::invalid(
                path,
                Location::File,
                "the header never reaches the `Frame,Time` axis row: no frame data (truncated, or header only)",
            ));
        }
        if lines.is_blank() && header_rows.is_empty() {
            continue; // row 2
        }
        let cells = lines.fields();
        let is_axis_row = cells.first().map(String::as_str) == Some("Frame");
        header_rows.push((lines.line(), cells));
        if is_axis_row {
            break;
        }
        if header_rows.len() > 6 {
            return Err(IngestError::invalid(
                path,
                Location::Row(lines.line()),
                "no `Frame,Time` axis row within the first 8 rows",
            ));
        }
    }
    let header = Header::from_rows(path, header_rows)?;
    let mut take = Take {
        path: path.to_path_buf(),
        format: TakeFormat::MotiveCsv {
            version: settings.version.clone(),
        },
        rate_hz: settings.rate_hz,
        declared_frames: settings.declared_frames,
        declared_unit: settings.unit,
        start_time: settings.start_time.clone(),
        frames: Vec::new(),
        times: Vec::new(),
        bones: Vec::new(),
        rigid_bodies: Vec::new(),
        markers: Vec::new(),
        quality_columns: 0,
    };
    let channels = header.channels(path, &mut take)?;
    let width = header.axes.len();
    let scale = settings.unit.to_mm();

    while advance(&mut lines)? {
        if lines.is_blank() {
            continue;
        }
        let line = lines.line();
        check_width(path, &lines, width)?;
        let cell_error = |j: usize, rule: String| {
            IngestError::invalid(
                path,
                Location::Cell {
                    row: line,
                    column: header.describe(j),
                },
                rule,
            )
        };
        let frame = lines.get(0).parse::<i64>().map_err(|_| {
            cell_error(
                0,
                format!(
                    "`{}` is not a frame number (an integer)",
                    clip(lines.get(0))
                ),
            )
        })?;
        let time = parse_cell(lines.get(1))
            .and_then(|t| t.ok_or_else(|| "the time is empty".to_string()))
            .map_err(|rule| cell_error(1, rule))?;
        take.frames.push(frame);
        take.times.push(time);
        for ch in &channels {
            let n = match ch.kind {
                ChannelKind::Rotation => 4,
                ChannelKind::Position => 3,
                ChannelKind::Quality => 1,
            };
            let mut values = [f64::NAN; 4];
            let mut present = 0;
            for (k, v) in values.iter_mut().enumerate().take(n) {
                let j = ch.first + k;
                if let Some(x) = parse_cell(lines.get(j)).map_err(|rule| cell_error(j, rule))? {
                    *v = x;
                    present += 1;
                }
            }
            if present != 0 && present != n {
                return Err(cell_error(
                    ch.first,
                    format!(
                        "{present} of the {n} cells of this value are filled; all or none must be"
                    ),
                ));
            }
            if present == 0 {
                values = [f64::NAN; 4];
            }
            let point = [values[0] * scale, values[1] * scale, values[2] * scale];
            match (&ch.kind, &ch.target) {
                (ChannelKind::Rotation, Target::Bone(i)) => take.bones[*i].rotation.push(values),
                (ChannelKind::Rotation, Target::RigidBody(i)) => {
                    take.rigid_bodies[*i].rotation.push(values)
                }
                (ChannelKind::Position, Target::Bone(i)) => take.bones[*i].position.push(point),
                (ChannelKind::Position, Target::RigidBody(i)) => {
                    take.rigid_bodies[*i].position.push(point)
                }
                (ChannelKind::Position, Target::Marker(i)) => take.markers[*i].position.push(point),
                _ => {}
            }
        }
    }
    if take.frames.is_empty() {
        return Err(IngestError::invalid(
            path,
            Location::File,
            "the header is complete but there are no frame rows",
        ));
    }
    fill_missing_channels(&mut take);
    Ok(take)
}

/// A bone or rigid body exported without rotation (or position) columns still gets one
/// NaN per frame, so every track has one value per frame.
fn fill_missing_channels(take: &mut Take) {
    let n = take.frames.len();
    for t in take.bones.iter_mut().chain(take.rigid_bodies.iter_mut()) {
        t.rotation.resize(n, [f64::NAN; 4]);
        t.position.resize(n, [f64::NAN; 3]);
    }
}

fn check_width<R: std::io::BufRead>(
    path: &Path,
    lines: &DelimitedLines<R>,
    width: usize,
) -> Result<(), IngestError> {
    let line = lines.line();
    if lines.len() < width {
        return Err(IngestError::invalid(
            path,
            Location::Row(line),
            format!(
                "the row has {} cells but the header has {width} (truncated row?)",
                lines.len()
            ),
        ));
    }
    if let Some(j) = (width..lines.len()).find(|&j| !lines.get(j).is_empty()) {
        return Err(IngestError::invalid(
            path,
            Location::Row(line),
            format!(
                "cell {} holds `{}` beyond the {width} columns of the header",
                j + 1,
                clip(lines.get(j))
            ),
        ));
    }
    Ok(())
}

fn clip(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

pub(crate) fn line_error(path: &Path, e: LineError) -> IngestError {
    match e {
        LineError::Io(io) => IngestError::io(path, io),
        LineError::NotUtf8 { line } => {
            IngestError::invalid(path, Location::Row(line), "not UTF-8 text")
        }
    }
}

/// The first row: `key,value,…` pairs.
struct Settings {
    version: String,
    rate_hz: f64,
    declared_frames: Option<u64>,
    unit: LengthUnit,
    start_time: Option<String>,
}

impl Settings {
    fn parse(path: &Path, cells: &[String]) -> Result<Settings, IngestError> {
        let cells: Vec<&str> = cells.iter().map(String::as_str).collect();
        let at = |key: &str| -> Option<(usize, &str)> {
            cells
                .iter()
                .position(|c| *c == key)
                .map(|i| (i, cells.get(i + 1).copied().unwrap_or("")))
        };
        let bad = |i: usize, rule: String| {
            IngestError::invalid(
                path,
                Location::Cell {
                    row: 1,
                    column: format!("#{}", i + 2),
                },
                rule,
            )
        };
        if cells.first() != Some(&"Format Version") {
            return Err(IngestError::invalid(
                path,
                Location::Cell {
                    row: 1,
                    column: "#1".into(),
                },
                format!(
                    "not a Motive CSV export: the first cell is `{}`, not `Format Version`",
                    clip(cells.first().unwrap_or(&""))
                ),
            ));
        }
        let version = cells.get(1).copied().unwrap_or("").to_string();
        if !SUPPORTED.contains(&version.as_str()) {
            return Err(bad(
                0,
                format!(
                    "Format Version `{}` is not supported (1.21–1.25)",
                    clip(&version)
                ),
            ));
        }
        let (rate_at, rate) = at("Export Frame Rate")
            .or_else(|| at("Capture Frame Rate"))
            .ok_or_else(|| {
                bad(
                    0,
                    "no `Export Frame Rate` or `Capture Frame Rate` setting".into(),
                )
            })?;
        let rate_hz: f64 = rate
            .parse()
            .ok()
            .filter(|r: &f64| r.is_finite() && *r > 0.0)
            .ok_or_else(|| {
                bad(
                    rate_at,
                    format!("frame rate `{}` is not a positive number", clip(rate)),
                )
            })?;
        let declared_frames = at("Total Exported Frames").and_then(|(_, v)| v.parse().ok());
        if let Some((i, rotation)) = at("Rotation Type") {
            if rotation != "Quaternion" {
                return Err(bad(
                    i,
                    format!("Rotation Type `{}` is not supported: re-export from Motive with Rotation Type Quaternion", clip(rotation)),
                ));
            }
        }
        if let Some((i, space)) = at("Coordinate Space") {
            if space != "Global" {
                return Err(bad(
                    i,
                    format!(
                        "Coordinate Space `{}` is not supported: bones would be relative to their parents; re-export in Global space",
                        clip(space)
                    ),
                ));
            }
        }
        let (unit_at, unit) =
            at("Length Units").ok_or_else(|| bad(0, "no `Length Units` setting".into()))?;
        let unit = LengthUnit::parse(unit).ok_or_else(|| {
            bad(
                unit_at,
                format!(
                    "Length Units `{}` is not one of Meters, Centimeters, Millimeters",
                    clip(unit)
                ),
            )
        })?;
        Ok(Settings {
            version,
            rate_hz,
            declared_frames,
            unit,
            start_time: at("Capture Start Time").map(|(_, v)| v.to_string()),
        })
    }
}

impl Header {
    /// Header rows are Type, Name, ID, optionally Parent (1.25), then the component row
    /// (Rotation/Position), then the axis row. Motive labels them in column 2 from 1.22 on;
    /// 1.21 leaves the labels empty, so rows are also recognised by position.
    fn from_rows(path: &Path, rows: Vec<(u64, Vec<String>)>) -> Result<Header, IngestError> {
        let (axis_line, axes) = rows.last().cloned().unwrap_or_default();
        let rest = &rows[..rows.len() - 1];
        let roles: &[&str] = match rest.len() {
            4 => &["Type", "Name", "ID", ""],
            5 => &["Type", "Name", "ID", "Parent", ""],
            n => {
                return Err(IngestError::invalid(
                    path,
                    Location::Row(axis_line),
                    format!("expected 4 or 5 header rows (Type, Name, ID, [Parent,] Rotation/Position) before the axis row, found {n}"),
                ))
            }
        };
        for ((line, cells), role) in rest.iter().zip(roles) {
            let label = cells.get(1).map(String::as_str).unwrap_or("");
            if !label.is_empty() && label != *role {
                return Err(IngestError::invalid(
                    path,
                    Location::Cell {
                        row: *line,
                        column: "#2".into(),
                    },
                    format!(
                        "expected the `{role}` header row here, found `{}`",
                        clip(label)
                    ),
                ));
            }
            if cells.len() > axes.len() && cells[axes.len()..].iter().any(|c| !c.is_empty()) {
                return Err(IngestError::invalid(
                    path,
                    Location::Row(*line),
                    format!(
                        "this header row is wider than the axis row ({} columns)",
                        axes.len()
                    ),
                ));
            }
        }
        if axes.get(1).is_none_or(|t| !t.starts_with("Time")) {
            return Err(IngestError::invalid(
                path,
                Location::Cell {
                    row: axis_line,
                    column: "#2".into(),
                },
                "the axis row must start `Frame,Time`",
            ));
        }
        let row = |k: usize| {
            let mut cells = rest[k].1.clone();
            cells.resize(axes.len(), String::new());
            cells
        };
        Ok(Header {
            type_line: rest[0].0,
            types: row(0),
            names: row(1),
            parents: (rest.len() == 5).then(|| row(3)),
            components: row(rest.len() - 1),
            axes,
        })
    }

    fn describe(&self, j: usize) -> String {
        match j {
            0 => "#1 Frame".into(),
            1 => "#2 Time".into(),
            _ => format!(
                "#{} {} {} {} {}",
                j + 1,
                self.types[j],
                self.names[j],
                self.components[j],
                self.axes[j]
            ),
        }
    }

    /// Groups the columns into channels and creates the take's tracks.
    fn channels(&self, path: &Path, take: &mut Take) -> Result<Vec<Channel>, IngestError> {
        let mut channels = Vec::new();
        let mut seen: Vec<(String, String, String)> = Vec::new();
        let mut j = 2;
        while j < self.axes.len() {
            let key = (
                self.types[j].clone(),
                self.names[j].clone(),
                self.components[j].clone(),
            );
            let run = (j..self.axes.len())
                .take_while(|&k| {
                    (&self.types[k], &self.names[k], &self.components[k])
                        == (&key.0, &key.1, &key.2)
                })
                .count();
            let bad = |rule: String| {
                IngestError::invalid(
                    path,
                    Location::Cell {
                        row: self.type_line,
                        column: self.describe(j),
                    },
                    rule,
                )
            };
            if key.0.is_empty() && key.1.is_empty() && self.axes[j].is_empty() {
                j += 1; // a trailing blank column
                continue;
            }
            if seen.contains(&key) {
                return Err(bad(format!(
                    "{} `{}` {} appears twice",
                    key.0, key.1, key.2
                )));
            }
            seen.push(key.clone());
            let axes: Vec<&str> = self.axes[j..j + run].iter().map(String::as_str).collect();
            let (kind, width) = match key.2.as_str() {
                "Rotation" if axes.starts_with(&["X", "Y", "Z", "W"]) => (ChannelKind::Rotation, 4),
                "Rotation" => {
                    return Err(bad(format!(
                        "rotation columns {axes:?} are not a quaternion X,Y,Z,W; re-export with Rotation Type Quaternion"
                    )))
                }
                "Position" if axes.starts_with(&["X", "Y", "Z"]) => (ChannelKind::Position, 3),
                "Position" => return Err(bad(format!("position columns {axes:?} are not X,Y,Z"))),
                c if QUALITY_COMPONENTS.contains(&c) => (ChannelKind::Quality, 1),
                c => return Err(bad(format!("unknown column kind `{}`", clip(c)))),
            };
            let parent = self
                .parents
                .as_ref()
                .map(|p| p[j].clone())
                .filter(|p| !p.is_empty());
            let target = self.target(path, j, &key, &kind, parent, take)?;
            if matches!(kind, ChannelKind::Quality) {
                take.quality_columns += 1;
            }
            channels.push(Channel {
                kind,
                first: j,
                target,
            });
            // Quality and other single columns stand alone even when names repeat.
            j += width.min(run).max(1);
        }
        Ok(channels)
    }

    fn target(
        &self,
        path: &Path,
        j: usize,
        (ty, name, _): &(String, String, String),
        kind: &ChannelKind,
        parent: Option<String>,
        take: &mut Take,
    ) -> Result<Target, IngestError> {
        if matches!(kind, ChannelKind::Quality) {
            return Ok(Target::Ignored);
        }
        let (asset, label) = match name.split_once(':') {
            Some((a, l)) => (Some(a.to_string()), l.to_string()),
            None => (None, name.clone()),
        };
        let rigid = |tracks: &mut Vec<RigidTrack>| {
            let asset = asset.clone().unwrap_or_else(|| name.clone());
            let bone_name = label.clone();
            let i = tracks
                .iter()
                .position(|t| t.asset == asset && t.name == bone_name)
                .unwrap_or_else(|| {
                    tracks.push(RigidTrack {
                        asset,
                        name: bone_name,
                        parent: parent.clone(),
                        rotation: Vec::new(),
                        position: Vec::new(),
                    });
                    tracks.len() - 1
                });
            i
        };
        let marker_kind = match ty.as_str() {
            "Bone" => return Ok(Target::Bone(rigid(&mut take.bones))),
            "Rigid Body" => return Ok(Target::RigidBody(rigid(&mut take.rigid_bodies))),
            "Bone Marker" => MarkerKind::BoneMarker,
            "Rigid Body Marker" => MarkerKind::RigidBodyMarker,
            "Marker" if name.starts_with("Unlabeled") => MarkerKind::Unlabeled,
            "Marker" => MarkerKind::Labeled,
            other => {
                return Err(IngestError::invalid(
                    path,
                    Location::Cell {
                        row: self.type_line,
                        column: self.describe(j),
                    },
                    format!("unknown column type `{}`", clip(other)),
                ))
            }
        };
        if !matches!(kind, ChannelKind::Position) {
            return Err(IngestError::invalid(
                path,
                Location::Cell {
                    row: self.type_line,
                    column: self.describe(j),
                },
                "a marker column must be a position",
            ));
        }
        let (asset, label) = if marker_kind == MarkerKind::Unlabeled {
            (None, name.clone())
        } else {
            (asset, label)
        };
        take.markers.push(MarkerTrack {
            asset,
            label,
            kind: marker_kind,
            position: Vec::new(),
        });
        Ok(Target::Marker(take.markers.len() - 1))
    }
}
