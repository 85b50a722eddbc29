//! participants.csv and sessions.csv: who took part and which sessions were recorded.

use crate::{IngestError, Location};
use schema::raw::{Participant, Session, PARTICIPANT_COLUMNS, SESSION_COLUMNS};
use serde::de::DeserializeOwned;
use std::path::Path;

/// Reads participants.csv. A column outside the allow-list is refused by name, because
/// it may carry personal data (names, birth dates, record numbers).
pub fn read_participants(path: &Path) -> Result<Vec<Participant>, IngestError> {
    read_table(path, &PARTICIPANT_COLUMNS)
}

pub fn read_sessions(path: &Path) -> Result<Vec<Session>, IngestError> {
    read_table(path, &SESSION_COLUMNS)
}

/// Reads a CSV table whose header must hold exactly `columns` (in any order).
fn read_table<T: DeserializeOwned>(path: &Path, columns: &[&str]) -> Result<Vec<T>, IngestError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| csv_error(path, &[], e))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| csv_error(path, &[], e))?
        .iter()
        .map(str::to_owned)
        .collect();
    check_header(path, &header, columns)?;
    reader
        .deserialize()
        .map(|row| row.map_err(|e| csv_error(path, &header, e)))
        .collect()
}

fn check_header(path: &Path, header: &[String], columns: &[&str]) -> Result<(), IngestError> {
    for (i, name) in header.iter().enumerate() {
        if !columns.contains(&name.as_str()) {
            return Err(IngestError::invalid(
                path,
                Location::Cell {
                    row: 1,
                    column: name.clone(),
                },
                format!(
                    "column {} is not on the allow-list ({}); remove it — it may carry personal data",
                    i + 1,
                    columns.join(", ")
                ),
            ));
        }
        if header[..i].contains(name) {
            return Err(IngestError::invalid(
                path,
                Location::Cell {
                    row: 1,
                    column: name.clone(),
                },
                "column appears twice",
            ));
        }
    }
    if let Some(missing) = columns.iter().find(|c| !header.iter().any(|h| h == *c)) {
        return Err(IngestError::invalid(
            path,
            Location::Row(1),
            format!("required column `{missing}` is missing"),
        ));
    }
    Ok(())
}

fn csv_error(path: &Path, header: &[String], e: csv::Error) -> IngestError {
    let row = e.position().map(|p| p.line());
    let column = match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => err.field().map(|f| f as usize),
        _ => None,
    };
    let rule = match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => err.kind().to_string(),
        _ => e.to_string(),
    };
    let location = match (row, column.and_then(|c| header.get(c))) {
        (Some(row), Some(column)) => Location::Cell {
            row,
            column: column.clone(),
        },
        (Some(row), None) => Location::Row(row),
        _ => Location::File,
    };
    match e.into_kind() {
        csv::ErrorKind::Io(io) => IngestError::io(path, io),
        _ => IngestError::invalid(path, location, rule),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn file_with(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    #[test]
    fn the_column_constants_are_the_row_types_headers() {
        let mut w = csv::Writer::from_writer(vec![]);
        w.serialize(Participant {
            participant_id: schema::ParticipantId::numbered(0),
            sex: schema::raw::Sex::Female,
            age_band: "20-24".into(),
            height_cm: 170.0,
            handedness: schema::raw::Handedness::Right,
        })
        .unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(text.lines().next().unwrap(), PARTICIPANT_COLUMNS.join(","));
    }

    #[test]
    fn a_column_off_the_allow_list_is_refused_by_name() {
        let f = file_with(
            "participant_id,sex,age_band,height_cm,handedness,full_name\nP01,female,20-24,170,right,Ann Smith\n",
        );
        let err = read_participants(f.path()).unwrap_err().to_string();
        assert!(err.contains("row 1, column `full_name`"), "{err}");
        assert!(err.contains("allow-list"), "{err}");
    }

    #[test]
    fn a_bad_cell_names_its_row_and_column() {
        let f = file_with(
            "participant_id,condition_id,order,take_file,status,reason\nP01,C1,1,takes/a.csv,ok,\nP01,C2,two,takes/b.csv,ok,\n",
        );
        let err = read_sessions(f.path()).unwrap_err().to_string();
        assert!(err.contains("row 3, column `order`"), "{err}");
    }

    #[test]
    fn a_missing_column_is_named() {
        let f =
            file_with("participant_id,condition_id,order,take_file,status\nP01,C1,1,a.csv,ok\n");
        let err = read_sessions(f.path()).unwrap_err().to_string();
        assert!(err.contains("required column `reason`"), "{err}");
    }
}
