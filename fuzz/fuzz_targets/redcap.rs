//! REDCap records exports: read against a data dictionary of the DataGRACE items (each a
//! radio field on its scale), mapped by event and repeat instance, then checked as a
//! sheet; or refused with an error. Never a panic.
#![no_main]

use datagrace_fuzz::{as_file, study};
use scores::redcap::redcap_sheet;
use ingest::study::{RedcapKey, RedcapPlace, RedcapSource};
use std::sync::OnceLock;

fn source() -> &'static RedcapSource {
    static SOURCE: OnceLock<RedcapSource> = OnceLock::new();
    SOURCE.get_or_init(|| {
        let mut dictionary = String::from(
            "Variable / Field Name,Form Name,Section Header,Field Type,Field Label,\"Choices, Calculations, OR Slider Labels\"\nrecord_id,scores,,text,Participant,\n",
        );
        for (instrument, _, item) in study().items() {
            let choices: Vec<String> = item.scale(instrument).iter().map(|s| format!("{s}, {s}")).collect();
            dictionary += &format!("{},scores,,radio,item,\"{}\"\n", item.id, choices.join(" | "));
        }
        let key = |from, map: &[(&str, &str)]| RedcapKey {
            from,
            field: None,
            map: map.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(),
        };
        RedcapSource {
            data: String::new(),
            dictionary: as_file("dictionary.csv", dictionary.as_bytes()).display().to_string(),
            participant: None,
            condition: key(RedcapPlace::Event, &[("c1_arm_1", "C1"), ("c2_arm_1", "C2"), ("c3_arm_1", "C3"), ("c4_arm_1", "C4")]),
            rater: key(RedcapPlace::RepeatInstance, &[("1", "live"), ("2", "video")]),
            items: Default::default(),
        }
    })
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let items: Vec<&str> = study().items().map(|(_, _, item)| item.id.as_str()).collect();
    let source = RedcapSource {
        data: as_file("data.csv", data).display().to_string(),
        ..source().clone()
    };
    if let Ok(sheet) = redcap_sheet(std::path::Path::new("/"), &source, &items) {
        let _ = scores::check_sheets([Ok(sheet)], study(), None);
    }
});
