//! `datagrace plot`: a user's fROM, QC and the release's kappa as SVG files, drawn by
//! the report's writer, the same bytes every time.

use crate::common::shared_release;

#[test]
fn plots_are_standalone_svg_with_their_numbers_the_same_bytes_every_time() {
    let (tmp, built) = shared_release();
    let (a, b) = (tmp.path().join("plots-a"), tmp.path().join("plots-b"));
    let files = report::plot::plot_user(&built.dir, "P02-C3", &a).unwrap();
    report::plot::plot_user(&built.dir, "P02-C3", &b).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "P02-C3_from_elevation_elbow_flexion.svg",
            "P02-C3_from_plane_of_elevation_elevation.svg",
            "P02-C3_qc.svg",
            "kappa.svg"
        ]
    );
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        assert!(text.starts_with("<?xml"), "{f:?}");
        assert!(text.contains("<style>svg {"), "{f:?} carries its style");
        assert_eq!(
            text,
            std::fs::read_to_string(b.join(f.file_name().unwrap())).unwrap()
        );
    }
    let slice = std::fs::read_to_string(&files[0]).unwrap();
    let desc = between(&slice, "<desc>", "</desc>");
    assert!(
        desc.contains("of 14400 cells inside (SVM decision &gt; 0)"),
        "{desc}"
    );
    assert!(
        slice.contains("data:image/png;base64,"),
        "the inside is one image"
    );
    let kappa = std::fs::read_to_string(&files[3]).unwrap();
    // The overall unweighted kappa of the release, as the agreement table holds it.
    let overall = built.kappa.expect("the release has a kappa");
    let desc = between(&kappa, "<desc>", "</desc>");
    assert!(
        desc.contains(&format!("all items {overall:.3}")),
        "{desc} lacks {overall:.3}"
    );
    let e = report::plot::plot_user(&built.dir, "P09-C1", &a).unwrap_err();
    assert!(e.to_string().contains("no user `P09-C1`"), "{e}");
}

fn between<'a>(text: &'a str, open: &str, close: &str) -> &'a str {
    let start = text.find(open).unwrap() + open.len();
    &text[start..start + text[start..].find(close).unwrap()]
}
