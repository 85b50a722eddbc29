//! REDCap as a score source (docs/scores.md, "REDCap"): a project's records export (CSV,
//! raw values) read with its data dictionary, then turned into a wide-form [`Sheet`] by
//! study.toml's `[redcap]` mapping, so that every check a sheet gets, it gets.
//!
//! The dictionary validates the export: every column is a field, a checkbox option
//! (`field___code`) or one of REDCap's own columns, and every value of a choice field
//! (radio, dropdown, yes/no, true/false, checkbox) is one of its choices. An empty cell is
//! missing, never 0; a field hidden by branching logic exports empty, so it is missing too.

use super::sheet::{read_csv, Rows, Sheet, SheetForm};
use ingest::study::{RedcapKey, RedcapPlace, RedcapSource};
use ingest::{FileError, Location};
use schema::raw::SCORE_WIDE_KEY_COLUMNS;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// A field of the data dictionary.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub form: String,
    pub kind: String,
    /// The codes of a choice field, in the dictionary's order.
    pub choices: Vec<String>,
}

impl Field {
    fn is_choice(&self) -> bool {
        matches!(
            self.kind.as_str(),
            "radio" | "dropdown" | "yesno" | "truefalse" | "checkbox"
        )
    }

    /// The codes a cell of this field may hold (a checkbox option's cell: 0 or 1).
    fn codes(&self) -> Vec<String> {
        match self.kind.as_str() {
            "yesno" | "truefalse" => vec!["0".into(), "1".into()],
            _ => self.choices.clone(),
        }
    }
}

/// A project's data dictionary, field by field in its order.
#[derive(Debug, Clone, PartialEq)]
pub struct Dictionary {
    pub fields: Vec<Field>,
}

/// The columns a records export holds that are REDCap's, not the project's fields.
const SYSTEM_COLUMNS: [&str; 5] = [
    "redcap_event_name",
    "redcap_repeat_instrument",
    "redcap_repeat_instance",
    "redcap_data_access_group",
    "redcap_survey_identifier",
];

const FIELD_NAME: &str = "Variable / Field Name";
const FORM_NAME: &str = "Form Name";
const FIELD_TYPE: &str = "Field Type";
const CHOICES: &str = "Choices, Calculations, OR Slider Labels";

/// A CSV file as its header and its rows of trimmed cells, with each row's line.
fn read_table(path: &Path) -> Result<(Vec<String>, Rows), FileError> {
    let mut rows = read_csv(path)?;
    if rows.is_empty() {
        return Err(FileError::invalid(
            path,
            Location::File,
            "the file is empty",
        ));
    }
    let (_, header) = rows.remove(0);
    Ok((header, rows))
}

impl Dictionary {
    pub fn read(path: &Path) -> Result<Dictionary, FileError> {
        let (header, rows) = read_table(path)?;
        let column = |name: &str| {
            header.iter().position(|h| h == name).ok_or_else(|| {
                FileError::invalid(
                    path,
                    Location::Row(1),
                    format!("not a REDCap data dictionary: no `{name}` column"),
                )
            })
        };
        let [name, form, kind, choices] = [FIELD_NAME, FORM_NAME, FIELD_TYPE, CHOICES].map(column);
        let (name, form, kind, choices) = (name?, form?, kind?, choices?);
        let mut fields: Vec<Field> = Vec::with_capacity(rows.len());
        for (row, cells) in rows {
            let get = |j: usize| cells.get(j).map_or("", String::as_str);
            let field = Field {
                name: get(name).to_string(),
                form: get(form).to_string(),
                kind: get(kind).to_string(),
                choices: Vec::new(),
            };
            let at = |column: &str, rule: String| {
                FileError::invalid(path, Location::cell(row, column), rule)
            };
            if field.name.is_empty() {
                return Err(at(FIELD_NAME, "the field has no name".into()));
            }
            if fields.iter().any(|f| f.name == field.name) {
                return Err(at(
                    FIELD_NAME,
                    format!("field `{}` is listed twice", field.name),
                ));
            }
            let choices = if matches!(field.kind.as_str(), "radio" | "dropdown" | "checkbox") {
                parse_choices(get(choices)).map_err(|rule| at(CHOICES, rule))?
            } else {
                Vec::new()
            };
            fields.push(Field { choices, ..field });
        }
        if fields.is_empty() {
            return Err(FileError::invalid(
                path,
                Location::File,
                "the dictionary lists no field",
            ));
        }
        Ok(Dictionary { fields })
    }

    pub fn field(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// The field and option a checkbox column (`field___code`) stands for.
    fn checkbox_option(&self, column: &str) -> Option<(&Field, &str)> {
        let (name, code) = column.split_once("___")?;
        let field = self.field(name).filter(|f| f.kind == "checkbox")?;
        field
            .choices
            .iter()
            .find(|c| c.eq_ignore_ascii_case(code))
            .map(|c| (field, c.as_str()))
    }
}

/// `1, Mild | 2, Moderate` → the codes `1`, `2`.
fn parse_choices(text: &str) -> Result<Vec<String>, String> {
    let mut codes: Vec<String> = Vec::new();
    for choice in text.split('|').map(str::trim).filter(|c| !c.is_empty()) {
        let code = choice.split_once(',').map_or(choice, |(c, _)| c).trim();
        if code.is_empty() || codes.iter().any(|c| c == code) {
            return Err(format!("choice `{choice}` has an empty or repeated code"));
        }
        codes.push(code.to_string());
    }
    if codes.is_empty() {
        return Err("a choice field with no choices".into());
    }
    Ok(codes)
}

/// What a records-export column is.
#[derive(Debug, Clone, PartialEq)]
enum ExportColumn {
    Field(usize),
    /// A checkbox option: the field and its code.
    Checkbox(usize, String),
    System,
    /// `<form>_complete` or `<form>_timestamp`.
    FormStatus,
}

/// A records export, checked against its dictionary.
#[derive(Debug, Clone, PartialEq)]
pub struct Export {
    pub file: Arc<Path>,
    pub header: Vec<String>,
    pub rows: Rows,
    columns: Vec<ExportColumn>,
}

impl Export {
    pub fn read(path: &Path, dictionary: &Dictionary) -> Result<Export, FileError> {
        let (header, rows) = read_table(path)?;
        let columns = header
            .iter()
            .map(|h| export_column(dictionary, h))
            .collect::<Option<Vec<_>>>();
        let Some(columns) = columns else {
            let h = header
                .iter()
                .find(|h| export_column(dictionary, h).is_none())
                .expect("one is not");
            return Err(FileError::invalid(
                path,
                Location::cell(1, h),
                "not a field of the data dictionary, a checkbox option of one, or a REDCap column: was the export made from another project, or the dictionary from another version?",
            ));
        };
        let export = Export {
            file: Arc::from(path),
            header,
            rows,
            columns,
        };
        export.check_choices(dictionary)?;
        Ok(export)
    }

    fn check_choices(&self, dictionary: &Dictionary) -> Result<(), FileError> {
        for (row, cells) in &self.rows {
            for (j, column) in self.columns.iter().enumerate() {
                let value = cells.get(j).map_or("", String::as_str);
                let codes = match column {
                    ExportColumn::Field(f) if dictionary.fields[*f].is_choice() => {
                        dictionary.fields[*f].codes()
                    }
                    ExportColumn::Checkbox(..) => vec!["0".into(), "1".into()],
                    _ => continue,
                };
                if !value.is_empty() && !codes.iter().any(|c| c == value) {
                    return Err(FileError::invalid(
                        &*self.file,
                        Location::cell(*row, &self.header[j]),
                        format!("`{value}` is not one of the field's choices in the data dictionary ({})", codes.join(", ")),
                    ));
                }
            }
        }
        Ok(())
    }

    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The distinct values of a column, in order of first appearance.
    pub fn values(&self, column: usize) -> Vec<&str> {
        let mut seen: Vec<&str> = Vec::new();
        for (_, cells) in &self.rows {
            let v = cells.get(column).map_or("", String::as_str);
            if !v.is_empty() && !seen.contains(&v) {
                seen.push(v);
            }
        }
        seen
    }
}

fn export_column(dictionary: &Dictionary, name: &str) -> Option<ExportColumn> {
    if let Some(f) = dictionary
        .fields
        .iter()
        .position(|f| f.name == name && f.kind != "checkbox")
    {
        return Some(ExportColumn::Field(f));
    }
    if let Some((field, code)) = dictionary.checkbox_option(name) {
        let f = dictionary
            .fields
            .iter()
            .position(|x| x.name == field.name)?;
        return Some(ExportColumn::Checkbox(f, code.to_string()));
    }
    if SYSTEM_COLUMNS.contains(&name) {
        return Some(ExportColumn::System);
    }
    let form = name
        .strip_suffix("_complete")
        .or_else(|| name.strip_suffix("_timestamp"))?;
    dictionary
        .fields
        .iter()
        .any(|f| f.form == form)
        .then_some(ExportColumn::FormStatus)
}

/// The arm number of a longitudinal event's unique name (`visit_1_arm_2` → `2`).
pub fn arm_of(event: &str) -> Option<&str> {
    let (_, arm) = event.rsplit_once("_arm_")?;
    (!arm.is_empty() && arm.bytes().all(|b| b.is_ascii_digit())).then_some(arm)
}

/// The study's scores in a REDCap export, as a wide-form sheet: one row per record row
/// whose condition and rater the mapping knows, with the item fields' values.
pub fn redcap_sheet(
    dir: &Path,
    source: &RedcapSource,
    item_ids: &[&str],
) -> Result<Sheet, FileError> {
    let study_toml = dir.join(schema::raw::STUDY_FILE);
    let dictionary = Dictionary::read(&dir.join(&source.dictionary))?;
    let export = Export::read(&dir.join(&source.data), &dictionary)?;
    let key_error = |key: &str, rule: String| {
        FileError::invalid(
            &study_toml,
            Location::Key {
                path: format!("redcap.{key}"),
                line: None,
            },
            rule,
        )
    };
    let participant_field = source
        .participant
        .clone()
        .unwrap_or_else(|| dictionary.fields[0].name.clone());
    let participant = export.column(&participant_field).ok_or_else(|| {
        key_error(
            "participant",
            format!("the export has no column `{participant_field}`"),
        )
    })?;
    let condition = Key::new(&export, &source.condition, "condition", &key_error)?;
    let rater = Key::new(&export, &source.rater, "rater", &key_error)?;
    let items = item_columns(&export, &dictionary, source, item_ids, &key_error)?;
    let mut header: Vec<String> = SCORE_WIDE_KEY_COLUMNS
        .iter()
        .map(|c| c.to_string())
        .collect();
    header.extend(items.iter().map(|(item, _)| item.clone()));
    let mut rows = Vec::new();
    for (row, cells) in &export.rows {
        let values: Vec<String> = items
            .iter()
            .map(|(_, place)| place.value(cells, *row, &export))
            .collect::<Result<_, _>>()?;
        let (Some(c), Some(r)) = (condition.of(cells), rater.of(cells)) else {
            if let Some(k) = values.iter().position(|v| !v.is_empty()) {
                return Err(FileError::invalid(
                    &*export.file,
                    Location::cell(*row, items[k].1.column_name(&export)),
                    format!(
                        "a score in a row whose {} and {} study.toml's [redcap] does not map to a condition and a rater: add the row's event, arm or instance to redcap.condition and redcap.rater",
                        condition.describe(), rater.describe()
                    ),
                ));
            }
            continue;
        };
        let mut out = vec![
            cells.get(participant).cloned().unwrap_or_default(),
            c.to_string(),
            r.to_string(),
        ];
        out.extend(values);
        rows.push((*row, out));
    }
    Ok(Sheet {
        file: export.file.clone(),
        form: SheetForm::Wide,
        header_row: 1,
        title_rows: Vec::new(),
        header,
        rows,
        unreadable: BTreeMap::new(),
    })
}

/// Where a row's condition (or rater) comes from, and the map from its values.
struct Key<'a> {
    column: usize,
    arm: bool,
    spec: &'a RedcapKey,
}

impl<'a> Key<'a> {
    fn new(
        export: &Export,
        spec: &'a RedcapKey,
        name: &str,
        key_error: &dyn Fn(&str, String) -> FileError,
    ) -> Result<Key<'a>, FileError> {
        let column_name = match (spec.from, &spec.field) {
            (RedcapPlace::Event | RedcapPlace::Arm, None) => "redcap_event_name",
            (RedcapPlace::RepeatInstance, None) => "redcap_repeat_instance",
            (RedcapPlace::Field, Some(field)) => field.as_str(),
            (RedcapPlace::Field, None) => {
                return Err(key_error(
                    &format!("{name}.field"),
                    "`from = \"field\"` needs the field's name in `field`".into(),
                ))
            }
            (_, Some(_)) => {
                return Err(key_error(
                    &format!("{name}.field"),
                    "`field` is for `from = \"field\"` only".into(),
                ))
            }
        };
        let column = export.column(column_name).ok_or_else(|| {
            key_error(&format!("{name}.from"), format!("the export has no column `{column_name}` (is the project longitudinal, or the instrument repeating?)"))
        })?;
        let key = Key {
            column,
            arm: spec.from == RedcapPlace::Arm,
            spec,
        };
        if spec.map.is_empty() {
            return Err(key_error(
                &format!("{name}.map"),
                "the map is empty: say which values are which".into(),
            ));
        }
        Ok(key)
    }

    fn of<'c>(&self, cells: &'c [String]) -> Option<&'a str> {
        let value = cells.get(self.column).map_or("", String::as_str);
        let value = if self.arm { arm_of(value)? } else { value };
        self.spec.map.get(value).map(String::as_str)
    }

    fn describe(&self) -> String {
        match self.spec.from {
            RedcapPlace::Event => "event".into(),
            RedcapPlace::Arm => "arm".into(),
            RedcapPlace::RepeatInstance => "repeat instance".into(),
            RedcapPlace::Field => format!("field `{}`", self.spec.field.as_deref().unwrap_or("")),
        }
    }
}

/// Where an item's score is in a row: one column, or a checkbox's options.
enum ItemPlace {
    Column(usize),
    Checkbox {
        field: String,
        options: Vec<(usize, String)>,
    },
}

impl ItemPlace {
    fn column_name(&self, export: &Export) -> String {
        match self {
            ItemPlace::Column(j) => export.header[*j].clone(),
            ItemPlace::Checkbox { field, .. } => field.clone(),
        }
    }

    /// The score's text: empty where missing; a checkbox's one checked code.
    fn value(&self, cells: &[String], row: u64, export: &Export) -> Result<String, FileError> {
        let get = |j: usize| cells.get(j).map_or("", String::as_str);
        match self {
            ItemPlace::Column(j) => Ok(get(*j).to_string()),
            ItemPlace::Checkbox { field, options } => {
                let checked: Vec<&str> = options
                    .iter()
                    .filter(|(j, _)| get(*j) == "1")
                    .map(|(_, c)| c.as_str())
                    .collect();
                match checked.as_slice() {
                    [] => Ok(String::new()),
                    [one] => Ok(one.to_string()),
                    many => Err(FileError::invalid(
                        &*export.file,
                        Location::cell(row, field),
                        format!(
                            "{} options checked ({}): an item has one score",
                            many.len(),
                            many.join(", ")
                        ),
                    )),
                }
            }
        }
    }
}

/// The export's column (or checkbox options) of each of the study's items that it holds.
fn item_columns(
    export: &Export,
    dictionary: &Dictionary,
    source: &RedcapSource,
    item_ids: &[&str],
    key_error: &dyn Fn(&str, String) -> FileError,
) -> Result<Vec<(String, ItemPlace)>, FileError> {
    let field_of = |item: &str| -> String {
        source
            .items
            .iter()
            .find(|(_, i)| i.as_str() == item)
            .map_or(item.to_string(), |(f, _)| f.clone())
    };
    for (field, item) in &source.items {
        if !item_ids.contains(&item.as_str()) {
            return Err(key_error(
                &format!("items.{field}"),
                format!("`{item}` is not an item of the study's instruments"),
            ));
        }
        if dictionary.field(field).is_none() {
            return Err(key_error(
                &format!("items.{field}"),
                format!("`{field}` is not a field of the data dictionary"),
            ));
        }
    }
    let mut places = Vec::new();
    for item in item_ids {
        let field_name = field_of(item);
        let Some(field) = dictionary.field(&field_name) else {
            continue;
        };
        if !matches!(
            field.kind.as_str(),
            "radio" | "dropdown" | "text" | "checkbox" | "yesno" | "truefalse" | "calc" | "slider"
        ) {
            return Err(key_error(
                &format!("items.{field_name}"),
                format!(
                    "`{field_name}` is a `{}` field, which holds no score",
                    field.kind
                ),
            ));
        }
        let place = if field.kind == "checkbox" {
            let options = field
                .choices
                .iter()
                .filter_map(|c| {
                    export
                        .column(&format!("{field_name}___{c}"))
                        .map(|j| (j, c.clone()))
                })
                .collect();
            ItemPlace::Checkbox {
                field: field_name.clone(),
                options,
            }
        } else {
            match export.column(&field_name) {
                Some(j) => ItemPlace::Column(j),
                None => continue,
            }
        };
        places.push((item.to_string(), place));
    }
    if places.is_empty() {
        return Err(key_error(
            "items",
            "the export holds no field of the study's items: name each item's field in [redcap.items] (field = \"item\")".into(),
        ));
    }
    Ok(places)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DICTIONARY: &str = "\"Variable / Field Name\",\"Form Name\",\"Section Header\",\"Field Type\",\"Field Label\",\"Choices, Calculations, OR Slider Labels\"\n\
        record_id,scores,,text,Record,\n\
        rater,scores,,radio,Rater,\"1, live | 2, video\"\n\
        grasp,scores,,radio,Grasp,\"0, none | 1, partial | 2, full\"\n\
        pinch,scores,,checkbox,Pinch,\"0, none | 1, partial | 2, full\"\n";

    fn sheet(data: &str) -> Result<Sheet, FileError> {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("dictionary.csv"), DICTIONARY).unwrap();
        std::fs::write(dir.path().join("data.csv"), data).unwrap();
        let key = |from, field: Option<&str>, map: &[(&str, &str)]| RedcapKey {
            from,
            field: field.map(String::from),
            map: map
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        };
        let source = RedcapSource {
            data: "data.csv".into(),
            dictionary: "dictionary.csv".into(),
            participant: None,
            condition: key(RedcapPlace::Arm, None, &[("1", "C1"), ("2", "C2")]),
            rater: key(
                RedcapPlace::Field,
                Some("rater"),
                &[("1", "live"), ("2", "video")],
            ),
            items: BTreeMap::new(),
        };
        redcap_sheet(dir.path(), &source, &["grasp", "pinch"]).map(|s| Sheet {
            file: Arc::from(Path::new("data.csv")),
            ..s
        })
    }

    const HEADER: &str =
        "record_id,redcap_event_name,rater,grasp,pinch___0,pinch___1,pinch___2,scores_complete\n";

    #[test]
    fn unanswered_fields_are_missing_and_a_checkbox_gives_its_one_checked_code() {
        let s = sheet(&format!(
            "{HEADER}P01,visit_arm_1,1,2,0,0,1,2\nP01,visit_arm_1,2,,0,0,0,0\nP01,baseline_arm_3,,,0,0,0,0\n"
        ))
        .unwrap();
        assert_eq!(
            s.header,
            ["participant_id", "condition_id", "rater", "grasp", "pinch"]
        );
        // The third row's arm maps to no condition and holds no score: not a score row.
        assert_eq!(
            s.rows,
            [
                (
                    2,
                    ["P01", "C1", "live", "2", "2"].map(String::from).to_vec()
                ),
                (3, ["P01", "C1", "video", "", ""].map(String::from).to_vec()),
            ]
        );
    }

    #[test]
    fn two_checked_options_or_a_score_in_an_unmapped_row_are_refused() {
        let two = sheet(&format!("{HEADER}P01,visit_arm_1,1,2,0,1,1,2\n")).unwrap_err();
        assert!(
            two.to_string()
                .contains("row 2, column `pinch`: 2 options checked (1, 2)"),
            "{two}"
        );
        let unmapped = sheet(&format!("{HEADER}P01,visit_arm_3,1,2,0,0,0,2\n")).unwrap_err();
        assert!(
            unmapped
                .to_string()
                .contains("row 2, column `grasp`: a score in a row whose arm and field `rater`"),
            "{unmapped}"
        );
        let off = sheet(&format!("{HEADER}P01,visit_arm_1,1,3,0,0,0,2\n")).unwrap_err();
        assert!(
            off.to_string()
                .contains("`3` is not one of the field's choices"),
            "{off}"
        );
    }
}
