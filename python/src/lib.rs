//! `datagrace._native`: the Rust core under the `datagrace` Python package
//! (python/datagrace/). Each function is one library call of the CLI's; reports cross as
//! the JSON the CLI prints with `--json`, a release's tables as Parquet files that pyarrow
//! maps, a fold's tables and predictions as Arrow C streams (the PyCapsule interface), so
//! nothing is converted row by row. Errors are Python exceptions carrying the CLI's messages; a panic is caught by
//! pyo3 and raised as `PanicException`, never unwinding into Python.

use arrow_array::ffi_stream::{FFI_ArrowArrayStream, RecordBatchStreamReader};
use arrow_array::{Array, RecordBatch, RecordBatchIterator, UInt32Array};
use arrow_schema::{ArrowError, SchemaRef};
use datasets::splits::{Role, Scheme};
use evaluator::eval::{evaluate, evaluate_stream, EvalRequest};
use exports::arrow::{label_indices_schema, FoldSource};
use exports::{ExportRequest, Format, Layout, View};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyCapsule;
use pyo3::{IntoPyObjectExt, PyTypeInfo};
use release_reader::signature::TrustedKeys;
use release_reader::verify::{verify_release, Expected};
use release_views::ResearchError;
use schema::error::FileError;
use std::path::{Path, PathBuf};

create_exception!(
    _native,
    DatagraceError,
    PyException,
    "A release, an input or a request that datagrace refuses; the message is the CLI's."
);
create_exception!(
    _native,
    PredictionError,
    DatagraceError,
    "Predictions that `datagrace eval` refuses; the message names the row and column."
);

/// Runs the `datagrace` command line (`argv[0]` is the program's name); returns its exit
/// code: 0 ok, 1 the data failed a check, 2 usage.
#[pyfunction]
fn cli(py: Python<'_>, argv: Vec<String>) -> u8 {
    datagrace::restore_sigpipe();
    py.detach(|| datagrace::run(argv))
}

/// `datagrace verify --json`, pinned to a version and a manifest SHA-256 when given, and
/// its signature checked against `trusted_keys` (public key files or base64 keys) when
/// any is given; a key that cannot be read is a `ValueError`.
#[pyfunction]
#[pyo3(signature = (release, expect_version=None, expect_manifest=None, trusted_keys=Vec::new()))]
fn verify(
    py: Python<'_>,
    release: PathBuf,
    expect_version: Option<String>,
    expect_manifest: Option<String>,
    trusted_keys: Vec<String>,
) -> PyResult<String> {
    let keys =
        TrustedKeys::from_keys(&trusted_keys).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.detach(|| {
        let mut report = verify_release(&release).map_err(refused)?;
        report.expect(&Expected {
            version: expect_version,
            manifest_sha256: expect_manifest.map(|s| s.to_ascii_lowercase()),
        });
        if !keys.is_empty() {
            report.check_signature(&release, &keys);
        }
        to_json(&report)
    })
}

/// `datagrace info --json`.
#[pyfunction]
fn info(py: Python<'_>, release: PathBuf) -> PyResult<String> {
    py.detach(|| to_json(&release_reader::info::release_info(&release).map_err(refused)?))
}

/// `datagrace export --layout normalized` of one fold into `out` (a directory that must
/// not exist): users.parquet, points.parquet, labels.parquet and README.md.
/// A fold of a release, its tables read from it as Arrow streams (no file written).
#[pyclass(module = "datagrace._native")]
struct FoldTables {
    source: FoldSource,
    view: View,
    /// The Θ_union points, read once.
    points: Option<(SchemaRef, Vec<RecordBatch>)>,
}

#[pyfunction]
#[pyo3(signature = (release, scheme, fold, seed=None, role=None, view="classification"))]
fn open_fold(
    py: Python<'_>,
    release: PathBuf,
    scheme: &str,
    fold: u32,
    seed: Option<u32>,
    role: Option<&str>,
    view: &str,
) -> PyResult<FoldTables> {
    let scheme = by_name::<Scheme>(scheme)?;
    let role = role.map(by_name::<Role>).transpose()?;
    let view = by_name::<View>(view)?;
    let source = py.detach(|| {
        FoldSource::open(&ExportRequest {
            release: &release,
            scheme,
            fold,
            seed,
            role,
            view,
            layout: Layout::Normalized,
            format: Format::Parquet,
            out: &release,
            force: false,
        })
        .map_err(research_error)
    })?;
    Ok(FoldTables {
        source,
        view,
        points: None,
    })
}

#[pymethods]
impl FoldTables {
    /// The fold's users' rows of frames or scores (`view="frames"|"scores"`), as
    /// `datagrace export --view` writes them.
    fn rows(&self, py: Python<'_>) -> PyResult<ArrowStream> {
        let table = match self.view {
            View::Frames => schema::Table::Frames,
            View::Scores => schema::Table::Scores,
            View::Classification => {
                return Err(PyValueError::new_err(
                    "a classification fold's tables are users, points and labels",
                ))
            }
        };
        let (schema, batches) = py
            .detach(|| self.source.rows(table))
            .map_err(research_error)?;
        Ok(ArrowStream::streaming(schema, batches, None))
    }

    /// The normalized export's users.parquet.
    fn users(&self, py: Python<'_>) -> PyResult<ArrowStream> {
        let batch = py.detach(|| self.source.users()).map_err(research_error)?;
        Ok(ArrowStream::of(batch.schema(), vec![Ok(batch)], None))
    }

    /// The normalized export's points.parquet.
    fn points(&mut self, py: Python<'_>) -> PyResult<ArrowStream> {
        let (schema, batches) = self.read_points(py)?;
        Ok(ArrowStream::of(
            schema,
            batches.into_iter().map(Ok).collect(),
            None,
        ))
    }

    /// The normalized export's labels.parquet.
    fn labels(&self, py: Python<'_>) -> PyResult<ArrowStream> {
        let (schema, batches) = py.detach(|| self.source.labels()).map_err(research_error)?;
        Ok(ArrowStream::streaming(schema, batches, None))
    }

    /// Every label row as (user_index, point_index, label), in labels' order.
    fn label_indices(&mut self, py: Python<'_>) -> PyResult<ArrowStream> {
        let (_, points) = self.read_points(py)?;
        let grid: Vec<u32> = points
            .iter()
            .filter_map(|b| b.column(0).as_any().downcast_ref::<UInt32Array>())
            .flat_map(|c| c.values().iter().copied())
            .collect();
        let indices = py
            .detach(|| self.source.label_indices(grid))
            .map_err(research_error)?;
        let rows = indices.rows;
        Ok(ArrowStream::streaming(
            label_indices_schema(),
            Box::new(indices),
            Some(rows),
        ))
    }
}

impl FoldTables {
    fn read_points(&mut self, py: Python<'_>) -> PyResult<(SchemaRef, Vec<RecordBatch>)> {
        if self.points.is_none() {
            let read = py.detach(|| {
                let (schema, batches) = self.source.points()?;
                Ok::<_, ResearchError>((schema, batches.collect::<Result<Vec<_>, _>>()?))
            });
            self.points = Some(read.map_err(research_error)?);
        }
        Ok(self.points.clone().expect("read above"))
    }
}

/// Record batches handed to Python through the Arrow C stream interface
/// (`__arrow_c_stream__`): pyarrow, polars and duckdb take it as a table, read once.
#[pyclass(module = "datagrace._native")]
struct ArrowStream {
    stream: std::sync::Mutex<Option<FFI_ArrowArrayStream>>,
    /// Rows the stream holds, when known before it is read.
    #[pyo3(get)]
    rows: Option<u64>,
}

impl ArrowStream {
    fn of(
        schema: SchemaRef,
        batches: Vec<Result<RecordBatch, ResearchError>>,
        rows: Option<u64>,
    ) -> ArrowStream {
        ArrowStream::streaming(schema, Box::new(batches.into_iter()), rows)
    }

    fn streaming(
        schema: SchemaRef,
        batches: Box<dyn Iterator<Item = Result<RecordBatch, ResearchError>> + Send>,
        rows: Option<u64>,
    ) -> ArrowStream {
        let batches = batches.map(|b| b.map_err(|e| ArrowError::ExternalError(Box::new(e))));
        let reader = RecordBatchIterator::new(batches, schema);
        ArrowStream {
            stream: std::sync::Mutex::new(Some(FFI_ArrowArrayStream::new(Box::new(reader)))),
            rows,
        }
    }
}

#[pymethods]
impl ArrowStream {
    #[pyo3(signature = (requested_schema=None))]
    fn __arrow_c_stream__<'py>(
        &self,
        py: Python<'py>,
        requested_schema: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyCapsule>> {
        // The stream is offered in its own schema only (the interface lets a producer
        // ignore the request).
        let _ = requested_schema;
        let stream = self
            .stream
            .lock()
            .map_err(|_| DatagraceError::new_err("an Arrow stream failed while read"))?
            .take()
            .ok_or_else(|| DatagraceError::new_err("this Arrow stream was read already"))?;
        PyCapsule::new(py, stream, Some(c"arrow_array_stream".to_owned()))
    }
}

/// `datagrace eval --json` of a predictions file.
#[pyfunction]
#[pyo3(signature = (release, scheme, predictions, seed=None, folds=Vec::new(), threshold=0.5))]
fn evaluate_file(
    py: Python<'_>,
    release: PathBuf,
    scheme: &str,
    predictions: PathBuf,
    seed: Option<u32>,
    folds: Vec<u32>,
    threshold: f64,
) -> PyResult<String> {
    let scheme = by_name::<Scheme>(scheme)?;
    py.detach(|| {
        let request = EvalRequest {
            release: &release,
            scheme,
            seed,
            folds: &folds,
            predictions: &predictions,
            threshold,
        };
        let report = evaluate(&request).map_err(research_error)?;
        to_json(&report)
    })
}

/// `datagrace eval --json` of predictions that `source.__arrow_c_stream__()` hands over;
/// `name` stands for them in messages. The GIL stays held: a stream another Python object
/// produces may call back into Python for each batch.
#[pyfunction]
#[pyo3(signature = (release, scheme, source, name, seed=None, folds=Vec::new(), threshold=0.5))]
#[allow(clippy::too_many_arguments)]
fn evaluate_arrow(
    release: PathBuf,
    scheme: &str,
    source: &Bound<'_, PyAny>,
    name: &str,
    seed: Option<u32>,
    folds: Vec<u32>,
    threshold: f64,
) -> PyResult<String> {
    let scheme = by_name::<Scheme>(scheme)?;
    let stream = arrow_stream(source)?;
    let predictions = Path::new(name);
    let request = EvalRequest {
        release: &release,
        scheme,
        seed,
        folds: &folds,
        predictions,
        threshold,
    };
    let report = evaluate_stream(&request, stream).map_err(research_error)?;
    to_json(&report)
}

/// The record batches of an object with `__arrow_c_stream__` (the Arrow PyCapsule
/// interface), moved out of its capsule: the reader owns the stream from here on.
fn arrow_stream(source: &Bound<'_, PyAny>) -> PyResult<RecordBatchStreamReader> {
    let capsule = source.call_method0("__arrow_c_stream__")?;
    let capsule = capsule.cast::<PyCapsule>()?;
    let pointer = capsule.pointer_checked(Some(c"arrow_array_stream"))?;
    // SAFETY: the capsule named `arrow_array_stream` holds an FFI_ArrowArrayStream (the
    // interface's contract); from_raw moves it out and leaves a released stream behind,
    // which the capsule's destructor then skips.
    unsafe { RecordBatchStreamReader::from_raw(pointer.as_ptr().cast::<FFI_ArrowArrayStream>()) }
        .map_err(|e| {
            PredictionError::new_err(format!("not an Arrow stream of record batches: {e}"))
        })
}

/// The enums the API takes by name, with their names as the CLI spells them.
trait Named: Copy + 'static {
    const WHAT: &'static str;
    const ALL: &'static [Self];
    fn name(self) -> &'static str;
}

macro_rules! named {
    ($($t:ty: $what:literal),*) => {$(
        impl Named for $t {
            const WHAT: &'static str = $what;
            const ALL: &'static [Self] = &<$t>::ALL;
            fn name(self) -> &'static str {
                <$t>::name(self)
            }
        }
    )*};
}
named!(Scheme: "scheme", Role: "role", View: "view");

fn by_name<T: Named>(name: &str) -> PyResult<T> {
    T::ALL
        .iter()
        .copied()
        .find(|t| t.name() == name)
        .ok_or_else(|| {
            let names: Vec<&str> = T::ALL.iter().map(|t| t.name()).collect();
            PyValueError::new_err(format!(
                "{} `{name}` is none of: {}",
                T::WHAT,
                names.join(", ")
            ))
        })
}

fn to_json(report: &impl serde::Serialize) -> PyResult<String> {
    serde_json::to_string(report).map_err(|e| DatagraceError::new_err(e.to_string()))
}

fn refused(e: release_reader::ReaderError) -> PyErr {
    raise::<DatagraceError>(e.to_string(), e.file_error())
}

/// By kind: a usage error is a `ValueError`, a refusal of the predictions a
/// `PredictionError`, everything else a `DatagraceError`.
fn research_error(e: ResearchError) -> PyErr {
    match &e {
        ResearchError::Usage(m) => PyValueError::new_err(m.clone()),
        ResearchError::Predictions(file) => raise::<PredictionError>(e.to_string(), Some(file)),
        _ => raise::<DatagraceError>(e.to_string(), e.file_error()),
    }
}

/// The exception `E` with the CLI's message and, from the file error at the bottom, the
/// attributes `file`, `row`, `column` and `line` (each `None` where it does not apply).
fn raise<E: PyTypeInfo>(message: String, file: Option<&FileError>) -> PyErr {
    Python::attach(|py| {
        let err = PyErr::new::<E, _>(message);
        let value = err.value(py);
        let location = file.map(|f| &f.location);
        let attributes = [
            (
                "file",
                file.map(|f| f.path.display().to_string())
                    .into_bound_py_any(py),
            ),
            ("row", location.and_then(|l| l.row()).into_bound_py_any(py)),
            (
                "line",
                location.and_then(|l| l.line()).into_bound_py_any(py),
            ),
            (
                "column",
                location.and_then(|l| l.column()).into_bound_py_any(py),
            ),
        ];
        for (name, v) in attributes {
            if let Ok(v) = v {
                let _ = value.setattr(name, v);
            }
        }
        err
    })
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    let base = m.py().get_type::<DatagraceError>();
    // An exception raised without a file (from Python, or about no file) has them as None.
    for name in ["file", "row", "column", "line"] {
        base.setattr(name, m.py().None())?;
    }
    m.add("DatagraceError", base)?;
    m.add("PredictionError", m.py().get_type::<PredictionError>())?;
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_function(wrap_pyfunction!(info, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_file, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_arrow, m)?)?;
    m.add_function(wrap_pyfunction!(open_fold, m)?)?;
    m.add_class::<FoldTables>()?;
    m.add_class::<ArrowStream>()?;
    Ok(())
}
