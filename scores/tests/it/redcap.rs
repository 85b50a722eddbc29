//! REDCap projects of the corpus (tests/corpus/redcap): the exports read with their data
//! dictionaries, and a value off its field's choices refused naming its cell.

use scores::redcap::{arm_of, Dictionary, Export};
use std::path::{Path, PathBuf};

fn corpus() -> PathBuf {
    let dir = std::env::var_os("DATAGRACE_CORPUS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/corpus"));
    assert!(
        dir.is_dir(),
        "corpus folder {} is missing; set DATAGRACE_CORPUS",
        dir.display()
    );
    dir
}

fn redcap(project: &str) -> (Dictionary, Export) {
    let dir = corpus().join("redcap").join(project);
    let dictionary = Dictionary::read(&dir.join("dictionary.csv")).unwrap();
    let export = Export::read(&dir.join("data.csv"), &dictionary).unwrap();
    (dictionary, export)
}

#[test]
fn a_longitudinal_redcap_export_reads_with_its_dictionary_events_and_arms() {
    let (dictionary, export) = redcap("longitudinal");
    assert_eq!(dictionary.fields[0].name, "study_id");
    let gym = dictionary.field("gym").unwrap();
    assert_eq!((gym.kind.as_str(), gym.choices.len()), ("checkbox", 5));
    // Every value of a radio, dropdown, yes/no or checkbox column is one of its choices
    // (Export::read checks), and the checkbox options are columns of their own.
    assert!(export.column("gym___4").is_some());
    let events = export.values(export.column("redcap_event_name").unwrap());
    assert!(
        events.contains(&"enrollment_arm_1") && events.contains(&"enrollment_arm_2"),
        "{events:?}"
    );
    let mut arms: Vec<&str> = events.iter().filter_map(|e| arm_of(e)).collect();
    arms.dedup();
    assert_eq!(arms, ["1", "2"]);
    let records = export.values(export.column("study_id").unwrap());
    assert_eq!(records, ["100", "220", "304"]);
}

#[test]
fn a_redcap_export_with_repeating_instruments_reads_its_instances() {
    let (_, export) = redcap("repeating");
    let instrument = export.column("redcap_repeat_instrument").unwrap();
    let instance = export.column("redcap_repeat_instance").unwrap();
    let bp: Vec<(&str, &str)> = export
        .rows
        .iter()
        .filter(|(_, cells)| cells[instrument] == "bp")
        .map(|(_, cells)| (cells[0].as_str(), cells[instance].as_str()))
        .collect();
    assert_eq!(bp, [("1", "1"), ("1", "2"), ("1", "3"), ("2", "1")]);
}

#[test]
fn a_redcap_value_off_its_fields_choices_is_refused_naming_the_cell() {
    let dir = tempfile::tempdir().unwrap();
    let source = corpus().join("redcap/repeating");
    let data = std::fs::read_to_string(source.join("data.csv")).unwrap();
    let edited = dir.path().join("data.csv");
    // Row 2's ethnicity: 1 (a choice) becomes 7 (none).
    std::fs::write(
        &edited,
        data.replacen("2010-10-14,8.9,1,", "2010-10-14,8.9,7,", 1),
    )
    .unwrap();
    let dictionary = Dictionary::read(&source.join("dictionary.csv")).unwrap();
    let e = Export::read(&edited, &dictionary).unwrap_err().to_string();
    assert!(
        e.contains("data.csv: row 2, column `ethnicity`: `7` is not one of the field's choices in the data dictionary (0, 1, 2)"),
        "{e}"
    );
}
