//! Reading a predictions file — Parquet or CSV with `user_id`, `grid_id` and `label` (0/1
//! or boolean) or `probability`, optionally `seed` and `fold` — batch by batch into
//! per-user (or per fold and user) bitsets, refusing every row that cannot be right: an
//! unknown user, a point outside Θ_union, a label other than 0/1, a probability that is
//! NaN or outside [0, 1], a second prediction for the same point.

use crate::score::{EvalWarning, Scoring};
use arrow_array::cast::AsArray;
use arrow_array::types::{
    Float16Type, Float32Type, Float64Type, Int16Type, Int32Type, Int64Type, Int8Type, UInt16Type,
    UInt32Type, UInt64Type, UInt8Type,
};
use arrow_array::{Array, ArrayRef, RecordBatch, RecordBatchReader};
use arrow_schema::{ArrowError, DataType, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use release_reader::read::ReleaseIdentity;
use release_views::labels::Bits;
use release_views::ResearchError;
use schema::error::{FileError, Location};
use schema::tables::{FOLD, GRID_ID, LABEL, SEED, USER_ID};
use std::collections::HashMap;
use std::io::BufRead;
use std::path::Path;

/// Where predictions are collected: one slot per test user of the scored folds, or per
/// (seed, fold, test user) when the file names folds.
pub struct Slots {
    by_fold: bool,
    slot: HashMap<SlotKey, usize>,
    /// The slot of the `j`-th test user of fold `k`.
    by_test: Vec<Vec<usize>>,
    predicted: Vec<Bits>,
    seen: Vec<Bits>,
    /// (fold index, label-book user) of each slot, for the missing-point check.
    owners: Vec<(usize, usize)>,
    /// Rows for users or folds that are not scored.
    ignored: u64,
}

impl Slots {
    fn new(scoring: &Scoring, by_fold: bool) -> Slots {
        let points = scoring.union.len();
        let mut slots = Slots {
            by_fold,
            slot: HashMap::new(),
            by_test: Vec::new(),
            predicted: Vec::new(),
            seen: Vec::new(),
            owners: Vec::new(),
            ignored: 0,
        };
        for (k, fold) in scoring.folds.iter().enumerate() {
            let mut row = Vec::new();
            for &u in &scoring.test[k] {
                let key = slots.key(fold.seed, fold.fold, u);
                let s = *slots.slot.entry(key).or_insert(slots.predicted.len());
                if s == slots.predicted.len() {
                    slots.predicted.push(Bits::new(points));
                    slots.seen.push(Bits::new(points));
                    slots.owners.push((k, u));
                }
                row.push(s);
            }
            slots.by_test.push(row);
        }
        slots
    }

    fn key(&self, seed: Option<u32>, fold: u32, user: usize) -> SlotKey {
        if self.by_fold {
            (seed, fold, user)
        } else {
            (None, 0, user)
        }
    }

    /// The predictions for the `j`-th test user of fold `k`.
    pub fn at(&self, k: usize, j: usize) -> &Bits {
        &self.predicted[self.by_test[k][j]]
    }
}

/// One row's cells, as read from either format.
struct Row<'a> {
    user_id: &'a str,
    grid_id: i128,
    /// The prediction: a label or a probability, as written.
    value: Value,
    seed: Option<i128>,
    fold: Option<i128>,
}

#[derive(Clone, Copy)]
enum Value {
    Label(i128),
    Probability(f64),
}

/// What reading a predictions file needs to know.
pub struct Reading<'a> {
    pub path: &'a Path,
    pub scoring: &'a Scoring,
    pub threshold: f64,
    pub release: &'a ReleaseIdentity,
}

/// Reads the file into slots; warnings say what was noticed but not refused.
pub fn read_predictions(r: &Reading) -> Result<(Slots, Vec<EvalWarning>), ResearchError> {
    let read = match r.path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("parquet") => read_parquet(r),
        Some(e) if e.eq_ignore_ascii_case("csv") => read_csv(r),
        _ => Err(ResearchError::Usage(format!(
            "--predictions {}: the file must end in .parquet or .csv",
            r.path.display()
        ))),
    };
    read.map_err(ResearchError::of_predictions)
}

fn check_identity(
    r: &Reading,
    found: Option<ReleaseIdentity>,
) -> Result<Vec<EvalWarning>, ResearchError> {
    match found {
        Some(id) if id == *r.release => Ok(vec![]),
        Some(id) => Err(ResearchError::refused(
            r.path,
            format!(
                "these predictions were made for release {id}, not {}; grid ids and users \
                 differ between releases — predict again for this release",
                r.release
            ),
        )),
        None => Ok(vec![EvalWarning::Unidentified {
            file: r.path.to_path_buf(),
            release: r.release.to_string(),
        }]),
    }
}

/// Accepts rows into slots and checks, at the end, that no point is missing.
struct Collector<'a> {
    r: &'a Reading<'a>,
    slots: Slots,
    /// The last row's user, to skip the lookup on runs of one user.
    last_user: Option<(String, usize)>,
    /// The last row's slot key and slot: rows come in runs of one fold and user, and
    /// hashing the key for each of 40 M rows was a fifth of eval's time.
    last_slot: Option<(SlotKey, Option<usize>)>,
}

type SlotKey = (Option<u32>, u32, usize);

impl<'a> Collector<'a> {
    fn new(r: &'a Reading<'a>, by_fold: bool) -> Collector<'a> {
        Collector {
            r,
            slots: Slots::new(r.scoring, by_fold),
            last_user: None,
            last_slot: None,
        }
    }

    /// `at` gives where a column's cell of this row is, for errors.
    fn accept(&mut self, at: &dyn Fn(&str) -> Location, row: Row) -> Result<(), ResearchError> {
        let refuse =
            |column: &str, rule: String| FileError::invalid(self.r.path, at(column), rule).into();
        let u = match &self.last_user {
            Some((name, u)) if name == row.user_id => *u,
            _ => {
                let u = self.r.scoring.book.user(row.user_id).ok_or_else(|| {
                    refuse(
                        USER_ID,
                        format!("user `{}` is not in the release", row.user_id),
                    )
                })?;
                self.last_user = Some((row.user_id.to_string(), u));
                u
            }
        };
        let p = u64::try_from(row.grid_id)
            .ok()
            .and_then(|g| self.r.scoring.union.position(g))
            .ok_or_else(|| {
                refuse(
                    GRID_ID,
                    format!("{} is not a Θ_union point of the release", row.grid_id),
                )
            })?;
        let inside = match row.value {
            Value::Label(0) => false,
            Value::Label(1) => true,
            Value::Label(v) => return Err(refuse(LABEL, format!("{v} is not 0 or 1"))),
            Value::Probability(p) if (0.0..=1.0).contains(&p) => p >= self.r.threshold,
            Value::Probability(p) => {
                return Err(refuse("probability", format!("{p} is not in [0, 1]")))
            }
        };
        let number = |v: Option<i128>, column: &str| {
            v.map(|v| {
                u32::try_from(v).map_err(|_| refuse(column, format!("{v} is not a {column}")))
            })
            .transpose()
        };
        let (seed, fold) = (number(row.seed, "seed")?, number(row.fold, "fold")?);
        let key = self.slots.key(seed, fold.unwrap_or(0), u);
        let slot = match self.last_slot {
            Some((last, slot)) if last == key => slot,
            _ => {
                let slot = self.slots.slot.get(&key).copied();
                self.last_slot = Some((key, slot));
                slot
            }
        };
        let Some(s) = slot else {
            self.slots.ignored += 1;
            return Ok(());
        };
        if self.slots.seen[s].get(p) {
            return Err(refuse(
                GRID_ID,
                format!(
                    "a second prediction for user {} at grid_id {}{}",
                    row.user_id,
                    row.grid_id,
                    if self.slots.by_fold {
                        " in this fold"
                    } else {
                        ""
                    }
                ),
            ));
        }
        self.slots.seen[s].set(p);
        if inside {
            self.slots.predicted[s].set(p);
        }
        Ok(())
    }

    fn finish(
        self,
        mut warnings: Vec<EvalWarning>,
    ) -> Result<(Slots, Vec<EvalWarning>), ResearchError> {
        let slots = self.slots;
        for (s, seen) in slots.seen.iter().enumerate() {
            let missing = seen.len() as u64 - seen.count();
            if let Some(first) = seen.first_clear() {
                let (k, u) = slots.owners[s];
                let fold = &self.r.scoring.folds[k];
                return Err(ResearchError::refused(
                    self.r.path,
                    format!(
                        "no prediction for {missing} Θ_union points of test user {} ({}fold {}), \
                         the first at grid_id {}; every point of every scored test user needs \
                         one (score fewer folds with --fold)",
                        self.r.scoring.book.users[u],
                        fold.seed.map_or(String::new(), |s| format!("seed {s} ")),
                        fold.fold,
                        self.r.scoring.union.grid_ids[first]
                    ),
                ));
            }
        }
        if slots.ignored > 0 {
            warnings.push(EvalWarning::RowsNotScored(slots.ignored));
        }
        Ok((slots, warnings))
    }
}

fn read_parquet(r: &Reading) -> Result<(Slots, Vec<EvalWarning>), ResearchError> {
    let unreadable = |e: &dyn std::fmt::Display| {
        ResearchError::refused(r.path, format!("not a readable Parquet file: {e}"))
    };
    let file = std::fs::File::open(r.path).map_err(|e| ResearchError::io(r.path, e))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| unreadable(&e))?;
    // The builder's schema holds the file's key-value metadata; the reader's does not.
    let schema = builder.schema().clone();
    let reader = builder
        .with_batch_size(1 << 16)
        .build()
        .map_err(|e| unreadable(&e))?;
    read_batches(r, &schema, reader, "not a readable Parquet file")
}

/// Reads predictions another program hands over as Arrow record batches (Python's Arrow
/// PyCapsule stream: pandas, polars, pyarrow, duckdb); `r.path` names the stream in
/// messages. The schema's metadata is read as a Parquet file's would be.
pub fn read_prediction_stream(
    r: &Reading,
    stream: impl RecordBatchReader,
) -> Result<(Slots, Vec<EvalWarning>), ResearchError> {
    read_batches(r, &stream.schema(), stream, "an unreadable Arrow stream")
        .map_err(ResearchError::of_predictions)
}

/// `schema` is the input's, with its metadata.
fn read_batches(
    r: &Reading,
    schema: &Schema,
    batches: impl Iterator<Item = Result<RecordBatch, ArrowError>>,
    unreadable: &str,
) -> Result<(Slots, Vec<EvalWarning>), ResearchError> {
    // Arrow schema metadata: what arrow-rs, pyarrow and polars write as file metadata.
    let metadata = schema.metadata();
    let found = ReleaseIdentity::from_metadata(|key| metadata.get(key).cloned());
    let warnings = check_identity(r, found)?;
    let names: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
    let layout = Layout::of(r.path, &names)?;
    let mut collector = Collector::new(r, layout.fold.is_some());
    let mut first_row = 0u64;
    for batch in batches {
        let batch =
            batch.map_err(|e| ResearchError::refused(r.path, format!("{unreadable}: {e}")))?;
        read_batch(&mut collector, &layout, &batch, first_row)?;
        first_row += batch.num_rows() as u64;
    }
    collector.finish(warnings)
}

/// Which columns hold what.
struct Layout {
    user_id: usize,
    grid_id: usize,
    /// The label or probability column, and whether it is a probability.
    value: (usize, bool),
    seed: Option<usize>,
    fold: Option<usize>,
}

impl Layout {
    fn of(path: &Path, names: &[String]) -> Result<Layout, ResearchError> {
        let find = |n: &str| names.iter().position(|c| c == n);
        let need = |n: &str| {
            find(n).ok_or_else(|| ResearchError::refused(path, format!("no `{n}` column")))
        };
        let value = match (find(LABEL), find("probability")) {
            (Some(l), _) => (l, false),
            (None, Some(p)) => (p, true),
            (None, None) => {
                return Err(ResearchError::refused(
                    path,
                    "needs a `label` (0/1) or a `probability` column",
                ))
            }
        };
        Ok(Layout {
            user_id: need(USER_ID)?,
            grid_id: need(GRID_ID)?,
            value,
            seed: find(SEED),
            fold: find(FOLD),
        })
    }
}

fn read_batch(
    c: &mut Collector,
    layout: &Layout,
    batch: &RecordBatch,
    first_row: u64,
) -> Result<(), ResearchError> {
    let path = c.r.path;
    let col = |i: usize| batch.column(i);
    let wrong = |name: &str, kind: &str, what_to_do: &str| {
        ResearchError::refused(
            path,
            format!(
                "column `{name}` is {}, not {kind}: {what_to_do}",
                col_type(batch, name)
            ),
        )
    };
    let cast = |name: &str| {
        format!("cast it to an integer type (pandas: `df[\"{name}\"].astype(\"Int64\")`)")
    };
    let users = texts(col(layout.user_id))
        .ok_or_else(|| wrong(USER_ID, "text", "write the user ids as strings"))?;
    let grid_ids = whole_numbers(col(layout.grid_id))
        .ok_or_else(|| wrong(GRID_ID, "an integer", &cast(GRID_ID)))?;
    let value_name = if layout.value.1 { "probability" } else { LABEL };
    let values: Cells<Result<Value, String>> = if layout.value.1 {
        let p = floats(col(layout.value.0))
            .ok_or_else(|| wrong("probability", "a number", "write probabilities as numbers"))?;
        Box::new(move |i| p(i).map(|p| Ok(Value::Probability(p))))
    } else {
        let l = whole_numbers(col(layout.value.0)).ok_or_else(|| {
            wrong(
                LABEL,
                "0/1 or boolean",
                "write labels as booleans or 0/1 integers",
            )
        })?;
        Box::new(move |i| l(i).map(|l| l.map(Value::Label)))
    };
    let optional = |i: Option<usize>, name: &str| match i {
        Some(i) => whole_numbers(col(i)).map(Some).ok_or_else(|| {
            wrong(
                name,
                "an integer",
                &format!("drop the column, or {}", cast(name)),
            )
        }),
        None => Ok(None),
    };
    let (seeds, folds) = (
        optional(layout.seed, "seed")?,
        optional(layout.fold, "fold")?,
    );
    for row in 0..batch.num_rows() {
        let at = first_row + row as u64 + 1;
        let cell = |name: &str| Location::cell(at, name);
        let empty = |name: &str| -> ResearchError {
            let rule = "empty (null or NaN) where a value is required";
            FileError::invalid(path, cell(name), rule).into()
        };
        let fraction = |name: &str, x: String| -> ResearchError {
            let rule = format!("{x} is not a whole number; {}", cast(name));
            FileError::invalid(path, cell(name), rule).into()
        };
        let whole = |cell: Option<Result<i128, String>>, name: &str| match cell {
            None => Err(empty(name)),
            Some(cell) => cell.map_err(|x| fraction(name, x)),
        };
        let fold = match &folds {
            Some(f) => Some(whole(f(row), "fold")?),
            None => None,
        };
        let seed = match seeds.as_ref().and_then(|s| s(row)) {
            Some(seed) => Some(seed.map_err(|x| fraction("seed", x))?),
            None => None,
        };
        let value = match values(row) {
            None => return Err(empty(value_name)),
            Some(v) => v.map_err(|x| fraction(value_name, x))?,
        };
        let cells = Row {
            user_id: users(row).ok_or_else(|| empty(USER_ID))?,
            grid_id: whole(grid_ids(row), GRID_ID)?,
            value,
            seed,
            fold,
        };
        c.accept(&cell, cells)?;
    }
    Ok(())
}

/// A column's cells by row; `None` where null.
type Cells<'a, T> = Box<dyn Fn(usize) -> Option<T> + 'a>;

/// A text column in any of Arrow's string layouts.
fn texts(array: &ArrayRef) -> Option<Cells<'_, &str>> {
    let valid = move |i: usize| array.is_valid(i);
    Some(match array.data_type() {
        DataType::Utf8 => {
            let a = array.as_string::<i32>();
            Box::new(move |i| valid(i).then(|| a.value(i)))
        }
        DataType::LargeUtf8 => {
            let a = array.as_string::<i64>();
            Box::new(move |i| valid(i).then(|| a.value(i)))
        }
        DataType::Utf8View => {
            let a = array.as_string_view();
            Box::new(move |i| valid(i).then(|| a.value(i)))
        }
        // pandas' and polars' categoricals, over any of the three string layouts.
        DataType::Dictionary(..) => {
            let d = array.as_any_dictionary();
            let keys = d.normalized_keys();
            let values = texts(d.values())?;
            Box::new(move |i| valid(i).then(|| values(keys[i])).flatten())
        }
        _ => return None,
    })
}

/// An integer (or boolean, as 0/1) column.
fn ints(array: &ArrayRef) -> Option<Cells<'_, i128>> {
    let valid = move |i: usize| array.is_valid(i);
    macro_rules! try_ints {
        ($($t:ty),*) => {
            $(if let Some(a) = array.as_primitive_opt::<$t>() {
                return Some(Box::new(move |i| valid(i).then(|| a.value(i) as i128)));
            })*
        };
    }
    try_ints!(
        Int8Type, Int16Type, Int32Type, Int64Type, UInt8Type, UInt16Type, UInt32Type, UInt64Type
    );
    let b = array.as_boolean_opt()?;
    Some(Box::new(move |i| valid(i).then(|| i128::from(b.value(i)))))
}

/// A column of whole numbers as other programs leave them: integers, booleans as 0/1,
/// floats whose values are whole (what pandas makes of a nullable integer column: 3.0 for
/// 3, NaN for null), text of whole numbers, or no values at all (a CSV column that is
/// empty on every row, which pyarrow reads as Null and polars and duckdb as text). A cell
/// is `None` where null, NaN or empty, `Err(cell)` where it is not a whole number.
fn whole_numbers(array: &ArrayRef) -> Option<Cells<'_, Result<i128, String>>> {
    if let Some(n) = ints(array) {
        return Some(Box::new(move |i| n(i).map(Ok)));
    }
    let whole = |x: f64| {
        // Beyond 2^63 no f64 is a key anyone wrote.
        if x.fract() == 0.0 && x.abs() < 9.2e18 {
            Ok(x as i128)
        } else {
            Err(x.to_string())
        }
    };
    match array.data_type() {
        DataType::Null => Some(Box::new(|_| None)),
        DataType::Float64 | DataType::Float32 | DataType::Float16 => {
            let f = floats(array)?;
            Some(Box::new(move |i| f(i).filter(|x| !x.is_nan()).map(whole)))
        }
        _ => {
            let t = texts(array)?;
            Some(Box::new(move |i| {
                let text = t(i)?.trim();
                if text.is_empty() {
                    return None;
                }
                Some(match (text.parse::<i128>(), text.parse::<f64>()) {
                    (Ok(n), _) => Ok(n),
                    (_, Ok(x)) if !x.is_nan() => whole(x),
                    _ => Err(format!("`{text}`")),
                })
            }))
        }
    }
}

/// A column's Arrow type, to name in a refusal.
fn col_type(batch: &RecordBatch, name: &str) -> String {
    batch
        .schema()
        .field_with_name(name)
        .map_or_else(|_| "missing".to_string(), |f| f.data_type().to_string())
}

/// A floating-point (or integer) column, as f64.
fn floats(array: &ArrayRef) -> Option<Cells<'_, f64>> {
    let valid = move |i: usize| array.is_valid(i);
    if let Some(a) = array.as_primitive_opt::<Float64Type>() {
        return Some(Box::new(move |i| valid(i).then(|| a.value(i))));
    }
    if let Some(a) = array.as_primitive_opt::<Float32Type>() {
        return Some(Box::new(move |i| valid(i).then(|| f64::from(a.value(i)))));
    }
    if let Some(a) = array.as_primitive_opt::<Float16Type>() {
        return Some(Box::new(move |i| valid(i).then(|| f64::from(a.value(i)))));
    }
    let n = ints(array)?;
    Some(Box::new(move |i| n(i).map(|v| v as f64)))
}

/// The first line of a CSV predictions file may name its release:
/// `# datagrace.dataset_id=…, datagrace.release_version=…, datagrace.manifest_sha256=…`.
pub const CSV_IDENTITY_PREFIX: &str = "# ";

pub fn csv_identity_line(id: &ReleaseIdentity) -> String {
    let pairs: Vec<String> = id
        .metadata()
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect();
    format!("{CSV_IDENTITY_PREFIX}{}\n", pairs.join(", "))
}

fn read_csv(r: &Reading) -> Result<(Slots, Vec<EvalWarning>), ResearchError> {
    let io = |e| ResearchError::io(r.path, e);
    let mut first = String::new();
    std::io::BufReader::new(std::fs::File::open(r.path).map_err(io)?)
        .read_line(&mut first)
        .map_err(io)?;
    let found = first.strip_prefix(CSV_IDENTITY_PREFIX).and_then(|pairs| {
        let pairs: Vec<(&str, &str)> = pairs
            .trim_end()
            .split(", ")
            .filter_map(|p| p.split_once('='))
            .collect();
        ReleaseIdentity::from_metadata(|key| {
            pairs
                .iter()
                .find(|(k, _)| *k == key)
                .map(|(_, v)| v.to_string())
        })
    });
    let warnings = check_identity(r, found)?;
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_path(r.path)
        .map_err(|e| ResearchError::refused(r.path, format!("unreadable CSV: {e}")))?;
    let names: Vec<String> = reader
        .headers()
        .map_err(|e| ResearchError::refused(r.path, format!("unreadable CSV header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let layout = Layout::of(r.path, &names)?;
    let mut collector = Collector::new(r, layout.fold.is_some());
    let mut record = csv::StringRecord::new();
    loop {
        let more = reader
            .read_record(&mut record)
            .map_err(|e| ResearchError::refused(r.path, format!("unreadable CSV: {e}")))?;
        if !more {
            break;
        }
        let line = record.position().map_or(0, |p| p.line());
        let field = |name: &str| Location::Field {
            line,
            column: name.to_string(),
        };
        let cell = |i: usize| record.get(i).unwrap_or("");
        let bad = |name: &str, text: &str| -> ResearchError {
            FileError::invalid(r.path, field(name), format!("`{text}` is not a number")).into()
        };
        let int = |i: usize, name: &str| -> Result<i128, ResearchError> {
            match cell(i) {
                "true" | "True" => Ok(1),
                "false" | "False" => Ok(0),
                t => t.parse::<i128>().map_err(|_| bad(name, t)),
            }
        };
        let value = if layout.value.1 {
            let t = cell(layout.value.0);
            Value::Probability(t.parse::<f64>().map_err(|_| bad("probability", t))?)
        } else {
            Value::Label(int(layout.value.0, LABEL)?)
        };
        let seed = match layout.seed {
            Some(i) if !cell(i).is_empty() => Some(int(i, "seed")?),
            _ => None,
        };
        let fold = layout.fold.map(|i| int(i, "fold")).transpose()?;
        collector.accept(
            &field,
            Row {
                user_id: cell(layout.user_id),
                grid_id: int(layout.grid_id, GRID_ID)?,
                value,
                seed,
                fold,
            },
        )?;
    }
    collector.finish(warnings)
}
