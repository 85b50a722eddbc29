//! A structural check of every MCAP record before the mcap crate parses it. mcap 0.26
//! (through binrw) reserves whatever a string, byte or map length prefix declares before
//! reading it, so a 41-byte file whose Header claims a 1.3 GB profile string reserves
//! 1.3 GB; and it trusts that records inside a chunk fit in the chunk. Both were found by
//! the `mcap` fuzz target (docs/fuzzing.md). Here every length prefix must fit in its
//! record and every record in its chunk; compressed chunks are decompressed (into at most
//! their declared size, itself bounded by the compressed size) and checked the same way.

use std::borrow::Cow;

const MAGIC_LEN: usize = 8;
/// An opcode and a u64 record length.
const RECORD_HEADER: usize = 9;
const FOOTER: u8 = 0x02;
const CHUNK: u8 = 0x06;
/// A chunk may declare at most this many times its compressed size (plus 1 MiB); zstd and
/// lz4 reach a few hundred on real take data.
const MAX_COMPRESSION_RATIO: usize = 1000;

/// The fields of a record body, in order (the MCAP specification, records section).
#[derive(Clone, Copy)]
enum Field {
    Fixed(usize),
    /// u32 length, then that many bytes.
    Str,
    /// u64 length, then that many bytes.
    Bytes64,
    /// u32 byte length, then entries of a string key and a string value.
    StringMap,
    /// u32 byte length, then entries of `n` bytes each.
    FixedEntries(usize),
}

use Field::*;

fn layout(opcode: u8) -> &'static [Field] {
    match opcode {
        0x01 => &[Str, Str],                                              // Header
        0x03 => &[Fixed(2), Str, Str, Str], // Schema (data: u32-prefixed)
        0x04 => &[Fixed(4), Str, Str, StringMap], // Channel
        0x06 => &[Fixed(28), Str, Bytes64], // Chunk
        0x07 => &[Fixed(2), FixedEntries(16)], // Message Index
        0x08 => &[Fixed(32), FixedEntries(10), Fixed(8), Str, Fixed(16)], // Chunk Index
        0x09 => &[Fixed(16), Str, Str, Bytes64, Fixed(4)], // Attachment
        0x0A => &[Fixed(40), Str, Str],     // Attachment Index
        0x0B => &[Fixed(42), FixedEntries(10)], // Statistics
        0x0C => &[Str, StringMap],          // Metadata
        0x0D => &[Fixed(16), Str],          // Metadata Index
        _ => &[], // Footer, Message, Summary Offset, Data End: fixed fields and a tail
    }
}

/// The first structural problem, with the byte offset of the record that has it.
pub fn record_problem(bytes: &[u8]) -> Option<(u64, String)> {
    records_problem(bytes, MAGIC_LEN, 0, true)
}

/// Walks the records of `bytes` from `at` to the footer or the end; `base` is the offset
/// of `bytes` in the file.
fn records_problem(
    bytes: &[u8],
    mut at: usize,
    base: usize,
    top_level: bool,
) -> Option<(u64, String)> {
    while at < bytes.len() {
        // mcap streams a chunk as it arrives, so even a chunk cut off by the end of the
        // file has its records parsed: a record must fit in the file, too.
        let Some((opcode, body)) = record(bytes, at) else {
            let container = if top_level { "file" } else { "chunk" };
            let rule = format!(
                "a record runs past the end of its {container} ({} bytes left); truncated?",
                bytes.len() - at
            );
            return Some(((base + at) as u64, rule));
        };
        let offset = base + at;
        if let Some(rule) = fields_problem(opcode, body) {
            return Some((offset as u64, rule));
        }
        if opcode == CHUNK {
            if let Some(problem) = chunk_problem(body, offset + RECORD_HEADER) {
                return Some(problem);
            }
        }
        if top_level && opcode == FOOTER {
            break;
        }
        at += RECORD_HEADER + body.len();
    }
    None
}

/// The opcode and body of the record at `at`, when it fits in `bytes`.
fn record(bytes: &[u8], at: usize) -> Option<(u8, &[u8])> {
    let header = bytes.get(at..at.checked_add(RECORD_HEADER)?)?;
    let len = usize::try_from(u64::from_le_bytes(header[1..].try_into().ok()?)).ok()?;
    let start = at + RECORD_HEADER;
    Some((header[0], bytes.get(start..start.checked_add(len)?)?))
}

fn u32_at(body: &[u8], at: usize) -> Option<usize> {
    let b = body.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes(b.try_into().ok()?) as usize)
}

fn u64_at(body: &[u8], at: usize) -> Option<usize> {
    let b = body.get(at..at.checked_add(8)?)?;
    usize::try_from(u64::from_le_bytes(b.try_into().ok()?)).ok()
}

/// Every length prefix of a record must fit in what is left of its body. Fixed fields
/// that run out are left to the mcap reader, which reports them without allocating.
fn fields_problem(opcode: u8, body: &[u8]) -> Option<String> {
    let mut at = 0;
    for (k, field) in layout(opcode).iter().enumerate() {
        let (prefix, len) = match field {
            Fixed(n) => {
                at += n;
                continue;
            }
            Str | StringMap | FixedEntries(_) => (4, u32_at(body, at)?),
            Bytes64 => (8, u64_at(body, at)?),
        };
        let left = body.len() - (at + prefix).min(body.len());
        if len > left {
            return Some(format!(
                "field {} of a record with opcode 0x{opcode:02x} declares {len} bytes, but only \
                 {left} are left in the record",
                k + 1
            ));
        }
        let content = &body[at + prefix..at + prefix + len];
        let entries_fit = match field {
            StringMap => string_map_fits(content),
            FixedEntries(n) => content.len().is_multiple_of(*n),
            _ => true,
        };
        if !entries_fit {
            return Some(format!(
                "field {} of a record with opcode 0x{opcode:02x} holds entries that do not fit in it",
                k + 1
            ));
        }
        at += prefix + len;
    }
    None
}

fn string_map_fits(mut map: &[u8]) -> bool {
    while !map.is_empty() {
        for _ in 0..2 {
            let Some(len) = u32_at(map, 0) else {
                return false;
            };
            match map.get(4..).filter(|rest| rest.len() >= len) {
                Some(rest) => map = &rest[len..],
                None => return false,
            }
        }
    }
    true
}

/// Chunk body: times and uncompressed size (u64 ×3), CRC (u32), the compression (a
/// string), then the records (u64-prefixed), compressed unless the compression is empty.
fn chunk_problem(body: &[u8], offset: usize) -> Option<(u64, String)> {
    let uncompressed_size = u64_at(body, 16)?;
    let compression_len = u32_at(body, 28)?;
    let compression = body.get(32..32 + compression_len)?;
    let records_at = 32 + compression_len + 8;
    let records = body.get(records_at..records_at + u64_at(body, records_at - 8)?)?;
    let chunk = (offset - RECORD_HEADER) as u64;
    let inner = match inflate(compression, records, uncompressed_size) {
        Ok(inner) => inner,
        Err(rule) => return Some((chunk, rule)),
    };
    records_problem(&inner, 0, offset + records_at, false).map(|(byte, rule)| {
        if compression.is_empty() {
            (byte, rule)
        } else {
            (
                chunk,
                format!("in the chunk's decompressed records: {rule}"),
            )
        }
    })
}

fn inflate<'a>(
    compression: &[u8],
    records: &'a [u8],
    size: usize,
) -> Result<Cow<'a, [u8]>, String> {
    if compression.is_empty() {
        return Ok(Cow::Borrowed(records));
    }
    let bound = records.len().saturating_mul(MAX_COMPRESSION_RATIO) + (1 << 20);
    if size > bound {
        return Err(format!(
            "the chunk declares {size} uncompressed bytes from {} compressed ones",
            records.len()
        ));
    }
    let inflated = match compression {
        b"zstd" => zstd::bulk::decompress(records, size).map_err(|e| e.to_string()),
        b"lz4" => lz4_frame(records, size),
        other => {
            return Err(format!(
                "unknown chunk compression `{}`",
                String::from_utf8_lossy(other)
            ))
        }
    };
    let inflated = inflated.map_err(|e| format!("the chunk does not decompress: {e}"))?;
    if inflated.len() != size {
        return Err(format!(
            "the chunk decompresses to {} bytes, not the {size} it declares",
            inflated.len()
        ));
    }
    Ok(Cow::Owned(inflated))
}

fn lz4_frame(records: &[u8], size: usize) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let decoder = lz4::Decoder::new(records).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    decoder
        .take(size as u64 + 1)
        .read_to_end(&mut out)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record_bytes(opcode: u8, body: &[u8]) -> Vec<u8> {
        let mut r = vec![opcode];
        r.extend((body.len() as u64).to_le_bytes());
        r.extend(body);
        r
    }

    fn file(records: &[u8]) -> Vec<u8> {
        let mut f = b"\x89MCAP0\r\n".to_vec();
        f.extend(records);
        f
    }

    fn string(s: &str) -> Vec<u8> {
        let mut b = (s.len() as u32).to_le_bytes().to_vec();
        b.extend(s.as_bytes());
        b
    }

    fn chunk(records: &[u8]) -> Vec<u8> {
        let mut body = vec![0u8; 28];
        body.extend(string(""));
        body.extend((records.len() as u64).to_le_bytes());
        body.extend(records);
        record_bytes(CHUNK, &body)
    }

    #[test]
    fn well_formed_records_pass() {
        let header = record_bytes(0x01, &[string("ros1"), string("datagrace")].concat());
        let message = record_bytes(0x05, &[0u8; 22]);
        let records = [header, chunk(&message), record_bytes(FOOTER, &[0u8; 20])].concat();
        let mut bytes = file(&records);
        assert_eq!(record_problem(&bytes), None);
        bytes.extend(b"\x89MCAP0\r\n");
        assert_eq!(record_problem(&bytes), None);
    }

    #[test]
    fn a_string_longer_than_its_record_is_refused_before_anything_is_reserved() {
        // The fuzzed 41-byte file: a Header whose profile claims 1.3 GB.
        let bytes =
            include_bytes!("../../ingest/tests/fixtures/fuzz/mcap_string_longer_than_record.mcap");
        let (byte, rule) = record_problem(bytes).unwrap();
        assert_eq!(byte, 8);
        assert!(rule.contains("declares 1297237586 bytes"), "{rule}");
    }

    #[test]
    fn a_record_longer_than_its_chunk_is_found_at_its_byte() {
        let mut inner = vec![0x05];
        inner.extend(1000u64.to_le_bytes());
        inner.extend([1, 2, 3]);
        let (byte, rule) = record_problem(&file(&chunk(&inner))).unwrap();
        assert_eq!(byte, 8 + 9 + 28 + 4 + 8);
        assert!(rule.contains("runs past the end of its chunk"), "{rule}");
    }

    #[test]
    fn a_chunk_cut_off_by_the_end_of_the_file_is_refused() {
        let mut bytes = file(&chunk(&record_bytes(0x05, &[0u8; 22])));
        bytes.truncate(bytes.len() - 5);
        let (byte, rule) = record_problem(&bytes).unwrap();
        assert_eq!(byte, 8);
        assert!(rule.contains("past the end of its file"), "{rule}");
    }

    #[test]
    fn a_chunk_claiming_gigabytes_from_a_few_bytes_is_refused() {
        let mut body = vec![0u8; 16];
        body.extend((4u64 << 30).to_le_bytes());
        body.extend([0u8; 4]);
        body.extend(string("zstd"));
        body.extend(3u64.to_le_bytes());
        body.extend([1, 2, 3]);
        let (_, rule) = record_problem(&file(&record_bytes(CHUNK, &body))).unwrap();
        assert!(
            rule.contains("uncompressed bytes from 3 compressed"),
            "{rule}"
        );
    }
}
