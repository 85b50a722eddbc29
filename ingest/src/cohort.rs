//! participants.csv and sessions.csv: who took part and which sessions were recorded.

use crate::{FileError, Location};
use schema::raw::{
    Participant, Session, PARTICIPANT_COLUMNS, PARTICIPANT_OPTIONAL_COLUMNS, SESSION_COLUMNS,
    SESSION_OPTIONAL_COLUMNS,
};
use serde::de::DeserializeOwned;
use std::path::Path;
use takes::csv_text::CsvText;

/// Reads participants.csv. A column outside the allow-list is refused by name, because
/// it may carry personal data (names, birth dates, record numbers); so is an exact age.
pub fn read_participants(path: &Path) -> Result<Vec<Participant>, FileError> {
    read_table(
        path,
        &PARTICIPANT_COLUMNS,
        &PARTICIPANT_OPTIONAL_COLUMNS,
        check_participant,
    )
}

pub fn read_sessions(path: &Path) -> Result<Vec<Session>, FileError> {
    read_table(
        path,
        &SESSION_COLUMNS,
        &SESSION_OPTIONAL_COLUMNS,
        check_session,
    )
}

/// A session's reason and its take's path enter the release (sessions.parquet,
/// takes.parquet, datasheet.md): neither may look like personal data. A path is read
/// with `_`, `-`, `.` and `/` as spaces, so `takes/Maria_Lopez.csv` reads as a name; only
/// names and e-mail addresses count there, since Motive names takes by date and time
/// (`Take 2024-03-04 10.15.22 AM.csv`).
fn check_session(s: &Session) -> Result<(), RowProblem> {
    let path_words = s.take_file.replace(['_', '-', '.', '/'], " ");
    let in_paths = ["a person's name", "an e-mail address"];
    // The path as written too: with `.` a space, an e-mail address is no longer one.
    let mut path_hits: Vec<&str> = crate::pii::scan_free_text(&path_words)
        .into_iter()
        .chain(crate::pii::scan_free_text(&s.take_file))
        .filter(|h| in_paths.contains(h))
        .collect();
    path_hits.sort_unstable();
    path_hits.dedup();
    let fields = [
        (
            "reason",
            "the reason",
            crate::pii::scan_free_text(&s.reason),
        ),
        ("take_file", "the take's path", path_hits),
    ];
    for (column, what, hits) in fields {
        if !hits.is_empty() {
            return Err((
                column,
                format!(
                    "{what} looks like it holds {}; it enters the release (sessions.parquet, \
                     takes.parquet, datasheet.md): say what happened, or name the file, \
                     without names, contact details or dates (docs/raw-study.md)",
                    hits.join(" and ")
                ),
            ));
        }
    }
    Ok(())
}

/// Standing heights outside this range (cm) are typing errors (a height in mm or m).
const PLAUSIBLE_HEIGHT_CM: std::ops::RangeInclusive<f64> = 50.0..=250.0;

/// A rule a participant row breaks: the column and the rule.
type RowProblem = (&'static str, String);

fn check_participant(p: &Participant) -> Result<(), RowProblem> {
    if !is_code(&p.participant_id.0) {
        return Err((
            "participant_id",
            format!(
                "`{}` is not a pseudonymous code such as `P01` (1–16 letters, digits or `_`; \
                 never a name, and no `-`, which joins participant and condition in user ids)",
                p.participant_id
            ),
        ));
    }
    if !PLAUSIBLE_HEIGHT_CM.contains(&p.height_cm) {
        return Err((
            "height_cm",
            format!(
                "{} cm is not a plausible standing height ({}–{} cm); is it in mm or m?",
                p.height_cm,
                PLAUSIBLE_HEIGHT_CM.start(),
                PLAUSIBLE_HEIGHT_CM.end()
            ),
        ));
    }
    let measures = [
        ("shoulder_offset_mm", p.shoulder_offset_mm),
        ("elbow_width_mm", p.elbow_width_mm),
        ("wrist_width_mm", p.wrist_width_mm),
    ];
    for (column, value) in measures {
        if let Some(v) = value.filter(|v| !crate::marker_model::PLAUSIBLE_ARM_MM.contains(v)) {
            return Err((column, crate::marker_model::implausible_arm_length(v)));
        }
    }
    if !is_age_band(&p.age_band) {
        return Err((
            "age_band",
            format!(
                "`{}` is not an age band such as `20-24` or `80+`; exact ages are not kept",
                p.age_band
            ),
        ));
    }
    Ok(())
}

fn is_code(id: &str) -> bool {
    (1..=16).contains(&id.len()) && id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_')
}

/// `lo-hi` with lo < hi, or `lo+`, in years.
fn is_age_band(band: &str) -> bool {
    let years = |s: &str| !s.is_empty() && s.len() <= 3 && s.bytes().all(|b| b.is_ascii_digit());
    match band.split_once('-') {
        Some((lo, hi)) if years(lo) && years(hi) => lo.parse::<u32>().ok() < hi.parse::<u32>().ok(),
        _ => band.strip_suffix('+').is_some_and(years),
    }
}

/// Reads a CSV table whose header must hold every one of `columns` and may hold the
/// `optional` ones, in any order, and nothing else; every row must also pass `check`.
fn read_table<T: DeserializeOwned>(
    path: &Path,
    columns: &[&str],
    optional: &[&str],
    check: impl Fn(&T) -> Result<(), RowProblem>,
) -> Result<Vec<T>, FileError> {
    let text = CsvText::read(path)?;
    let mut builder = csv::ReaderBuilder::new();
    builder.trim(csv::Trim::All);
    let mut reader = text.reader(&builder);
    let header_record = reader
        .headers()
        .map_err(|e| csv_error(path, &text, &[], None, e))?
        .clone();
    let header: Vec<String> = header_record.iter().map(str::to_owned).collect();
    check_header(path, &header, columns, optional)?;
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| csv_error(path, &text, &header, None, e))?;
        let row: T = record
            .deserialize(Some(&header_record))
            .map_err(|e| csv_error(path, &text, &header, Some(&record), e))?;
        check(&row).map_err(|(column, rule)| {
            let row = text.line(record.position());
            FileError::invalid(path, Location::cell(row, column), rule)
        })?;
        rows.push(row);
    }
    Ok(rows)
}

fn check_header(
    path: &Path,
    header: &[String],
    columns: &[&str],
    optional: &[&str],
) -> Result<(), FileError> {
    let allowed: Vec<&str> = columns.iter().chain(optional).copied().collect();
    for (i, name) in header.iter().enumerate() {
        if !allowed.contains(&name.as_str()) {
            return Err(FileError::invalid(
                path,
                Location::cell(1, name),
                format!(
                    "column {} is not on the allow-list ({}); remove it — it may carry personal data",
                    i + 1,
                    allowed.join(", ")
                ),
            ));
        }
        if header[..i].contains(name) {
            return Err(FileError::invalid(
                path,
                Location::cell(1, name),
                "column appears twice",
            ));
        }
    }
    if let Some(missing) = columns.iter().find(|c| !header.iter().any(|h| h == *c)) {
        return Err(FileError::invalid(
            path,
            Location::Row(1),
            format!("required column `{missing}` is missing"),
        ));
    }
    Ok(())
}

fn csv_error(
    path: &Path,
    text: &CsvText,
    header: &[String],
    record: Option<&csv::StringRecord>,
    e: csv::Error,
) -> FileError {
    let row = e.position().map(|p| text.line(Some(p)));
    let rule = match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => err.kind().to_string(),
        _ => e.to_string(),
    };
    let column = match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => err
            .field()
            .map(|f| f as usize)
            .or_else(|| record.and_then(|r| cell_quoted_in(r, &rule))),
        _ => None,
    };
    let location = match (row, column.and_then(|c| header.get(c))) {
        (Some(row), Some(column)) => Location::cell(row, column),
        (Some(row), None) => Location::Row(row),
        _ => Location::File,
    };
    match e.into_kind() {
        csv::ErrorKind::Io(io) => FileError::io(path, io),
        _ => FileError::invalid(path, location, rule),
    }
}

/// The csv crate gives no field for serde's own errors (an unknown enum variant); those
/// quote the rejected text in backticks, so the cell is the one that holds it.
fn cell_quoted_in(record: &csv::StringRecord, rule: &str) -> Option<usize> {
    let quoted = rule.split('`').nth(1)?;
    record.iter().position(|cell| cell == quoted)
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
            shoulder_offset_mm: Some(38.5),
            elbow_width_mm: Some(70.0),
            wrist_width_mm: Some(55.0),
        })
        .unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let columns = [&PARTICIPANT_COLUMNS[..], &PARTICIPANT_OPTIONAL_COLUMNS[..]].concat();
        assert_eq!(text.lines().next().unwrap(), columns.join(","));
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
    fn the_arm_measures_are_optional_columns_and_must_be_lengths_in_mm() {
        let header = "participant_id,sex,age_band,height_cm,handedness,shoulder_offset_mm,elbow_width_mm,wrist_width_mm\n";
        let f = file_with(&format!("{header}P01,female,20-24,170,right,38.5,70,55\n"));
        let p = &read_participants(f.path()).unwrap()[0];
        assert_eq!(
            (p.shoulder_offset_mm, p.elbow_width_mm, p.wrist_width_mm),
            (Some(38.5), Some(70.0), Some(55.0))
        );
        let f = file_with(&format!(
            "{header}P01,female,20-24,170,right,38.5,0.07,55\n"
        ));
        let err = read_participants(f.path()).unwrap_err().to_string();
        assert!(err.contains("row 2, column `elbow_width_mm`"), "{err}");
        assert!(err.contains("0.07 is not a length in mm"), "{err}");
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
    fn a_value_outside_a_category_names_its_column() {
        let f =
            file_with("participant_id,sex,age_band,height_cm,handedness\nP01,f,20-24,170,right\n");
        let err = read_participants(f.path()).unwrap_err().to_string();
        assert!(
            err.contains("row 2, column `sex`: unknown variant `f`"),
            "{err}"
        );
    }

    #[test]
    fn exact_ages_and_heights_in_the_wrong_unit_are_refused() {
        for (row, rule) in [
            (
                "P01,female,22,170,right",
                "row 2, column `age_band`: `22` is not an age band",
            ),
            ("P01,female,24-20,170,right", "column `age_band`"),
            (
                "P01,female,20-24,1.70,right",
                "row 2, column `height_cm`: 1.7 cm",
            ),
            (
                "Ann Smith,female,20-24,170,right",
                "column `participant_id`: `Ann Smith`",
            ),
        ] {
            let f = file_with(&format!("{}\n{row}\n", PARTICIPANT_COLUMNS.join(",")));
            let err = read_participants(f.path()).unwrap_err().to_string();
            assert!(err.contains(rule), "{err}");
        }
        assert!(is_age_band("20-24") && is_age_band("25-30") && is_age_band("80+"));
    }

    #[test]
    fn a_reason_with_personal_data_is_refused_with_what_it_looks_like() {
        let f = file_with(
            "participant_id,condition_id,order,take_file,status,reason\n\
             P01,C1,1,,excluded,\"fell; call Maria Lopez on 0151 496 0123\"\n",
        );
        let err = read_sessions(f.path()).unwrap_err().to_string();
        assert!(
            err.contains("row 2, column `reason`: the reason looks like it holds a phone number and a person's name"),
            "{err}"
        );
        let f = file_with(
            "participant_id,condition_id,order,take_file,status,reason\n\
             P01,C1,1,takes/Maria_Lopez_C1.csv,ok,\n",
        );
        let err = read_sessions(f.path()).unwrap_err().to_string();
        assert!(
            err.contains(
                "row 2, column `take_file`: the take's path looks like it holds a person's name"
            ),
            "{err}"
        );
    }

    #[test]
    fn a_missing_column_is_named() {
        let f =
            file_with("participant_id,condition_id,order,take_file,status\nP01,C1,1,a.csv,ok\n");
        let err = read_sessions(f.path()).unwrap_err().to_string();
        assert!(err.contains("required column `reason`"), "{err}");
    }
}
