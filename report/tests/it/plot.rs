//! `datagrace plot`: a user's fROM as PNG and SVG, the same bytes every time.

use crate::common::shared_release;

#[test]
fn plots_are_png_and_svg_the_same_bytes_every_time() {
    let (tmp, built) = shared_release();
    let (a, b) = (tmp.path().join("plots-a"), tmp.path().join("plots-b"));
    let files = report::plot::plot_user(&built.dir, "P02-C3", &a).unwrap();
    report::plot::plot_user(&built.dir, "P02-C3", &b).unwrap();
    assert_eq!(
        files.len(),
        8,
        "two fROM slices, QC and kappa, each PNG and SVG"
    );
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        let name = f.file_name().unwrap();
        match f.extension().and_then(|e| e.to_str()) {
            Some("png") => assert!(bytes.starts_with(b"\x89PNG"), "{f:?}"),
            _ => assert!(String::from_utf8_lossy(&bytes).contains("<svg"), "{f:?}"),
        }
        assert_eq!(
            bytes,
            std::fs::read(b.join(name)).unwrap(),
            "{name:?} differs"
        );
    }
    let e = report::plot::plot_user(&built.dir, "P09-C1", &a).unwrap_err();
    assert!(e.to_string().contains("no user `P09-C1`"), "{e}");
}
