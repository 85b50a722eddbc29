"""Type stubs of datagrace's native core (python/src/lib.rs). Reports cross as the JSON
the CLI prints with --json; the public API in datagrace/__init__.py parses them."""

from typing import Any, List, Optional

__version__: str

class DatagraceError(Exception):
    """A release, an input or a request that datagrace refuses; the message is the CLI's.
    Where a file failed: its path, and the 1-based row, the column's name or the 1-based
    line where the problem sits (each None where it does not apply)."""

    file: Optional[str]
    row: Optional[int]
    column: Optional[str]
    line: Optional[int]

class PredictionError(DatagraceError):
    """Predictions that `datagrace eval` refuses; the message names the row and column."""

def cli(argv: List[str]) -> int:
    """Runs the `datagrace` command line (argv[0] is the program's name); its exit code."""

def verify(
    release: str,
    expect_version: Optional[str] = None,
    expect_manifest: Optional[str] = None,
    trusted_keys: List[str] = ...,
) -> str:
    """`datagrace verify --json`, the signature checked against `trusted_keys` when given."""

def info(release: str) -> str:
    """`datagrace info --json`."""

def evaluate_file(
    release: str,
    scheme: str,
    predictions: str,
    seed: Optional[int] = None,
    folds: List[int] = ...,
    threshold: float = 0.5,
) -> str:
    """`datagrace eval --json` of a predictions file."""

def evaluate_arrow(
    release: str,
    scheme: str,
    source: Any,
    name: str,
    seed: Optional[int] = None,
    folds: List[int] = ...,
    threshold: float = 0.5,
) -> str:
    """`datagrace eval --json` of predictions that `source.__arrow_c_stream__()` hands over."""

class ArrowStream:
    """Record batches behind the Arrow C stream interface, read once."""

    rows: Optional[int]
    def __arrow_c_stream__(self, requested_schema: Any = None) -> Any: ...

class FoldTables:
    """A fold of a verified release, its tables read from it as Arrow streams."""

    def users(self) -> ArrowStream: ...
    def points(self) -> ArrowStream: ...
    def labels(self) -> ArrowStream: ...
    def label_indices(self) -> ArrowStream:
        """(user_index, point_index, label) of every label row; `rows` is known."""
    def rows(self) -> ArrowStream:
        """A frames or scores fold's rows, as `datagrace export --view` writes them."""

def open_fold(
    release: str,
    scheme: str,
    fold: int,
    seed: Optional[int] = None,
    role: Optional[str] = None,
    view: str = "classification",
) -> FoldTables:
    """One fold of `view`, its tables as `datagrace export` has them."""
