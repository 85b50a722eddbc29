//! Solved joint-angle tables (CSV): one column per DOF in degrees, named `<dof>_deg`, with
//! optional `frame` and `time_s` columns; other columns (flags) are ignored. The DOF names
//! say the convention: ISB (`plane_of_elevation_deg, elevation_deg, axial_rotation_deg,
//! elbow_flexion_deg`) or keyvanian (`shoulder_rotation_deg, shoulder_abduction_deg,
//! shoulder_flexion_deg, elbow_flexion_deg`), as in the learning-rom solved angles.

use super::number::parse_cell;
use crate::csv_text::CsvText;
use crate::{FileError, Location};
use schema::Convention;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq)]
pub struct AngleTable {
    pub path: PathBuf,
    pub convention: Convention,
    /// Frame numbers, or row indices from 0 when the table has none.
    pub frames: Vec<i64>,
    pub times: Option<Vec<f64>>,
    /// Degrees, in the convention's DOF order; NaN where a cell is empty.
    pub values: Vec<[f64; 4]>,
}

pub const ISB_COLUMNS: [&str; 4] = [
    "plane_of_elevation_deg",
    "elevation_deg",
    "axial_rotation_deg",
    "elbow_flexion_deg",
];
pub const KEYVANIAN_COLUMNS: [&str; 4] = [
    "shoulder_rotation_deg",
    "shoulder_abduction_deg",
    "shoulder_flexion_deg",
    "elbow_flexion_deg",
];

pub fn read_angle_table(path: &Path) -> Result<AngleTable, FileError> {
    let text = CsvText::read(path)?;
    // Cells are trimmed as they are read: the csv crate's trimming copies every record.
    let mut reader = text.reader(&csv::ReaderBuilder::new());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| FileError::invalid(path, Location::Row(1), e.to_string()))?
        .iter()
        .map(|h| h.trim().to_owned())
        .collect();
    let find = |names: &[&str; 4]| -> Option<[usize; 4]> {
        let idx: Vec<usize> = names
            .iter()
            .filter_map(|n| header.iter().position(|h| h == n))
            .collect();
        idx.try_into().ok()
    };
    let (convention, dof_cols) = find(&ISB_COLUMNS)
        .map(|c| (Convention::Isb, c))
        .or_else(|| find(&KEYVANIAN_COLUMNS).map(|c| (Convention::Keyvanian, c)))
        .ok_or_else(|| {
            FileError::invalid(
                path,
                Location::Row(1),
                format!(
                    "not a solved-angle table: expected the columns {} or {}",
                    ISB_COLUMNS.join(", "),
                    KEYVANIAN_COLUMNS.join(", ")
                ),
            )
        })?;
    for (k, name) in header.iter().enumerate() {
        if header[..k].contains(name) {
            return Err(FileError::invalid(
                path,
                Location::cell(1, name),
                "column appears twice",
            ));
        }
    }
    let frame_col = header.iter().position(|h| h == "frame");
    let time_col = header.iter().position(|h| h == "time_s");
    let mut table = AngleTable {
        path: path.to_path_buf(),
        convention,
        frames: Vec::new(),
        times: time_col.map(|_| Vec::new()),
        values: Vec::new(),
    };
    let mut record = csv::StringRecord::new();
    loop {
        match reader.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let row = text.line(e.position());
                return Err(FileError::invalid(path, Location::Row(row), e.to_string()));
            }
        }
        let row = text.line(record.position());
        let cell = |j: usize| -> Result<Option<f64>, FileError> {
            parse_cell(record.get(j).unwrap_or("").trim())
                .map_err(|rule| FileError::invalid(path, Location::cell(row, &header[j]), rule))
        };
        let mut v = [f64::NAN; 4];
        for (k, &j) in dof_cols.iter().enumerate() {
            v[k] = cell(j)?.unwrap_or(f64::NAN);
        }
        let frame = match frame_col {
            Some(j) => record
                .get(j)
                .unwrap_or("")
                .trim()
                .parse::<i64>()
                .map_err(|_| {
                    FileError::invalid(
                        path,
                        Location::cell(row, "frame"),
                        "not a frame number (an integer)",
                    )
                })?,
            None => table.frames.len() as i64,
        };
        if let (Some(times), Some(j)) = (table.times.as_mut(), time_col) {
            times.push(cell(j)?.unwrap_or(f64::NAN));
        }
        table.frames.push(frame);
        table.values.push(v);
    }
    if table.values.is_empty() {
        return Err(FileError::invalid(
            path,
            Location::File,
            "the table has a header but no rows",
        ));
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(name: &str, text: &str) -> Result<AngleTable, FileError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        read_angle_table(&path).map(|t| AngleTable {
            path: PathBuf::new(),
            ..t
        })
    }

    #[test]
    fn whitespace_around_names_and_cells_is_not_part_of_them() {
        let plain = "frame,time_s,plane_of_elevation_deg,elevation_deg,axial_rotation_deg,\
                     elbow_flexion_deg\n7,0.5,10.5,-20.25,30,\n8,0.6,11,-21,31,40\n";
        let padded = " frame , time_s,plane_of_elevation_deg ,\televation_deg,\
                      axial_rotation_deg,elbow_flexion_deg\n 7 ,0.5 ,\t10.5, -20.25,30\u{a0}, \n\
                      8,0.6,11,-21,31,40\n";
        let table = read("plain.csv", plain).unwrap();
        // Debug, because NaN (the empty cell) is not equal to itself.
        let padded_table = read("padded.csv", padded).unwrap();
        assert_eq!(format!("{table:?}"), format!("{padded_table:?}"));
        assert_eq!(table.frames, [7, 8]);
        assert_eq!(table.values[0][..3], [10.5, -20.25, 30.0]);
        assert!(table.values[0][3].is_nan());
        let bad = read("bad.csv", &padded.replace(" -20.25", " -20.2x")).unwrap_err();
        assert!(
            bad.to_string()
                .contains("row 2, column `elevation_deg`: `-20.2x` is not a number"),
            "{bad}"
        );
    }
}
