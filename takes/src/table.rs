//! A take as a table (`datagrace convert`): one row per frame — `frame` (0-based, file
//! order), `time_s`, then `<label>_x_mm`, `_y_mm`, `_z_mm` for every measured marker
//! (labelled, then unlabeled, in file order; empty where missing), then for every bone and
//! rigid body `<name>_qx`, `_qy`, `_qz`, `_qw` and `<name>_x_mm`, `_y_mm`, `_z_mm` — all in
//! the file's lab axes and mm. A bone's name is Motive's, with its asset
//! (`Skeleton 001:Chest`): full-body skeletons have a `Chest` marker too. Written here as CSV, TRC and C3D; datasets writes it as Parquet.

use super::{c3d_out, MarkerKind, RigidTrack, Take};
use crate::arm::SubjectArms;
use crate::{FileError, Location};
use std::collections::BTreeSet;
use std::io::Write;
use std::path::Path;

/// One value column of a take's table.
pub struct TakeColumn<'a> {
    pub name: String,
    /// `mm` for positions, empty for quaternion components.
    pub unit: &'static str,
    source: Source<'a>,
}

enum Source<'a> {
    Position(&'a [[f64; 3]], usize),
    Rotation(&'a [[f64; 4]], usize),
}

impl TakeColumn<'_> {
    /// The value at `row`; `None` where the marker or bone is missing.
    pub fn value(&self, row: usize) -> Option<f64> {
        let v = match self.source {
            Source::Position(p, axis) => p[row][axis],
            Source::Rotation(q, component) => q[row][component],
        };
        (!v.is_nan()).then_some(v)
    }
}

pub struct TakeTable<'a> {
    pub take: &'a Take,
    pub columns: Vec<TakeColumn<'a>>,
    /// The first `marker_columns` columns are the markers' (three each); bones follow.
    pub marker_columns: usize,
}

fn positions<'a>(name: &str, p: &'a [[f64; 3]]) -> impl Iterator<Item = TakeColumn<'a>> {
    let name = name.to_string();
    ["x", "y", "z"]
        .into_iter()
        .enumerate()
        .map(move |(axis, a)| TakeColumn {
            name: format!("{name}_{a}_mm"),
            unit: "mm",
            source: Source::Position(p, axis),
        })
}

fn rigid(name: String, track: &RigidTrack) -> impl Iterator<Item = TakeColumn<'_>> {
    let rotation = ["qx", "qy", "qz", "qw"].into_iter().enumerate().map({
        let name = name.clone();
        move |(c, q)| TakeColumn {
            name: format!("{name}_{q}"),
            unit: "",
            source: Source::Rotation(&track.rotation, c),
        }
    });
    rotation.chain(positions(&name, &track.position))
}

impl<'a> TakeTable<'a> {
    /// The table of `take`; two markers or bones that would give one column name are
    /// refused, naming both.
    pub fn new(take: &'a Take) -> Result<TakeTable<'a>, FileError> {
        let measured = [MarkerKind::Labeled, MarkerKind::Unlabeled];
        let mut columns: Vec<TakeColumn> = measured
            .iter()
            .flat_map(|kind| take.markers.iter().filter(move |m| m.kind == *kind))
            .flat_map(|m| positions(&m.label, &m.position))
            .collect();
        let marker_columns = columns.len();
        columns.extend(
            take.bones
                .iter()
                .flat_map(|b| rigid(format!("{}:{}", b.asset, b.name), b)),
        );
        columns.extend(
            take.rigid_bodies
                .iter()
                .flat_map(|r| rigid(r.name.clone(), r)),
        );
        let mut seen = BTreeSet::new();
        if let Some(dup) = columns.iter().find(|c| !seen.insert(c.name.as_str())) {
            return Err(FileError::invalid(
                &take.path,
                Location::File,
                format!(
                    "two markers or bones would both be column `{}`: a table needs distinct names",
                    dup.name
                ),
            ));
        }
        Ok(TakeTable {
            take,
            columns,
            marker_columns,
        })
    }

    pub fn rows(&self) -> usize {
        self.take.frames.len()
    }

    /// Bones and rigid bodies (seven columns each).
    pub fn bones_and_rigid_bodies(&self) -> usize {
        (self.columns.len() - self.marker_columns) / 7
    }
}

/// The table as CSV.
pub fn write_table_csv(table: &TakeTable, path: &Path) -> Result<(), FileError> {
    schema::output::write_atomically(path, |w| {
        let names: Vec<&str> = table.columns.iter().map(|c| c.name.as_str()).collect();
        writeln!(w, "frame,time_s,{}", names.join(","))?;
        for row in 0..table.rows() {
            write_row(w, (row, row), table.take.times[row], &table.columns, ',')?;
        }
        Ok(())
    })?;
    Ok(())
}

/// Row `row`'s line: the frame number it is written as, its time, then each column's value
/// (empty where missing), every number in the shortest form that reads back to the same f64.
fn write_row(
    w: &mut impl Write,
    (row, numbered): (usize, usize),
    time: f64,
    columns: &[TakeColumn],
    separator: char,
) -> std::io::Result<()> {
    let mut line = format!("{numbered}{separator}{time}");
    for c in columns {
        line.push(separator);
        if let Some(v) = c.value(row) {
            line.push_str(&v.to_string());
        }
    }
    line.push('\n');
    w.write_all(line.as_bytes())
}

/// The measured markers as a TRC file in the layout OpenSim writes: the two settings lines,
/// the marker row with each name over its X, Y, Z, the axis row, a blank line, then frames
/// numbered from 1, mm, an empty cell where a marker is missing. Bones have no place in a
/// TRC; the count of those left out is returned.
pub fn write_trc(table: &TakeTable, path: &Path) -> Result<usize, FileError> {
    let take = table.take;
    let markers: Vec<&[TakeColumn]> = table.columns[..table.marker_columns].chunks(3).collect();
    let file_name = path
        .file_name()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned());
    schema::output::write_atomically(path, |w| {
        let rate = take.rate_hz;
        let frames = table.rows();
        writeln!(w, "PathFileType\t4\t(X/Y/Z)\t{file_name}")?;
        writeln!(w, "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames")?;
        writeln!(
            w,
            "{rate}\t{rate}\t{frames}\t{}\tmm\t{rate}\t1\t{frames}",
            markers.len()
        )?;
        let label = |m: &[TakeColumn]| m[0].name.trim_end_matches("_x_mm").to_string();
        let names: Vec<String> = markers.iter().map(|m| label(m)).collect();
        writeln!(w, "Frame#\tTime\t{}", names.join("\t\t\t"))?;
        let axes: Vec<String> = (1..=markers.len())
            .map(|k| format!("X{k}\tY{k}\tZ{k}"))
            .collect();
        writeln!(w, "\t\t{}", axes.join("\t"))?;
        writeln!(w)?;
        for row in 0..frames {
            let markers = &table.columns[..table.marker_columns];
            write_row(w, (row, row + 1), take.times[row], markers, '\t')?;
        }
        Ok(())
    })?;
    Ok(table.bones_and_rigid_bodies())
}

/// The measured markers as a C3D file (Intel, float, mm; see `c3d_out`), with the take's
/// own subject measurements as the PROCESSING group. Returns the count of bones and rigid
/// bodies left out, which C3D has no place for.
pub fn write_c3d(table: &TakeTable, path: &Path) -> Result<usize, FileError> {
    let take = table.take;
    let markers = &table.columns[..table.marker_columns];
    let labels: Vec<String> = markers
        .chunks(3)
        .map(|m| m[0].name.trim_end_matches("_x_mm").to_string())
        .collect();
    let processing = processing_parameters(&take.subject_arms);
    let processing: Vec<(&str, f64)> = processing.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let layout = c3d_out::C3dLayout {
        labels: &labels,
        rate_hz: take.rate_hz,
        frames: table.rows(),
        processing: &processing,
    };
    if let Some(why) = layout.refusal() {
        return Err(FileError::invalid(&take.path, Location::File, why));
    }
    schema::output::write_atomically(path, |w| {
        let mut c3d = c3d_out::C3dWriter::new(w, &layout)?;
        let mut frame = vec![None; labels.len()];
        for row in 0..table.rows() {
            for (slot, m) in frame.iter_mut().zip(markers.chunks(3)) {
                *slot = match [0, 1, 2].map(|k| m[k].value(row)) {
                    [Some(x), Some(y), Some(z)] => Some([x, y, z]),
                    _ => None,
                };
            }
            c3d.frame(&frame)?;
        }
        c3d.finish().map(drop)
    })?;
    Ok(table.bones_and_rigid_bodies())
}

/// Vicon's PROCESSING names for the arm measures a take carries.
pub fn processing_parameters(arms: &SubjectArms) -> Vec<(String, f64)> {
    [('R', arms.right), ('L', arms.left)]
        .into_iter()
        .filter_map(|(side, arm)| Some((side, arm?)))
        .flat_map(|(side, a)| {
            [
                ("ShoulderOffset", a.shoulder_offset_mm),
                ("ElbowWidth", a.elbow_width_mm),
                ("WristWidth", a.wrist_width_mm),
            ]
            .map(|(name, mm)| (format!("{side}{name}"), mm))
        })
        .collect()
}
