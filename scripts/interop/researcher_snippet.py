#!/usr/bin/env python3
"""Runs the Python block of docs/researchers.md marked `<!-- ci: load-fold -->` on a
normalized fold export, then checks what it built against the export itself.

  researcher_snippet.py DATAGRACE_BINARY RELEASE_DIR
"""
import re
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
DOC = HERE.parent.parent / "docs" / "researchers.md"


def snippet():
    text = DOC.read_text()
    match = re.search(r"<!-- ci: load-fold -->\s*```python\n(.*?)```", text, re.S)
    if not match:
        sys.exit(f"{DOC}: no python block after <!-- ci: load-fold -->")
    return match.group(1)


def main():
    binary, release = sys.argv[1], Path(sys.argv[2])
    with tempfile.TemporaryDirectory() as tmp:
        fold = Path(tmp) / "louo-0"
        subprocess.run([binary, "export", release, "--scheme", "leave-one-user-out", "--fold", "0",
                        "--out", fold], check=True, capture_output=True)
        scope = {"fold": fold}
        exec(compile(snippet(), str(DOC), "exec"), scope)
        import pyarrow.parquet as pq
        n_users = pq.read_metadata(fold / "users.parquet").num_rows
        n_points = pq.read_metadata(fold / "points.parquet").num_rows
        n_labels = pq.read_metadata(fold / "labels.parquet").num_rows
        checks = [
            (scope["sigma"].shape == (n_users, len(scope["sigma_columns"])), "σ is users × items"),
            (scope["theta"].shape == (n_points, 4), "θ is points × 4"),
            (len(scope["y"]) == n_labels == n_users * n_points, "one label per user × point"),
            (scope["X_batch"].shape[1] == len(scope["sigma_columns"]) + 4, "[σ; θ] features"),
            ((scope["point_index"] < n_points).all(), "every label's point is in points.parquet"),
            (scope["is_train"].sum() == n_users - 1, "leave-one-user-out: one test user"),
        ]
        for ok, what in checks:
            print(("ok  " if ok else "FAIL") + f" docs/researchers.md snippet: {what}")
        if not all(ok for ok, _ in checks):
            sys.exit(1)


if __name__ == "__main__":
    main()
