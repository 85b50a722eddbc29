//! README.md: a Hugging Face dataset card. YAML front matter names the licence and one
//! `configs` entry per table with its Parquet file, so `datasets.load_dataset(RELEASE_DIR,
//! "frames")` (and `load_dataset("parquet", data_files=…)`) read the release offline; the
//! body says what the release is and where its datasheet and Croissant metadata are.

use super::Content;
use schema::Table;
use std::fmt::Write;

pub fn render(c: &Content, version: &str) -> String {
    let info = &c.raw.study.study;
    let mut s = String::from("---\n");
    // Hugging Face's value for a licence the card does not name; datasheet.md says more.
    let license = c.raw.study.dataset.license.as_deref().unwrap_or("other");
    let _ = writeln!(s, "license: {}", yaml_text(&license.to_ascii_lowercase()));
    let _ = writeln!(s, "pretty_name: {}", yaml_text(&info.name));
    s.push_str("tags:\n- motion-capture\n- range-of-motion\n- rehabilitation\n- robotics\n");
    s.push_str("- caregiving\n- tabular\n");
    s.push_str("configs:\n");
    for table in Table::ALL {
        let _ = writeln!(
            s,
            "- config_name: {}\n  data_files: {}",
            table.name(),
            table.file_name()
        );
    }
    s.push_str("---\n\n");
    let _ = writeln!(s, "# {} {version}\n", info.name);
    if let Some(line) = super::datasheet::synthetic_line(&c.raw.study.dataset) {
        let _ = writeln!(s, "{line}\n");
    }
    let _ = writeln!(s, "{}\n", info.description.trim());
    let _ = writeln!(
        s,
        "{} users ({} frames), Θ_union of {} joint-space points, labels for every user at \
         every point. Each table below is a config (`datasets.load_dataset(path, \"frames\")`); \
         every column has a unit and a description in its Arrow field metadata.\n",
        c.takes.len(),
        c.frames(),
        c.labelling.union.len()
    );
    s.push_str("| config | what |\n|---|---|\n");
    for table in Table::ALL {
        let _ = writeln!(s, "| `{}` | {} |", table.name(), table.description());
    }
    s.push_str(
        "\nThe datasheet (Datasheets for Datasets) is `datasheet.md`; machine-readable \
         metadata is `croissant.json` (Croissant 1.0 with RAI); `manifest.json` and \
         `SHA256SUMS` hold every file's SHA-256 (`sha256sum -c SHA256SUMS`).\n",
    );
    s
}

/// A YAML scalar: quoted when plain text could be read as something else.
fn yaml_text(text: &str) -> String {
    let plain = !text.is_empty()
        && text
            .chars()
            .all(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_' | '.' | '(' | ')'))
        && !text.starts_with(' ');
    if plain {
        text.to_string()
    } else {
        serde_json::to_string(text).unwrap_or_default()
    }
}
