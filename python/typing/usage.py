"""A researcher's use of the package, type-checked by `mypy --strict` in CI against the
package's own annotations and stubs (docs/python.md): a wrong argument or a misread
return type fails the check, not the notebook."""

from typing import Dict, List

import numpy as np
import pyarrow as pa

import datagrace


def fold_summary(path: str) -> Dict[str, int]:
    release: datagrace.Release = datagrace.open(path, expect_version="1.0.0")
    report: datagrace.VerifyReport = datagrace.verify(path, trusted_keys=["keys/lab.pub"])
    assert report.ok, report.problems
    fold = release.fold("leave-one-user-out", 0, role=None)
    assert isinstance(fold, datagrace.Fold)
    arrays: datagrace.FoldArrays = fold.to_numpy()
    labels: np.ndarray = arrays.label
    users: List[str] = arrays.user_ids
    frames = release.fold("leave-one-user-out", 0, view="frames")
    assert isinstance(frames, datagrace.FoldRows)
    table: pa.Table = frames.table
    first: pa.RecordBatch = next(fold.batches(1024))
    return {
        "labels": int(labels.shape[0]),
        "users": len(users),
        "frames": table.num_rows,
        "batch": first.num_rows,
    }


def score(path: str, predictions: pa.Table) -> float:
    try:
        report = datagrace.evaluate(path, "leave-one-user-out", predictions, threshold=0.5)
    except datagrace.PredictionError as e:
        raise SystemExit(str(e)) from e
    mean: float = report["mean"]
    return mean
