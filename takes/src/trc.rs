//! TRC files (the OpenSim marker format Motive exports): tab-separated, a three-line
//! preamble (`PathFileType`, setting names, setting values), a marker-name row, an axis
//! row (`X1 Y1 Z1 …`), then one row per frame. Empty cells are occluded markers.

use super::lines::DelimitedLines;
use super::number::{parse_cell, parse_xyz};
use super::{LengthUnit, MarkerKind, MarkerTrack, Take, TakeFormat};
use crate::{FileError, Location};
use std::path::Path;

pub fn read_trc(path: &Path) -> Result<Take, FileError> {
    let file = std::fs::File::open(path).map_err(|e| FileError::io(path, e))?;
    let mut lines = DelimitedLines::new(std::io::BufReader::with_capacity(1 << 20, file), b'\t');
    // The preamble's lines, each with its physical line number; the end of the file is
    // an error here, since a TRC needs all five.
    let mut next = |what: &str| -> Result<(u64, String), FileError> {
        if lines.advance().map_err(|e| e.at(path))? {
            Ok((lines.line(), lines.fields().join("\t")))
        } else {
            Err(FileError::invalid(
                path,
                Location::Line(lines.line() + 1),
                format!("the file ends before its {what}"),
            ))
        }
    };
    let (_, first) = next("PathFileType line")?;
    if !first.starts_with("PathFileType") {
        return Err(FileError::invalid(
            path,
            Location::Line(1),
            "not a TRC file: the first line must start `PathFileType`",
        ));
    }
    let (_, keys) = next("settings names")?;
    let (values_line, values) = next("settings values")?;
    let settings: Vec<(&str, &str)> = keys
        .split('\t')
        .map(str::trim)
        .zip(values.split('\t').map(str::trim))
        .collect();
    let setting = |key: &str| settings.iter().find(|(k, _)| *k == key).map(|(_, v)| *v);
    let bad_setting =
        |key: &str, rule: String| FileError::invalid(path, Location::cell(values_line, key), rule);
    let rate_hz: f64 = setting("DataRate")
        .and_then(|r| r.parse().ok())
        .filter(|r: &f64| r.is_finite() && *r > 0.0)
        .ok_or_else(|| bad_setting("DataRate", "DataRate must be a positive number".into()))?;
    let unit_text = setting("Units").unwrap_or("");
    let unit = LengthUnit::parse(unit_text).ok_or_else(|| {
        bad_setting(
            "Units",
            format!("Units `{unit_text}` is not one of mm, cm, m"),
        )
    })?;
    let declared_frames = setting("NumFrames").and_then(|n| n.parse().ok());

    let (names_line, names) = next("marker-name row")?;
    let names: Vec<&str> = names.split('\t').map(str::trim).collect();
    if names.len() < 2 || names[0] != "Frame#" {
        return Err(FileError::invalid(
            path,
            Location::Line(names_line),
            "the marker-name row must start `Frame#\\tTime`",
        ));
    }
    let labels: Vec<String> = names[2..]
        .iter()
        .filter(|n| !n.is_empty())
        .map(|n| n.to_string())
        .collect();
    for (k, label) in labels.iter().enumerate() {
        if labels[..k].contains(label) {
            return Err(FileError::invalid(
                path,
                Location::Line(names_line),
                format!("marker `{label}` appears twice"),
            ));
        }
    }
    let declared_markers = setting("NumMarkers").and_then(|n| n.parse::<usize>().ok());
    if let Some(declared) = declared_markers.filter(|&n| n != labels.len()) {
        return Err(bad_setting(
            "NumMarkers",
            format!(
                "NumMarkers is {declared} but the marker-name row (line {names_line}) names {}",
                labels.len()
            ),
        ));
    }
    let (axes_line, axes) = next("axis row")?;
    let expected: Vec<String> = (1..=labels.len())
        .flat_map(|i| ["X", "Y", "Z"].map(|a| format!("{a}{i}")))
        .collect();
    let axes: Vec<&str> = axes
        .split('\t')
        .map(str::trim)
        .filter(|a| !a.is_empty())
        .collect();
    if axes != expected {
        return Err(FileError::invalid(
            path,
            Location::Line(axes_line),
            format!(
                "the axis row must read X1 Y1 Z1 … Z{} for {} markers",
                labels.len(),
                labels.len()
            ),
        ));
    }
    let mut take = Take {
        path: path.to_path_buf(),
        format: TakeFormat::Trc,
        rate_hz,
        declared_frames,
        declared_unit: unit,
        start_time: None,
        frames: Vec::new(),
        times: Vec::new(),
        bones: Vec::new(),
        rigid_bodies: Vec::new(),
        markers: labels
            .into_iter()
            .map(|label| MarkerTrack {
                asset: None,
                label,
                kind: MarkerKind::Labeled,
                position: Vec::new(),
            })
            .collect(),
        quality_columns: 0,
        warnings: vec![],
        subject_arms: Default::default(),
    };
    let scale = unit.to_mm();
    let width = 2 + 3 * take.markers.len();
    let marker_labels: Vec<String> = take.markers.iter().map(|m| m.label.clone()).collect();
    while lines.advance().map_err(|e| e.at(path))? {
        if lines.is_blank() {
            continue;
        }
        let line_no = lines.line();
        let cells: Vec<&str> = (0..lines.len()).map(|j| lines.get(j)).collect();
        if cells.len() < width {
            return Err(FileError::invalid(
                path,
                Location::Line(line_no),
                format!(
                    "the row has {} cells, {width} expected (truncated row?)",
                    cells.len()
                ),
            ));
        }
        let cell_err = |j: usize, rule: String| {
            let column = match j {
                0 => "Frame#".to_string(),
                1 => "Time".to_string(),
                _ => format!(
                    "{} {}",
                    marker_labels[(j - 2) / 3],
                    ["X", "Y", "Z"][(j - 2) % 3]
                ),
            };
            FileError::invalid(
                path,
                Location::Cell {
                    row: line_no,
                    column,
                },
                rule,
            )
        };
        let frame = cells[0]
            .parse::<i64>()
            .map_err(|_| cell_err(0, format!("`{}` is not a frame number", cells[0])))?;
        let time = parse_cell(cells[1])
            .map_err(|r| cell_err(1, r))?
            .ok_or_else(|| cell_err(1, "the time is empty".into()))?;
        take.frames.push(frame);
        take.times.push(time);
        for (m, marker) in take.markers.iter_mut().enumerate() {
            let p = parse_xyz(|j| cells[j], 2 + 3 * m, scale).map_err(|(j, r)| cell_err(j, r))?;
            marker.position.push(p);
        }
    }
    if take.frames.is_empty() {
        return Err(FileError::invalid(
            path,
            Location::Line(lines.line() + 1),
            "the file ends before its data",
        ));
    }
    Ok(take)
}
