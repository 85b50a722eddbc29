"""datagrace from Python: verified releases, folds and evaluation as Arrow objects.

The work is done by datagrace's Rust core (``datagrace._native``), the same code as the
``datagrace`` command: a release is verified against its manifest before anything is read,
a fold is exported as ``datagrace export`` writes it, and predictions are scored as
``datagrace eval`` scores them, with the same refusals. Tables reach Python as pyarrow
Tables read from the verified Parquet files (memory-mapped, field metadata kept);
predictions reach the core as an Arrow C stream, without a copy of the frame.

    import datagrace
    release = datagrace.open("datagrace-1.0.0", expect_version="1.0.0")
    fold = release.fold("leave-one-user-out", 0)
    arrays = fold.to_numpy()
    report = datagrace.evaluate(release, "leave-one-user-out", predictions_df)

docs/python.md documents every name.
"""

from ._native import DatagraceError, PredictionError
from ._native import __version__
from ._release import (
    Fold,
    FoldArrays,
    FoldRows,
    Release,
    VerifyError,
    VerifyReport,
    open,
    verify,
)
from ._eval import evaluate

__all__ = [
    "__version__",
    "open",
    "verify",
    "evaluate",
    "Release",
    "Fold",
    "FoldArrays",
    "FoldRows",
    "VerifyReport",
    "DatagraceError",
    "VerifyError",
    "PredictionError",
]
