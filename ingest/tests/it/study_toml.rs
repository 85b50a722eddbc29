//! study.toml: the DataGRACE definition parses, and each broken rule is reported with the
//! key path where it is broken.

use ingest::study::{Effect, Motion, Study};
use std::path::Path;

const DATAGRACE: &str = include_str!("../../../ingest/recipes/datagrace/study.toml");

fn parse(text: &str) -> Result<Study, String> {
    Study::from_toml(text, Path::new("study.toml")).map_err(|e| e.to_string())
}

fn error_of(text: &str) -> String {
    parse(text).expect_err("the study should be refused")
}

#[test]
fn datagrace_has_four_conditions_as_the_paper_describes() {
    let study = parse(DATAGRACE).unwrap();
    let ids: Vec<_> = study.conditions.iter().map(|c| c.id.0.as_str()).collect();
    assert_eq!(ids, ["C1", "C2", "C3", "C4"]);
    assert!(study.conditions[0].bands.is_empty());
    let c3 = &study.conditions[2];
    assert_eq!(
        c3.effect_on(Motion::ShoulderInternalRotation),
        Some(Effect::Induces)
    );
    assert_eq!(
        c3.effect_on(Motion::ShoulderFlexion),
        Some(Effect::SeverelyLimits)
    );
    assert_eq!(c3.bands[1].to, "W1");
    let c4 = &study.conditions[3];
    assert!(c4.bands.iter().all(|b| b.to == "W2"));
    assert_eq!(
        c4.effect_on(Motion::ForearmSupination),
        Some(Effect::LimitsEndRange)
    );
}

#[test]
fn datagrace_instruments_have_the_spec_maxima() {
    let study = parse(DATAGRACE).unwrap();
    let maxima = |id: &str| -> Vec<u32> {
        let inst = study.instruments.iter().find(|i| i.id == id).unwrap();
        inst.subtests.iter().map(|s| s.max).collect()
    };
    assert_eq!(maxima("arat"), [18, 12, 9]);
    assert_eq!(maxima("fma_ue"), [36, 10, 14, 6]);
    assert_eq!(study.items().count(), 13 + 33);
    assert_eq!(study.markers.labels.len(), 27);
    assert_eq!(study.segment_of("RELB"), Some(schema::Bone::RUArm));
}

#[test]
fn an_unknown_key_is_named_with_its_path_and_line() {
    let text = DATAGRACE.replace(
        "{ from = \"U1\", to = \"W1\", strength = \"easy\", placement = \"behind\" }",
        "{ from = \"U1\", to = \"W1\", strength = \"easy\", placement = \"behind\", colour = \"red\" }",
    );
    let err = error_of(&text);
    assert!(err.contains("key `conditions[2].bands[1]"), "{err}");
    assert!(err.contains("unknown field `colour`"), "{err}");
    assert!(err.contains("(line "), "{err}");
}

#[test]
fn an_unknown_top_level_table_is_refused() {
    let err = error_of(&format!("{DATAGRACE}\n[extras]\nfoo = 1\n"));
    assert!(err.contains("unknown field `extras`"), "{err}");
}

#[test]
fn a_duplicate_condition_id_names_both_places() {
    let text = DATAGRACE.replace("id = \"C3\"", "id = \"C2\"");
    let err = error_of(&text);
    assert!(err.contains("key `conditions[2].id`"), "{err}");
    assert!(
        err.contains("duplicate condition id `C2` (first declared at conditions[1].id)"),
        "{err}"
    );
}

#[test]
fn a_subtest_max_that_is_not_its_items_sum_is_refused() {
    let text = DATAGRACE.replace("id = \"grip\"\nmax = 12", "id = \"grip\"\nmax = 11");
    let err = error_of(&text);
    assert!(
        err.contains("key `instruments[0].subtests[1].max`"),
        "{err}"
    );
    assert!(
        err.contains("declares max 11 but its 4 items' maxima sum to 12"),
        "{err}"
    );
}

#[test]
fn an_item_scale_override_changes_the_sum() {
    // Reflex items score 0 or 2; without the override they would still max at 2, so make
    // one of them 0-1 and the subtest no longer adds up.
    let text = DATAGRACE.replacen("scale = [0, 2] }", "scale = [0, 1] }", 1);
    let err = error_of(&text);
    assert!(
        err.contains("key `instruments[1].subtests[0].max`"),
        "{err}"
    );
}

#[test]
fn an_instrument_total_that_is_not_its_subtests_sum_is_refused() {
    let err = error_of(&DATAGRACE.replace("max = 66", "max = 60"));
    assert!(err.contains("key `instruments[1].max`"), "{err}");
}

#[test]
fn a_duplicate_item_id_is_refused() {
    let text = DATAGRACE.replace("{ id = \"arat_03\"", "{ id = \"arat_02\"");
    let err = error_of(&text);
    assert!(
        err.contains("key `instruments[0].subtests[0].items[2].id`"),
        "{err}"
    );
    assert!(err.contains("duplicate item id `arat_02`"), "{err}");
}

#[test]
fn a_marker_on_no_segment_is_refused() {
    let text = DATAGRACE.replace(
        "Chest = [\"C7\", \"T10\", \"RBAK\", \"CLAV\", \"STRN\"]",
        "Chest = [\"C7\", \"RBAK\", \"CLAV\", \"STRN\"]",
    );
    let err = error_of(&text);
    assert!(err.contains("key `markers.labels[5]`"), "{err}");
    assert!(err.contains("marker `T10` sits on no segment"), "{err}");
}

#[test]
fn a_segment_that_is_not_a_motive_bone_is_refused() {
    let text = DATAGRACE.replace("LHand = [\"LFIN\"]", "LPalm = [\"LFIN\"]");
    let err = error_of(&text);
    assert!(err.contains("markers.segments"), "{err}");
    assert!(err.contains("unknown bone `LPalm`"), "{err}");
}

#[test]
fn a_band_to_an_undeclared_anchor_is_refused() {
    let text = DATAGRACE.replacen("to = \"W2\"", "to = \"W3\"", 1);
    let err = error_of(&text);
    assert!(err.contains("key `conditions[3].bands[0].to`"), "{err}");
    assert!(err.contains("anchor `W3` is not declared"), "{err}");
}

#[test]
fn a_left_handed_alignment_is_refused() {
    let text = DATAGRACE.replace(
        "axes = [\"+Z\", \"+Y\", \"-X\"]",
        "axes = [\"+Z\", \"+Y\", \"+X\"]",
    );
    let err = error_of(&text);
    assert!(err.contains("kinematics.alignment.thorax.axes"), "{err}");
    assert!(err.contains("left-handed"), "{err}");
}

#[test]
fn a_required_marker_outside_the_set_is_refused() {
    let text = DATAGRACE.replace("required_markers = [\"C7\"", "required_markers = [\"C8\"");
    let err = error_of(&text);
    assert!(err.contains("key `release.required_markers[0]`"), "{err}");
}

#[test]
fn an_unknown_restriction_effect_is_refused() {
    let text = DATAGRACE.replacen("effect = \"limits\"", "effect = \"blocks\"", 1);
    let err = error_of(&text);
    assert!(err.contains("conditions[1].restricts[0].effect"), "{err}");
    assert!(err.contains("unknown variant `blocks`"), "{err}");
}

#[test]
fn a_toml_syntax_error_gives_its_line() {
    let err = error_of("[study\nname = 1\n");
    assert!(err.starts_with("study.toml: "), "{err}");
    assert!(err.contains("line 1"), "{err}");
}

#[test]
fn kinematics_from_markers_with_renamed_landmarks_parse_and_unknown_ones_are_refused() {
    use ingest::study::KinematicsSource;
    assert_eq!(
        parse(DATAGRACE).unwrap().kinematics.source,
        KinematicsSource::Bones
    );
    let markers = DATAGRACE.replace(
        "[kinematics]\nconvention = \"isb\"\n",
        "[kinematics]\nconvention = \"isb\"\nsource = \"markers\"\n\n[kinematics.landmarks]\nsho = \"RACR\"\n",
    );
    let study = parse(&markers).unwrap();
    assert_eq!(study.kinematics.source, KinematicsSource::Markers);
    let labels = study.kinematics.landmarks.labels(schema::Side::Right);
    assert_eq!(labels[4], "RACR");
    assert_eq!(labels[5], "RELB", "the others keep their defaults");
    let left = study.kinematics.landmarks.labels(schema::Side::Left);
    assert_eq!(
        left[4..],
        ["RACR", "LELB", "LWRA", "LWRB"],
        "the left arm's defaults"
    );
    let err = error_of(&markers.replace("sho = \"RACR\"", "acromion = \"RACR\""));
    assert!(err.contains("acromion"), "{err}");
}
