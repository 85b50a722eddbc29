//! Motive CSV exports, format versions 1.21–1.25 (docs/design.md §3). The file is read row by row;
//! columns are keyed by (Type, Name, component, axis) because names collide across types.
//!
//! Tolerated as Motive writes them: CRLF or LF, quoted ids, empty cells (occlusion),
//! trailing blank cells, a UTF-8 BOM, localised start times, the 1.21 layout without row
//! labels, the 1.25 Parent row, quality columns (Mean Marker Error, Error Per Marker,
//! Marker Quality), and a `Total Exported Frames` that disagrees with the rows (rows are
//! counted). Refused with a reason: other rotation types than Quaternion, Local coordinate
//! space, unknown length units, a malformed header, and any cell that is not a finite
//! number where one is expected.

mod tracks;

use super::lines::DelimitedLines;
use super::number::{parse_cell_bytes, Decimal};
use super::{LengthUnit, MarkerKind, MarkerTrack, RigidTrack, Take, TakeFormat};
use crate::{FileError, Location};
use rayon::prelude::*;
use std::io::Read;
use std::path::Path;
use tracks::{BlockRows, Tracks};

const SUPPORTED: [&str; 5] = ["1.21", "1.22", "1.23", "1.24", "1.25"];
const QUALITY_COMPONENTS: [&str; 3] = ["Mean Marker Error", "Error Per Marker", "Marker Quality"];

/// The header rows between the settings row and the axis row, by role.
struct Header {
    /// Line of the Type row, where column errors are reported.
    type_line: u64,
    types: Vec<String>,
    names: Vec<String>,
    parents: Option<Vec<String>>,
    components: Vec<String>,
    axes: Vec<String>,
}

/// What a run of columns holds.
enum ChannelKind {
    Rotation,
    Position,
    Quality,
}

impl ChannelKind {
    /// Cells per value: a quaternion, a point, a number.
    fn width(&self) -> usize {
        match self {
            ChannelKind::Rotation => 4,
            ChannelKind::Position => 3,
            ChannelKind::Quality => 1,
        }
    }
}

struct Channel {
    kind: ChannelKind,
    /// First column (0-based) of the run.
    first: usize,
    target: Target,
}

enum Target {
    Bone(usize),
    RigidBody(usize),
    Marker(usize),
    Ignored,
}

pub fn read_motive_csv(path: &Path) -> Result<Take, FileError> {
    read_motive(path, true)
}

/// `fast_rows` false sends every row through `parse_row`: the tests compare the two.
fn read_motive(path: &Path, fast_rows: bool) -> Result<Take, FileError> {
    let file = std::fs::File::open(path).map_err(|e| FileError::io(path, e))?;
    let file_bytes = file.metadata().map_err(|e| FileError::io(path, e))?.len();
    let mut lines = DelimitedLines::new(std::io::BufReader::with_capacity(1 << 20, file), b',');
    let advance = |lines: &mut DelimitedLines<_>| lines.advance().map_err(|e| e.at(path));

    if !advance(&mut lines)? {
        return Err(FileError::invalid(
            path,
            Location::File,
            "the file is empty",
        ));
    }
    let settings = Settings::parse(path, &lines.fields())?;
    let mut header_rows: Vec<(u64, Vec<String>)> = Vec::new();
    loop {
        if !advance(&mut lines)? {
            return Err(FileError::invalid(
                path,
                Location::Row(lines.line()),
                "the file ends inside the header, before the `Frame,Time` axis row: no frame \
                 data (truncated, or header only)",
            ));
        }
        if lines.is_blank() && header_rows.is_empty() {
            continue; // row 2
        }
        let cells = lines.fields();
        let is_axis_row = cells.first().map(String::as_str) == Some("Frame");
        header_rows.push((lines.line(), cells));
        if is_axis_row {
            break;
        }
        if header_rows.len() > 6 {
            return Err(FileError::invalid(
                path,
                Location::Row(lines.line()),
                "no `Frame,Time` axis row within the first 8 rows",
            ));
        }
    }
    let header = Header::from_rows(path, header_rows)?;
    let mut take = Take {
        path: path.to_path_buf(),
        format: TakeFormat::MotiveCsv {
            version: settings.version.clone(),
        },
        rate_hz: settings.rate_hz,
        declared_frames: settings.declared_frames,
        declared_unit: settings.unit,
        start_time: settings.start_time.clone(),
        frames: Vec::new(),
        times: Vec::new(),
        bones: Vec::new(),
        rigid_bodies: Vec::new(),
        markers: Vec::new(),
        quality_columns: 0,
        warnings: vec![],
        subject_arms: Default::default(),
    };
    let channels = header.channels(path, &mut take)?;
    let width = header.axes.len();
    let scale = settings.unit.to_mm();
    // A row takes at least `width` bytes, so a header's frame count cannot reserve more
    // memory than the file's size warrants.
    let expected_frames = settings
        .declared_frames
        .unwrap_or(0)
        .min(file_bytes / width.max(1) as u64);
    reserve_frames(&mut take, expected_frames as usize);

    let layout = RowLayout::new(&channels, width, scale, fast_rows);
    let first_line = lines.line() + 1;
    // Frame rows are read straight into blocks, past the header reader's buffer.
    let buffered = lines.into_inner();
    let carry = buffered.buffer().to_vec();
    read_rows(
        path,
        (carry, buffered.into_inner()),
        first_line,
        (&layout, &header),
        &mut Tracks::of(path, &header, &mut take, &channels)?,
    )?;
    if take.frames.is_empty() {
        return Err(FileError::invalid(
            path,
            Location::File,
            "the header is complete but there are no frame rows",
        ));
    }
    fill_missing_channels(&mut take);
    Ok(take)
}

/// Room for the frames the header declares, so that reading blocks never moves a track.
fn reserve_frames(take: &mut Take, frames: usize) {
    take.frames.reserve_exact(frames);
    take.times.reserve_exact(frames);
    for t in take.bones.iter_mut().chain(take.rigid_bodies.iter_mut()) {
        t.rotation.reserve_exact(frames);
        t.position.reserve_exact(frames);
    }
    for m in &mut take.markers {
        m.position.reserve_exact(frames);
    }
}

/// A bone or rigid body exported without rotation (or position) columns still gets one
/// NaN per frame, so every track has one value per frame.
fn fill_missing_channels(take: &mut Take) {
    let n = take.frames.len();
    for t in take.bones.iter_mut().chain(take.rigid_bodies.iter_mut()) {
        t.rotation.resize(n, [f64::NAN; 4]);
        t.position.resize(n, [f64::NAN; 3]);
    }
}

/// Frame rows are read in blocks of whole lines. Each batch of blocks is parsed in
/// parallel, straight into the tracks, while the next batch is read; blocks are committed
/// in file order, so the take is the same whatever the thread count, and the first error
/// in the file is the one reported.
fn read_rows<R: Read + Send>(
    path: &Path,
    (carry, reader): (Vec<u8>, R),
    first_line: u64,
    (layout, header): (&RowLayout, &Header),
    tracks: &mut Tracks,
) -> Result<(), FileError> {
    let mut blocks = Blocks::new(path, carry, reader);
    let mut batch = blocks.next_batch()?;
    let mut next_line = first_line;
    while !batch.is_empty() {
        let lines: Vec<usize> = batch.iter().map(|b| b.lines).collect();
        let mut shares = tracks.shares(&lines);
        let (results, next) = rayon::join(
            || {
                let parse =
                    |(block, out): (&Block, _)| parse_rows(path, &block.bytes, layout, header, out);
                batch
                    .par_iter()
                    .zip(shares.par_iter_mut())
                    .map(parse)
                    .collect::<Vec<_>>()
            },
            || blocks.next_batch(),
        );
        for (result, &n) in results.into_iter().zip(&lines) {
            result.map_err(|e| shift_rows(e, next_line - 1))?;
            next_line += n as u64;
        }
        let rows: Vec<usize> = shares.iter().map(BlockRows::rows).collect();
        tracks.commit(&lines, &rows);
        batch = next?;
    }
    Ok(())
}

/// `e`, found in a block whose lines were numbered from 1, at its row in the file: the
/// block's first line is only known once the blocks before it are parsed.
fn shift_rows(mut e: FileError, lines_before: u64) -> FileError {
    e.location = match e.location {
        Location::Row(row) => Location::Row(row + lines_before),
        Location::Cell { row, column } => Location::Cell {
            row: row + lines_before,
            column,
        },
        other => other,
    };
    e
}

/// Frame rows' bytes that end at a line end, and how many lines they hold.
struct Block {
    bytes: Vec<u8>,
    lines: usize,
}

/// The frame rows' bytes in blocks that end at a line end.
struct Blocks<'p, R> {
    path: &'p Path,
    reader: R,
    /// The start of a line that the last block cut.
    carry: Vec<u8>,
    /// Blocks grow from 64 KiB to `BLOCK_BYTES`, so that small takes stay cheap.
    block_bytes: usize,
    eof: bool,
}

const BLOCK_BYTES: usize = 256 << 10;

impl<'p, R: Read> Blocks<'p, R> {
    /// The blocks of `carry`, bytes already read from `reader`, then of `reader`.
    fn new(path: &'p Path, carry: Vec<u8>, reader: R) -> Self {
        Blocks {
            path,
            reader,
            carry,
            block_bytes: 64 << 10,
            eof: false,
        }
    }

    /// Two blocks per thread, or fewer at the end of the file (none after it).
    fn next_batch(&mut self) -> Result<Vec<Block>, FileError> {
        let batch = 2 * rayon::current_num_threads().max(1);
        let mut blocks = Vec::with_capacity(batch);
        while blocks.len() < batch && !self.eof {
            let mut block = std::mem::take(&mut self.carry);
            block.reserve(self.block_bytes);
            let n = (&mut self.reader)
                .take(self.block_bytes as u64)
                .read_to_end(&mut block)
                .map_err(|e| FileError::io(self.path, e))?;
            self.block_bytes = (2 * self.block_bytes).min(BLOCK_BYTES);
            self.eof = n == 0;
            if !self.eof {
                match memchr::memrchr(b'\n', &block) {
                    Some(i) => self.carry = block.split_off(i + 1),
                    None => {
                        self.carry = block; // a line longer than a block: read on
                        continue;
                    }
                }
            }
            if !block.is_empty() {
                let ends = memchr::memchr_iter(b'\n', &block).count();
                let lines = ends + usize::from(!block.ends_with(b"\n"));
                blocks.push(Block {
                    bytes: block,
                    lines,
                });
            }
        }
        Ok(blocks)
    }
}

/// Which cells of a frame row hold values, in channel order.
struct RowLayout {
    width: usize,
    /// (first column, number of values) per channel.
    spans: Vec<(usize, usize)>,
    scale: f64,
    /// Rows may be read by `fast_row` (the tests turn it off to compare the two readers).
    fast_rows: bool,
}

impl RowLayout {
    fn new(channels: &[Channel], width: usize, scale: f64, fast_rows: bool) -> RowLayout {
        let spans: Vec<(usize, usize)> =
            channels.iter().map(|c| (c.first, c.kind.width())).collect();
        let within = spans
            .iter()
            .all(|&(first, n)| first >= 2 && first + n <= width);
        RowLayout {
            width,
            spans,
            scale,
            fast_rows: fast_rows && within,
        }
    }
}

/// The byte range of cell `j` (at most `cuts.len()`) of a line whose commas are at `cuts`.
fn cell_bounds(line: &[u8], cuts: &[usize], j: usize) -> (usize, usize) {
    let start = if j == 0 { 0 } else { cuts[j - 1] + 1 };
    (start, cuts.get(j).copied().unwrap_or(line.len()))
}

fn trim_ascii(b: &[u8]) -> &[u8] {
    match (b.first(), b.last()) {
        (Some(f), Some(l)) if f.is_ascii_whitespace() || l.is_ascii_whitespace() => b.trim_ascii(),
        _ => b,
    }
}

/// The cells of one frame row: byte ranges of the line, or unquoted copies when the line
/// holds quotes (Motive never quotes frame rows, but a hand-edited file may).
enum Cells<'a> {
    Plain { line: &'a [u8], cuts: &'a [usize] },
    Quoted(&'a [String]),
}

impl Cells<'_> {
    fn len(&self) -> usize {
        match self {
            Cells::Plain { cuts, .. } => cuts.len() + 1,
            Cells::Quoted(cells) => cells.len(),
        }
    }

    fn get(&self, j: usize) -> &[u8] {
        match self {
            Cells::Quoted(cells) => cells.get(j).map_or(&[][..], |c| trim_ascii(c.as_bytes())),
            Cells::Plain { line, cuts } => {
                if j > cuts.len() {
                    return &[];
                }
                let (start, end) = cell_bounds(line, cuts, j);
                trim_ascii(&line[start..end])
            }
        }
    }

    fn text(&self, j: usize) -> String {
        clip(&String::from_utf8_lossy(self.get(j)))
    }
}

/// The frame rows of `block`, its lines numbered from 1, into `rows`.
fn parse_rows(
    path: &Path,
    block: &[u8],
    layout: &RowLayout,
    header: &Header,
    rows: &mut BlockRows,
) -> Result<(), FileError> {
    let mut cuts: Vec<usize> = Vec::with_capacity(layout.width + 1);
    let mut quoted: Vec<String>;
    let mut start = 0;
    let ends =
        memchr::memchr_iter(b'\n', block).chain((!block.ends_with(b"\n")).then_some(block.len()));
    for (end, line_no) in ends.zip(1..) {
        let raw_line = &block[start..end];
        start = end + 1;
        let line = raw_line.strip_suffix(b"\r").unwrap_or(raw_line);
        let starts_with_data = line.first().is_some_and(u8::is_ascii_digit);
        if !starts_with_data && line.iter().all(|&b| b == b',' || b.is_ascii_whitespace()) {
            continue;
        }
        let cells = if find_commas(line, &mut cuts) {
            quoted = super::lines::split_quoted(&String::from_utf8_lossy(line), b',');
            Cells::Quoted(&quoted)
        } else {
            if layout.fast_rows && fast_row(line, &mut cuts, layout, rows) {
                continue;
            }
            Cells::Plain { line, cuts: &cuts }
        };
        parse_row(path, &cells, line_no, layout, header, rows)?;
    }
    Ok(())
}

/// The positions of the commas in `line`, into `cuts`, and whether the line holds a quote
/// (then the commas do not all separate cells). Bytes are compared 32 at a time (AVX2) or
/// eight at a time (SWAR) into masks whose set bits are then read off: much cheaper than
/// a search per comma when cells are a few bytes long.
fn find_commas(line: &[u8], cuts: &mut Vec<usize>) -> bool {
    cuts.clear();
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { find_commas_avx2(line, cuts) };
    }
    find_commas_from(line, 0, cuts, false)
}

/// `find_commas` over whole 32-byte blocks, then `find_commas_from` over the rest.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn find_commas_avx2(line: &[u8], cuts: &mut Vec<usize>) -> bool {
    use std::arch::x86_64::*;
    let (comma, quote) = (_mm256_set1_epi8(b',' as i8), _mm256_set1_epi8(b'"' as i8));
    let mut quotes = 0;
    let blocks = line.len() / 32;
    for b in 0..blocks {
        // SAFETY: 32·b + 32 ≤ line.len().
        let v = unsafe { _mm256_loadu_si256(line.as_ptr().add(32 * b) as *const __m256i) };
        let mut commas = _mm256_movemask_epi8(_mm256_cmpeq_epi8(v, comma)) as u32;
        quotes |= _mm256_movemask_epi8(_mm256_cmpeq_epi8(v, quote));
        while commas != 0 {
            cuts.push(32 * b + commas.trailing_zeros() as usize);
            commas &= commas - 1;
        }
    }
    find_commas_from(line, 32 * blocks, cuts, quotes != 0)
}

/// `find_commas` from byte `start` on, eight bytes at a time; `quoted` if a quote was seen
/// before it.
fn find_commas_from(line: &[u8], start: usize, cuts: &mut Vec<usize>, quoted: bool) -> bool {
    let mut quotes = u64::from(quoted);
    let mut words = line[start..].chunks_exact(8);
    for (k, word) in (&mut words).enumerate() {
        let word = u64::from_le_bytes(word.try_into().expect("8 bytes"));
        let mut commas = byte_mask(word, b',');
        quotes |= byte_mask(word, b'"');
        while commas != 0 {
            cuts.push(start + 8 * k + commas.trailing_zeros() as usize / 8);
            commas &= commas - 1;
        }
    }
    let base = line.len() - words.remainder().len();
    for (i, &b) in words.remainder().iter().enumerate() {
        match b {
            b',' => cuts.push(base + i),
            b'"' => quotes = 1,
            _ => {}
        }
    }
    quotes != 0
}

/// The high bit of each byte of `word` (first byte lowest) set where that byte is `byte`.
/// Exact for every byte: each is tested on its low seven bits first, so no carry crosses
/// into the next (the compiler's code for a 16-byte compare loop is far slower).
#[inline(always)]
fn byte_mask(word: u64, byte: u8) -> u64 {
    const LOW7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    let zero_where_equal = word ^ (u64::from(byte) * 0x0101_0101_0101_0101);
    !(((zero_where_equal & LOW7) + LOW7) | zero_where_equal) & !LOW7
}

/// An unquoted frame row as Motive writes it — every cell a plain decimal or empty, no
/// more cells than the header's and no fewer — written to `rows`. Anything else returns
/// false having stored nothing, and the row goes to `parse_row`, which checks every rule
/// and names the one broken; on a row both accept they store the same values. The cells
/// are found first (`cuts`, the commas) so that each is read independently of the others;
/// the line's end is put after the commas while the row is read, so that cell j lies
/// between edges j − 1 and j.
fn fast_row(line: &[u8], cuts: &mut Vec<usize>, layout: &RowLayout, rows: &mut BlockRows) -> bool {
    let width = layout.width;
    if cuts.len() + 1 < width
        || cuts.len() >= width && line[cuts[width - 1]..].iter().any(|&c| c != b',')
    {
        return false;
    }
    cuts.push(line.len());
    let stored = fast_cells(line, cuts, layout, rows);
    cuts.pop();
    stored
}

/// `fast_row` on the cells between `edges` (the commas, then the line's end).
fn fast_cells(line: &[u8], edges: &[usize], layout: &RowLayout, rows: &mut BlockRows) -> bool {
    let Some(frame) = frame_number(&line[..edges[0]]) else {
        return false;
    };
    let Some([time]) = fast_values::<1>(line, edges, 1).filter(|[t]| !t.is_nan()) else {
        return false;
    };
    rows.push_row(frame, time, |c| {
        let (first, n) = layout.spans[c];
        match n {
            4 => fast_values::<4>(line, edges, first),
            3 => fast_values::<3>(line, edges, first).map(|[x, y, z]| {
                let s = layout.scale;
                [x * s, y * s, z * s, f64::NAN]
            }),
            _ => (first..first + n)
                .try_for_each(|j| fast_values::<1>(line, edges, j).map(drop))
                .map(|()| [f64::NAN; 4]),
        }
    })
}

/// The `N` values of the cells from `first` on (between `edges[first − 1]` and
/// `edges[first + N − 1]`), all present or all missing (NaN); `None` when only
/// `parse_row` can judge them.
#[inline(always)]
fn fast_values<const N: usize>(line: &[u8], edges: &[usize], first: usize) -> Option<[f64; N]> {
    let edges = &edges[first - 1..first + N];
    let mut digits = [Decimal::exact(f64::NAN); N];
    let mut present = 0;
    for (k, slot) in digits.iter_mut().enumerate() {
        let start = edges[k] + 1;
        if let Some(d) = fast_number((&line[start..], edges[k + 1] - start))? {
            *slot = d;
            present += 1;
        }
    }
    let (mantissas, scales) = (digits.map(|d| d.mantissa), digits.map(|d| d.scale));
    (present == 0 || present == N).then(|| std::array::from_fn(|k| mantissas[k] / scales[k]))
}

/// A frame number as Motive writes it: digits, optionally after a minus.
fn frame_number(cell: &[u8]) -> Option<i64> {
    let digits = cell.strip_prefix(b"-").unwrap_or(cell);
    if digits.is_empty() || digits.len() > 18 || !digits.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let value = digits
        .iter()
        .fold(0i64, |v, &c| v * 10 + i64::from(c - b'0'));
    Some(if digits.len() < cell.len() {
        -value
    } else {
        value
    })
}

/// A cell that `number::parse_plain_decimal` reads (`Some(None)` if empty).
#[inline(always)]
fn fast_number((from, len): (&[u8], usize)) -> Option<Option<Decimal>> {
    if len == 0 {
        return Some(None);
    }
    super::number::motive_cell(from, len)
        .or_else(|| super::number::parse_plain_decimal(&from[..len]).map(Decimal::exact))
        .map(Some)
}

fn parse_row(
    path: &Path,
    cells: &Cells,
    line_no: u64,
    layout: &RowLayout,
    header: &Header,
    rows: &mut BlockRows,
) -> Result<(), FileError> {
    let row_error = |rule: String| FileError::invalid(path, Location::Row(line_no), rule);
    let cell_error = |j: usize, rule: String| {
        FileError::invalid(path, Location::cell(line_no, header.describe(j)), rule)
    };
    let count = cells.len();
    if count < layout.width {
        return Err(row_error(format!(
            "the row has {count} cells but the header has {} (truncated row?)",
            layout.width
        )));
    }
    if let Some(j) = (layout.width..count).find(|&j| !cells.get(j).is_empty()) {
        return Err(row_error(format!(
            "cell {} holds `{}` beyond the {} columns of the header",
            j + 1,
            cells.text(j),
            layout.width
        )));
    }
    let frame = std::str::from_utf8(cells.get(0))
        .ok()
        .and_then(|f| f.parse::<i64>().ok())
        .ok_or_else(|| {
            cell_error(
                0,
                format!("`{}` is not a frame number (an integer)", cells.text(0)),
            )
        })?;
    let time = parse_cell_bytes(cells.get(1))
        .and_then(|t| t.ok_or_else(|| "the time is empty".to_string()))
        .map_err(|rule| cell_error(1, rule))?;
    // Parse the whole row before storing any of it, so a failed row leaves no trace.
    let mut parsed = [f64::NAN; 4];
    let mut row = Vec::with_capacity(layout.spans.len());
    for &(first, n) in &layout.spans {
        let mut present = 0;
        for (k, j) in (first..first + n).enumerate() {
            let v = parse_cell_bytes(cells.get(j)).map_err(|rule| cell_error(j, rule))?;
            present += usize::from(v.is_some());
            parsed[k] = v.unwrap_or(f64::NAN);
        }
        if present != 0 && present != n {
            return Err(cell_error(
                first,
                format!("{present} of the {n} cells of this value are filled; all or none must be"),
            ));
        }
        row.push(if present == 0 { [f64::NAN; 4] } else { parsed });
    }
    let scale = |[x, y, z, w]: [f64; 4], n| match n {
        3 => [x * layout.scale, y * layout.scale, z * layout.scale, w],
        _ => [x, y, z, w],
    };
    rows.push_row(frame, time, |c| Some(scale(row[c], layout.spans[c].1)));
    Ok(())
}

fn clip(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

/// The first row: `key,value,…` pairs.
struct Settings {
    version: String,
    rate_hz: f64,
    declared_frames: Option<u64>,
    unit: LengthUnit,
    start_time: Option<String>,
}

impl Settings {
    fn parse(path: &Path, cells: &[String]) -> Result<Settings, FileError> {
        let cells: Vec<&str> = cells.iter().map(String::as_str).collect();
        let at = |key: &str| -> Option<(usize, &str)> {
            cells
                .iter()
                .position(|c| *c == key)
                .map(|i| (i, cells.get(i + 1).copied().unwrap_or("")))
        };
        let bad = |i: usize, rule: String| {
            FileError::invalid(
                path,
                Location::Cell {
                    row: 1,
                    column: format!("#{}", i + 2),
                },
                rule,
            )
        };
        if cells.first() != Some(&"Format Version") {
            return Err(FileError::invalid(
                path,
                Location::cell(1, "#1"),
                format!(
                    "not a Motive CSV export: the first cell is `{}`, not `Format Version`",
                    clip(cells.first().unwrap_or(&""))
                ),
            ));
        }
        let version = cells.get(1).copied().unwrap_or("").to_string();
        if !SUPPORTED.contains(&version.as_str()) {
            return Err(bad(
                0,
                format!(
                    "Format Version `{}` is not supported (1.21–1.25)",
                    clip(&version)
                ),
            ));
        }
        let (rate_at, rate) = at("Export Frame Rate")
            .or_else(|| at("Capture Frame Rate"))
            .ok_or_else(|| {
                bad(
                    0,
                    "no `Export Frame Rate` or `Capture Frame Rate` setting".into(),
                )
            })?;
        let rate_hz: f64 = rate
            .parse()
            .ok()
            .filter(|r: &f64| r.is_finite() && *r > 0.0)
            .ok_or_else(|| {
                bad(
                    rate_at,
                    format!("frame rate `{}` is not a positive number", clip(rate)),
                )
            })?;
        let declared_frames = at("Total Exported Frames").and_then(|(_, v)| v.parse().ok());
        if let Some((i, rotation)) = at("Rotation Type") {
            if rotation != "Quaternion" {
                return Err(bad(
                    i,
                    format!("Rotation Type `{}` is not supported: re-export from Motive with Rotation Type Quaternion", clip(rotation)),
                ));
            }
        }
        if let Some((i, space)) = at("Coordinate Space") {
            if space != "Global" {
                return Err(bad(
                    i,
                    format!(
                        "Coordinate Space `{}` is not supported: bones would be relative to their parents; re-export in Global space",
                        clip(space)
                    ),
                ));
            }
        }
        let (unit_at, unit) =
            at("Length Units").ok_or_else(|| bad(0, "no `Length Units` setting".into()))?;
        let unit = LengthUnit::parse(unit).ok_or_else(|| {
            bad(
                unit_at,
                format!(
                    "Length Units `{}` is not one of Meters, Centimeters, Millimeters",
                    clip(unit)
                ),
            )
        })?;
        Ok(Settings {
            version,
            rate_hz,
            declared_frames,
            unit,
            start_time: at("Capture Start Time").map(|(_, v)| v.to_string()),
        })
    }
}

impl Header {
    /// Header rows are Type, Name, ID, optionally Parent (1.25), then the component row
    /// (Rotation/Position), then the axis row. Motive labels them in column 2 from 1.22 on;
    /// 1.21 leaves the labels empty, so rows are also recognised by position.
    fn from_rows(path: &Path, rows: Vec<(u64, Vec<String>)>) -> Result<Header, FileError> {
        let (axis_line, axes) = rows.last().cloned().unwrap_or_default();
        let rest = &rows[..rows.len() - 1];
        let roles: &[&str] = match rest.len() {
            4 => &["Type", "Name", "ID", ""],
            5 => &["Type", "Name", "ID", "Parent", ""],
            n => {
                return Err(FileError::invalid(
                    path,
                    Location::Row(axis_line),
                    format!("expected 4 or 5 header rows (Type, Name, ID, [Parent,] Rotation/Position) before the axis row, found {n}"),
                ))
            }
        };
        for ((line, cells), role) in rest.iter().zip(roles) {
            let label = cells.get(1).map(String::as_str).unwrap_or("");
            if !label.is_empty() && label != *role {
                return Err(FileError::invalid(
                    path,
                    Location::cell(*line, "#2"),
                    format!(
                        "expected the `{role}` header row here, found `{}`",
                        clip(label)
                    ),
                ));
            }
            if cells.len() > axes.len() && cells[axes.len()..].iter().any(|c| !c.is_empty()) {
                return Err(FileError::invalid(
                    path,
                    Location::Row(*line),
                    format!(
                        "this header row is wider than the axis row ({} columns)",
                        axes.len()
                    ),
                ));
            }
        }
        if axes.get(1).is_none_or(|t| !t.starts_with("Time")) {
            return Err(FileError::invalid(
                path,
                Location::cell(axis_line, "#2"),
                "the axis row must start `Frame,Time`",
            ));
        }
        let row = |k: usize| {
            let mut cells = rest[k].1.clone();
            cells.resize(axes.len(), String::new());
            cells
        };
        Ok(Header {
            type_line: rest[0].0,
            types: row(0),
            names: row(1),
            parents: (rest.len() == 5).then(|| row(3)),
            components: row(rest.len() - 1),
            axes,
        })
    }

    fn describe(&self, j: usize) -> String {
        match j {
            0 => "#1 Frame".into(),
            1 => "#2 Time".into(),
            _ => format!(
                "#{} {} {} {} {}",
                j + 1,
                self.types[j],
                self.names[j],
                self.components[j],
                self.axes[j]
            ),
        }
    }

    /// Groups the columns into channels and creates the take's tracks.
    fn channels(&self, path: &Path, take: &mut Take) -> Result<Vec<Channel>, FileError> {
        let mut channels = Vec::new();
        let mut seen: Vec<(String, String, String)> = Vec::new();
        let mut j = 2;
        while j < self.axes.len() {
            let key = (
                self.types[j].clone(),
                self.names[j].clone(),
                self.components[j].clone(),
            );
            let run = (j..self.axes.len())
                .take_while(|&k| {
                    (&self.types[k], &self.names[k], &self.components[k])
                        == (&key.0, &key.1, &key.2)
                })
                .count();
            let bad = |rule: String| {
                FileError::invalid(path, Location::cell(self.type_line, self.describe(j)), rule)
            };
            if key.0.is_empty() && key.1.is_empty() && self.axes[j].is_empty() {
                j += 1; // a trailing blank column
                continue;
            }
            if seen.contains(&key) {
                return Err(bad(format!(
                    "{} `{}` {} appears twice",
                    key.0, key.1, key.2
                )));
            }
            seen.push(key.clone());
            let axes: Vec<&str> = self.axes[j..j + run].iter().map(String::as_str).collect();
            let (kind, width) = match key.2.as_str() {
                "Rotation" if axes.starts_with(&["X", "Y", "Z", "W"]) => (ChannelKind::Rotation, 4),
                "Rotation" => {
                    return Err(bad(format!(
                        "rotation columns {axes:?} are not a quaternion X,Y,Z,W; re-export with Rotation Type Quaternion"
                    )))
                }
                "Position" if axes.starts_with(&["X", "Y", "Z"]) => (ChannelKind::Position, 3),
                "Position" => return Err(bad(format!("position columns {axes:?} are not X,Y,Z"))),
                c if QUALITY_COMPONENTS.contains(&c) => (ChannelKind::Quality, 1),
                c => return Err(bad(format!("unknown column kind `{}`", clip(c)))),
            };
            let parent = self
                .parents
                .as_ref()
                .map(|p| p[j].clone())
                .filter(|p| !p.is_empty());
            let target = self.target(path, j, &key, &kind, parent, take)?;
            if matches!(kind, ChannelKind::Quality) {
                take.quality_columns += 1;
            }
            channels.push(Channel {
                kind,
                first: j,
                target,
            });
            // Quality and other single columns stand alone even when names repeat.
            j += width.min(run).max(1);
        }
        Ok(channels)
    }

    fn target(
        &self,
        path: &Path,
        j: usize,
        (ty, name, _): &(String, String, String),
        kind: &ChannelKind,
        parent: Option<String>,
        take: &mut Take,
    ) -> Result<Target, FileError> {
        if matches!(kind, ChannelKind::Quality) {
            return Ok(Target::Ignored);
        }
        let (asset, label) = match name.split_once(':') {
            Some((a, l)) => (Some(a.to_string()), l.to_string()),
            None => (None, name.clone()),
        };
        let rigid = |tracks: &mut Vec<RigidTrack>| {
            let asset = asset.clone().unwrap_or_else(|| name.clone());
            let bone_name = label.clone();
            let i = tracks
                .iter()
                .position(|t| t.asset == asset && t.name == bone_name)
                .unwrap_or_else(|| {
                    tracks.push(RigidTrack {
                        asset,
                        name: bone_name,
                        parent: parent.clone(),
                        rotation: Vec::new(),
                        position: Vec::new(),
                    });
                    tracks.len() - 1
                });
            i
        };
        let marker_kind = match ty.as_str() {
            "Bone" => return Ok(Target::Bone(rigid(&mut take.bones))),
            "Rigid Body" => return Ok(Target::RigidBody(rigid(&mut take.rigid_bodies))),
            "Bone Marker" => MarkerKind::BoneMarker,
            "Rigid Body Marker" => MarkerKind::RigidBodyMarker,
            "Marker" if name.starts_with("Unlabeled") => MarkerKind::Unlabeled,
            "Marker" => MarkerKind::Labeled,
            other => {
                return Err(FileError::invalid(
                    path,
                    Location::cell(self.type_line, self.describe(j)),
                    format!("unknown column type `{}`", clip(other)),
                ))
            }
        };
        if !matches!(kind, ChannelKind::Position) {
            return Err(FileError::invalid(
                path,
                Location::cell(self.type_line, self.describe(j)),
                "a marker column must be a position",
            ));
        }
        let (asset, label) = if marker_kind == MarkerKind::Unlabeled {
            (None, name.clone())
        } else {
            (asset, label)
        };
        take.markers.push(MarkerTrack {
            asset,
            label,
            kind: marker_kind,
            position: Vec::new(),
        });
        Ok(Target::Marker(take.markers.len() - 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn corpus() -> PathBuf {
        std::env::var_os("DATAGRACE_CORPUS")
            .map(PathBuf::from)
            .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/corpus"))
    }

    /// Both ways of reading a file, as text (Debug shows NaN as NaN, errors in full).
    fn both(path: &Path) -> (String, String) {
        (
            format!("{:?}", read_motive(path, true)),
            format!("{:?}", read_motive(path, false)),
        )
    }

    /// A corpus export's lines, to edit, and its size in bytes.
    fn corpus_lines(name: &str) -> (Vec<String>, usize) {
        let text =
            std::fs::read_to_string(corpus().join(name)).expect("the corpus (DATAGRACE_CORPUS)");
        (text.lines().map(str::to_string).collect(), text.len())
    }

    /// `lines` written to `name` in `dir`.
    fn write_lines(dir: &tempfile::TempDir, name: &str, lines: &[String]) -> PathBuf {
        let path = dir.path().join(name);
        std::fs::write(&path, lines.join("\n")).unwrap();
        path
    }

    #[test]
    fn the_fast_row_reader_reads_what_the_checked_one_reads() {
        let mut exports: Vec<PathBuf> = std::fs::read_dir(corpus())
            .expect("the corpus (DATAGRACE_CORPUS)")
            .map(|e| e.unwrap().path())
            .filter(|p| {
                let name = p.file_name().unwrap().to_string_lossy();
                name.starts_with("motive") && name.ends_with(".csv")
            })
            .collect();
        exports.sort();
        assert!(exports.len() >= 3, "{exports:?}");
        for path in &exports {
            let (fast, checked) = both(path);
            assert!(fast.starts_with("Ok("), "{}: {fast:.300}", path.display());
            assert_eq!(fast, checked, "{}", path.display());
        }
    }

    /// Every byte value at every position of a 32-byte block, of a word and of the
    /// remainder, between two commas: only `,` is a cut and only `"` a quote (`\xac` shares
    /// the comma's low bits, `+` and `-` are its neighbours, whose difference would borrow
    /// across bytes).
    #[test]
    fn commas_are_found_many_bytes_at_a_time_exactly() {
        let mut cuts = Vec::new();
        for len in [1, 7, 8, 9, 16, 23, 32, 33, 41, 64, 75] {
            for at in 0..len {
                for byte in 0..=255u8 {
                    let mut line = vec![b'5'; len];
                    line[at.saturating_sub(1)] = b',';
                    line[(at + 1).min(len - 1)] = b',';
                    line[at] = byte;
                    let commas: Vec<usize> = (0..len).filter(|&i| line[i] == b',').collect();
                    let quoted = find_commas(&line, &mut cuts);
                    assert_eq!(cuts, commas, "{line:?}");
                    assert_eq!(quoted, line.contains(&b'"'), "{line:?}");
                    cuts.clear();
                    let quoted = find_commas_from(&line, 0, &mut cuts, false);
                    assert_eq!(cuts, commas, "{line:?}");
                    assert_eq!(quoted, line.contains(&b'"'), "{line:?}");
                }
            }
        }
    }

    /// Blocks are parsed in parallel before the lines of those ahead of them are counted;
    /// an error deep in a take still names its row of the file.
    #[test]
    fn an_error_in_a_later_block_names_its_row_in_the_file() {
        let (lines, bytes) = corpus_lines("motive124_skeleton_full.csv");
        assert!(bytes > 8 * BLOCK_BYTES, "{bytes} bytes");
        let dir = tempfile::tempdir().unwrap();
        for k in [lines.len() / 2, lines.len() - 1] {
            let mut edited = lines.clone();
            edited[k] = edited[k].replacen(",0.", ",x0.", 1);
            let path = write_lines(&dir, &format!("row{k}.csv"), &edited);
            let error = read_motive_csv(&path).unwrap_err().to_string();
            assert!(
                error.contains(&format!(": row {}, column", k + 1)),
                "{error}"
            );
            assert!(error.contains("`x0."), "{error}");
        }
    }

    /// Blank lines between frame rows (a hand-edited take) leave gaps in their blocks'
    /// shares of the tracks, in many blocks of a take; closed up, the take is the one
    /// read from the same rows without them, and a later error still names its row.
    #[test]
    fn blank_lines_between_rows_leave_no_gap_in_the_tracks() {
        let source = corpus().join("motive124_skeleton_full.csv");
        let (lines, bytes) = corpus_lines("motive124_skeleton_full.csv");
        let first_row = lines.iter().position(|l| l.starts_with("Frame,")).unwrap() + 1;
        let mut edited: Vec<String> = Vec::new();
        for (k, line) in lines.iter().enumerate() {
            edited.push(line.clone());
            if k >= first_row && k % 7 == 0 {
                edited.extend(["".to_string(), ",,, ,".to_string()]);
            }
        }
        let blanks = edited.len() - lines.len();
        assert!(blanks > 2 * (bytes / BLOCK_BYTES), "{blanks} blank lines");
        let dir = tempfile::tempdir().unwrap();
        let path = write_lines(&dir, "blank.csv", &edited);
        let mut with_blanks = read_motive_csv(&path).unwrap();
        with_blanks.path = source.clone();
        let without = read_motive_csv(&source).unwrap();
        assert_eq!(with_blanks.frames.len(), lines.len() - first_row);
        assert_eq!(format!("{with_blanks:?}"), format!("{without:?}"));

        let last = edited.len() - 1;
        edited[last] = edited[last].replacen(",0.", ",x0.", 1);
        let path = write_lines(&dir, "blank.csv", &edited);
        let error = read_motive_csv(&path).unwrap_err().to_string();
        assert!(
            error.contains(&format!(": row {}, column", last + 1)),
            "{error}"
        );
    }

    /// `Bone` `A` and `Bone` `A:A` are one bone (asset `A`, bone `A`): its rotation
    /// from two runs of columns cannot both be kept, so the second is refused where it
    /// starts.
    #[test]
    fn two_columns_for_one_track_are_refused() {
        let (mut lines, _) = corpus_lines("motive124_skeleton_full.csv");
        let names = lines.iter().position(|l| l.starts_with(",Name,")).unwrap();
        let mut cells: Vec<String> = lines[names].split(',').map(str::to_string).collect();
        assert_eq!(cells[2], "Skeleton 001:Skeleton 001");
        assert_eq!(
            (cells[8].as_str(), cells[9].as_str()),
            (cells[2].as_str(), "Skeleton 001:Ab")
        );
        for cell in &mut cells[9..16] {
            *cell = "Skeleton 001".to_string();
        }
        lines[names] = cells.join(",");
        let dir = tempfile::tempdir().unwrap();
        let path = write_lines(&dir, "twice.csv", &lines);
        let error = read_motive_csv(&path).unwrap_err().to_string();
        assert!(
            error.contains("names the same track as an earlier one"),
            "{error}"
        );
        assert!(
            error.contains("row 3, column `#10 Bone Skeleton 001 Rotation X`"),
            "{error}"
        );
    }

    /// Rows Motive does not write, each in a copy of a real export: the fast row reader
    /// hands them to the checked one, so values and errors are the same.
    #[test]
    fn unusual_rows_read_and_fail_as_the_checked_reader_says() {
        let (lines, _) = corpus_lines("motive121_rigidbody.csv");
        let first_row = lines.iter().position(|l| l.starts_with("Frame,")).unwrap() + 1;
        type RowEdit = fn(&str) -> String;
        let edits: [(&str, RowEdit); 10] = [
            ("spaces", |l| l.replacen(',', ", ", 3)),
            ("plus sign", |l| l.replacen(",0.", ",+0.", 2)),
            ("exponent", |l| l.replacen(",0.", ",5e-1", 1)),
            ("quotes", |l| {
                l.replacen(",0.", ",\"0.", 1).replacen(',', "\",", 3)
            }),
            ("sixteen digits", |l| {
                l.replacen(",0.", ",0.1234567890123456", 1)
            }),
            ("trailing empty cells", |l| format!("{l},,")),
            ("trailing value", |l| format!("{l},7")),
            ("truncated", |l| l.rsplit_once(',').unwrap().0.to_string()),
            ("half a value", |l| {
                let cells: Vec<&str> = l.split(',').collect();
                let mut cells: Vec<String> = cells.iter().map(|c| c.to_string()).collect();
                cells[3].clear();
                cells.join(",")
            }),
            ("frame with a sign", |l| format!("+{l}")),
        ];
        let dir = tempfile::tempdir().unwrap();
        for (name, edit) in edits {
            let mut edited = lines.clone();
            edited[first_row + 5] = edit(&lines[first_row + 5]);
            assert_ne!(
                edited[first_row + 5],
                lines[first_row + 5],
                "{name} edits the row"
            );
            let path = write_lines(&dir, &format!("{}.csv", name.replace(' ', "_")), &edited);
            let (fast, checked) = both(&path);
            assert_eq!(fast, checked, "{name}");
        }
    }
}
