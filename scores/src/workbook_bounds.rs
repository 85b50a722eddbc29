//! A workbook's zip parts checked before calamine inflates them: none may declare more
//! than [`PART_MAX_BYTES`] or, past a mebibyte, a compression ratio over
//! [`RATIO_MAX`]:1 (a score sheet's XML deflates about 10:1; a zip bomb 1000:1), and none
//! may inflate past what it declares. The check streams each part through a counter, so
//! it costs one inflation in constant memory, and what calamine then holds is bounded by
//! the sheet's real content.

use ingest::{FileError, Location};
use std::io::Read;
use std::path::Path;

/// The most one part of a score-sheet workbook may inflate to.
pub const PART_MAX_BYTES: u64 = 256 << 20;
/// The highest compression ratio a part over a mebibyte may have.
pub const RATIO_MAX: u64 = 100;

/// Refuses a workbook whose parts are over the bounds, naming the file and the part.
pub fn check_workbook_parts(path: &Path) -> Result<(), FileError> {
    let refuse = |rule: String| FileError::invalid(path, Location::File, rule);
    let file = std::fs::File::open(path).map_err(|e| FileError::io(path, e))?;
    let mut archive = zip::ZipArchive::new(std::io::BufReader::new(file))
        .map_err(|e| refuse(format!("unreadable workbook: {e}")))?;
    for k in 0..archive.len() {
        let part = archive
            .by_index_raw(k)
            .map_err(|e| refuse(format!("unreadable workbook: {e}")))?;
        let name = part.name().map(|n| n.into_owned()).unwrap_or_default();
        let (declared, packed) = (part.size(), part.compressed_size());
        drop(part);
        if let Some(rule) = over_bounds(declared, packed) {
            return Err(refuse(format!(
                "part `{name}` inflates to {declared} bytes from {packed}: {rule}; a score \
                 sheet is never this large: this is a zip bomb or not a score sheet"
            )));
        }
        let inflated = archive
            .by_index(k)
            .and_then(|part| {
                let mut counted = 0u64;
                let mut buf = [0u8; 64 << 10];
                let mut limited = part.take(declared + 1);
                loop {
                    match limited.read(&mut buf)? {
                        0 => return Ok(counted),
                        n => counted += n as u64,
                    }
                }
            })
            .map_err(|e| refuse(format!("part `{name}` is unreadable: {e}")))?;
        if inflated > declared {
            return Err(refuse(format!(
                "part `{name}` inflates past the {declared} bytes it declares: the workbook \
                 is corrupt or built to exhaust memory"
            )));
        }
    }
    Ok(())
}

/// Which bound a part of `declared` bytes stored in `packed` breaks.
fn over_bounds(declared: u64, packed: u64) -> Option<String> {
    if declared > PART_MAX_BYTES {
        return Some(format!(
            "over the {PART_MAX_BYTES} bytes a workbook part may have"
        ));
    }
    let ratio = declared / packed.max(1);
    (declared > 1 << 20 && ratio > RATIO_MAX).then(|| {
        format!("a compression ratio of {ratio}:1, over the {RATIO_MAX}:1 a workbook part may have")
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    /// A zip of one part `name` holding `content`, deflated.
    fn zip_of(name: &str, content: &[u8]) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        let mut writer = zip::ZipWriter::new(&mut out);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        writer.start_file(name, options).unwrap();
        writer.write_all(content).unwrap();
        writer.finish().unwrap();
        out.into_inner()
    }

    fn check(bytes: &[u8]) -> Result<(), String> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("P03.xlsx");
        std::fs::write(&path, bytes).unwrap();
        check_workbook_parts(&path).map_err(|e| e.to_string())
    }

    #[test]
    fn a_part_that_deflates_like_a_bomb_is_refused_by_name() {
        let bomb = zip_of("xl/worksheets/sheet1.xml", &vec![b' '; 8 << 20]);
        let e = check(&bomb).unwrap_err();
        assert!(e.contains("P03.xlsx"), "{e}");
        assert!(
            e.contains("part `xl/worksheets/sheet1.xml` inflates to 8388608 bytes"),
            "{e}"
        );
        assert!(e.contains(":1, over the 100:1"), "{e}");
    }

    #[test]
    fn a_part_that_inflates_past_its_declared_size_is_refused() {
        let content = vec![b'x'; 4000];
        let mut bytes = zip_of("xl/sharedStrings.xml", &content);
        // Both the local header and the central directory say 4000; make them say 40.
        let declared = 4000u32.to_le_bytes();
        let at: Vec<usize> = (0..bytes.len() - 4)
            .filter(|&i| bytes[i..i + 4] == declared)
            .collect();
        assert_eq!(at.len(), 2, "the size appears once in each header");
        for i in at {
            bytes[i..i + 4].copy_from_slice(&40u32.to_le_bytes());
        }
        let e = check(&bytes).unwrap_err();
        assert!(e.contains("part `xl/sharedStrings.xml`"), "{e}");
    }

    #[test]
    fn bounds_leave_real_sheets_alone() {
        // A 40-item sheet of 2 000 rows: 2.4 MB of XML at about 12:1.
        assert_eq!(over_bounds(2_400_000, 200_000), None);
        // A small, very repetitive part: styles.xml of 300 kB at 150:1.
        assert_eq!(over_bounds(300_000, 2_000), None);
        assert!(over_bounds(PART_MAX_BYTES + 1, PART_MAX_BYTES).is_some());
    }
}
