"""`evaluate`: predictions scored as `datagrace eval --json` scores them."""

from __future__ import annotations

import json
import os
from typing import Any, Iterable, Optional, Union

import pyarrow as pa

from . import _native
from ._release import PathLike, Release

#: Rows of a pandas DataFrame converted to Arrow at a time: the frame is never copied whole.
_PANDAS_ROWS = 1 << 20


def evaluate(
    release: Union[Release, PathLike],
    scheme: str,
    predictions: Any,
    seed: Optional[int] = None,
    folds: Optional[Iterable[int]] = None,
    threshold: float = 0.5,
) -> dict:
    """nMCC of predictions per fold and user of a scheme, mean ± sd: the report of
    `datagrace eval --json`, with its refusals raised as `PredictionError` (naming the row
    and column) and its usage errors as ValueError.

    ``predictions`` holds ``user_id``, ``grid_id`` and ``label`` (0/1 or boolean) or
    ``probability`` (optional ``seed`` and ``fold``): a path to a CSV or Parquet file, or
    any object with ``__arrow_c_stream__`` (pyarrow Tables and readers, polars
    DataFrames, duckdb relations, pandas ≥ 2.2 DataFrames)."""
    path = release.path if isinstance(release, Release) else os.fspath(release)
    folds = [int(k) for k in folds] if folds is not None else []
    if isinstance(predictions, (str, os.PathLike)):
        report = _native.evaluate_file(
            path, scheme, os.fspath(predictions), seed, folds, threshold
        )
    elif hasattr(predictions, "__arrow_c_stream__"):
        source, name = _stream(predictions)
        report = _native.evaluate_arrow(path, scheme, source, name, seed, folds, threshold)
    else:
        raise TypeError(
            f"predictions of type {type(predictions).__name__}: give a path (.parquet or "
            ".csv) or an object with __arrow_c_stream__ (pyarrow, polars, duckdb, pandas ≥ 2.2)"
        )
    return json.loads(report)


def _stream(predictions: Any) -> "tuple[Any, str]":
    """The Arrow stream to read and what to call it in messages. A pandas DataFrame's own
    ``__arrow_c_stream__`` converts the whole frame first; it is converted a slice at a
    time instead."""
    kind = f"{type(predictions).__module__.split('.')[0]} {type(predictions).__name__}"
    name = f"predictions ({kind})"
    if type(predictions).__module__.startswith("pandas"):
        return _pandas_batches(predictions), name
    return predictions, name


def _pandas_batches(frame: Any) -> pa.RecordBatchReader:
    # A Table, not a RecordBatch: pandas' Arrow-backed columns (pandas 3's strings) convert
    # to chunked arrays.
    def part(start: int, schema: Optional[pa.Schema] = None) -> pa.Table:
        rows = frame.iloc[start : start + _PANDAS_ROWS]
        return pa.Table.from_pandas(rows, schema=schema, preserve_index=False)

    first = part(0)

    def batches():
        yield from first.to_batches()
        for start in range(_PANDAS_ROWS, len(frame), _PANDAS_ROWS):
            yield from part(start, first.schema).to_batches()

    return pa.RecordBatchReader.from_batches(first.schema, batches())
