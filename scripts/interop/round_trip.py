#!/usr/bin/env python3
"""The researcher's round trip (docs/python.md): files datagrace writes for researchers,
read by pandas (numpy-backed and pyarrow-backed), polars, duckdb and pyarrow, changed the
way a user changes them, written back with each tool's defaults and handed back to
datagrace.

- Predictions (`datagrace baseline`, CSV and Parquet): every reader × every writer ×
  {Parquet, CSV}; `label` recast (to boolean) and a column added, as a user replacing the
  labels with a model's would; scored by `datagrace eval --json` and, for the frame in
  memory, by `datagrace.evaluate`. Each must give the original's nMCC.
- Exports (`datagrace export` of fold 0's test user, wide Parquet and CSV, normalized
  labels.parquet; the whole fold's wide CSV is 1.9 GB) and `Release.table`: every reader × every writer to Parquet, read back with pyarrow and
  compared value for value with the original (integers that came back as floats must be
  whole; NaN counts as null).

Run it with the installed wheel (`datagrace` on PATH and importable). It prints one line
per combination and the count; any refusal or difference fails it.

usage: round_trip.py WORK_DIR
"""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import duckdb
import pandas as pd
import polars as pl
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

import datagrace

SCHEME = "leave-one-user-out"
EPOCH = "1797120000"
failures, passed = [], []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    (passed if ok else failures).append(what)


def cli(*args):
    env = dict(os.environ, SOURCE_DATE_EPOCH=EPOCH)
    return subprocess.run(["datagrace", *map(str, args)], env=env, capture_output=True, text=True)


# Readers: (name, read parquet, read csv). A predictions CSV starts with one `# …` line
# naming its release, which each reader is told to skip.
READERS = {
    "pandas": (pd.read_parquet, lambda p: pd.read_csv(p, comment="#")),
    "pandas[pyarrow]": (
        lambda p: pd.read_parquet(p, dtype_backend="pyarrow"),
        lambda p: pd.read_csv(p, comment="#", dtype_backend="pyarrow"),
    ),
    "polars": (pl.read_parquet, lambda p: pl.read_csv(p, comment_prefix="#")),
    "duckdb": (
        lambda p: duckdb.sql(f"select * from read_parquet('{p}')"),
        lambda p: duckdb.sql(f"select * from read_csv('{p}', comment = '#')"),
    ),
    "pyarrow": (
        pq.read_table,
        lambda p: pacsv.read_csv(p, read_options=pacsv.ReadOptions(skip_rows=_comment_lines(p))),
    ),
}


def _comment_lines(path):
    with open(path) as f:
        return 1 if f.readline().startswith("#") else 0


def kind(obj):
    module = type(obj).__module__.split(".")[0]
    return {"pandas": "pandas", "polars": "polars", "duckdb": "duckdb"}.get(module, "pyarrow")


def as_user_would(obj):
    """`label` recast to boolean, a `model` column added: a user's own predictions."""
    k = kind(obj)
    if k == "pandas":
        obj = obj.copy()
        obj["label"] = obj["label"].astype(int) > 0
        obj["model"] = "mine"
        return obj
    if k == "polars":
        return obj.with_columns(pl.col("label").cast(pl.Boolean), pl.lit("mine").alias("model"))
    if k == "duckdb":
        return obj.select("* replace (label::boolean as label), 'mine' as model")
    t = obj.set_column(obj.schema.get_field_index("label"), "label",
                       pc.greater(obj["label"].cast(pa.int64()), 0))
    return t.append_column("model", pa.array(["mine"] * t.num_rows))


def write(obj, path, fmt):
    """Each tool's own default writer."""
    k = kind(obj)
    if k == "pandas":
        obj.to_parquet(path) if fmt == "parquet" else obj.to_csv(path, index=False)
    elif k == "polars":
        obj.write_parquet(path) if fmt == "parquet" else obj.write_csv(path)
    elif k == "duckdb":
        obj.write_parquet(str(path)) if fmt == "parquet" else obj.write_csv(str(path), header=True)
    else:
        pq.write_table(obj, path) if fmt == "parquet" else pacsv.write_csv(obj, path)


def nmcc_cli(release, predictions):
    run = cli("eval", release, "--scheme", SCHEME, "--predictions", predictions, "--json")
    if run.returncode != 0:
        return None, run.stderr.strip()
    return json.loads(run.stdout)["mean"], ""


def nmcc_python(release, obj):
    try:
        return datagrace.evaluate(release, SCHEME, obj)["mean"], ""
    except datagrace.DatagraceError as e:
        return None, str(e)


def predictions_matrix(release, work):
    originals = {}
    for fmt in ("parquet", "csv"):
        path = work / f"condition.{fmt}"
        made = cli("baseline", release, "--scheme", SCHEME, "--method", "condition", "--out", path)
        check(made.returncode == 0, f"baseline writes {path.name} {made.stderr[-200:]}")
        originals[fmt] = path
    want, why = nmcc_cli(release, originals["parquet"])
    check(want is not None, f"the original predictions score: nMCC {want} {why}")
    for source_fmt, source in originals.items():
        for reader, (read_parquet, read_csv) in READERS.items():
            frame = (read_parquet if source_fmt == "parquet" else read_csv)(str(source))
            mine = as_user_would(frame)
            got, why = nmcc_python(release, mine)
            check(got == want, f"{source_fmt} → {reader} → datagrace.evaluate: nMCC {got} {why}")
            for out_fmt in ("parquet", "csv"):
                out = work / f"{source_fmt}-{reader}.{out_fmt}"
                write(mine, out, out_fmt)
                got, why = nmcc_cli(release, out)
                check(got == want, f"{source_fmt} → {reader} → {out_fmt} → eval: nMCC {got} {why}")
    return want


def normalised(table):
    """Floats that hold NaN read as null, for comparing with the integers they were."""
    columns = []
    for column in table.columns:
        if pa.types.is_floating(column.type):
            column = pc.if_else(pc.is_nan(column), pa.scalar(None, column.type), column)
        columns.append(column)
    return pa.table(columns, names=table.column_names)


def same_values(original, back):
    back = normalised(back)
    for name in original.column_names:
        if name not in back.column_names:
            return f"no `{name}` column"
        want, got = original[name], back[name]
        if got.type != want.type:
            try:
                got = got.cast(want.type)  # safe: 2.5 does not become 2
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as e:
                return f"`{name}` ({got.type}) is not {want.type}: {e}"
        if not got.equals(want):
            if pa.types.is_floating(want.type) and within_an_ulp(want, got):
                # pandas 2's default CSV float parser is not correctly rounded: it can be a
                # unit in the last place off (float_precision="round_trip" is exact).
                print(f"     `{name}`: equal to within one unit in the last place")
                continue
            return f"`{name}` differs"
    return ""


def within_an_ulp(want, got):
    import numpy as np
    w = want.to_numpy(zero_copy_only=False)
    g = got.to_numpy(zero_copy_only=False)
    same_nulls = np.array_equal(np.isnan(w), np.isnan(g))
    finite = ~np.isnan(w)
    return same_nulls and bool(np.all(np.abs(w[finite] - g[finite]) <= np.spacing(np.abs(w[finite]))))


def exports_matrix(release, work):
    sources = {}
    for layout, fmt in (("wide", "parquet"), ("wide", "csv")):
        out = work / f"export-{layout}.{fmt}"
        made = cli("export", release, "--scheme", SCHEME, "--fold", 0, "--role", "test",
                   "--layout", layout, "--format", fmt, "--out", out)
        check(made.returncode == 0, f"export {layout} {fmt} {made.stderr[-200:]}")
        sources[f"export {layout} {fmt}"] = (out, fmt)
    out = work / "export-normalized"
    made = cli("export", release, "--scheme", SCHEME, "--fold", 0, "--role", "test", "--out", out)
    check(made.returncode == 0, f"export normalized {made.stderr[-200:]}")
    sources["export normalized labels.parquet"] = (out / "labels.parquet", "parquet")
    table_path = work / "release-table-takes.parquet"
    pq.write_table(datagrace.open(release).table("takes"), table_path)
    sources["Release.table('takes')"] = (table_path, "parquet")
    for name, (path, fmt) in sources.items():
        original = pq.read_table(path) if fmt == "parquet" else pacsv.read_csv(path)
        for reader, (read_parquet, read_csv) in READERS.items():
            frame = (read_parquet if fmt == "parquet" else read_csv)(str(path))
            out = work / f"back-{reader}.parquet"
            write(frame, out, "parquet")
            problem = same_values(original, pq.read_table(out))
            check(not problem, f"{name} → {reader} → parquet: values equal {problem}")


def main():
    work = Path(sys.argv[1]).resolve()
    work.mkdir(parents=True, exist_ok=True)
    made = cli("synth", work / "raw", "--participants", 3, "--seconds", 3, "--seed", 0)
    check(made.returncode == 0, "synth")
    made = cli("release", work / "raw", "--version", "1.0.0", "--out", work / "releases")
    check(made.returncode == 0, f"release {made.stderr[-200:]}")
    release = work / "releases/datagrace-1.0.0"
    print(f"pandas {pd.__version__}, polars {pl.__version__}, duckdb {duckdb.__version__}, "
          f"pyarrow {pa.__version__}")
    started = time.perf_counter()
    predictions_matrix(release, work)
    print(f"predictions: {time.perf_counter() - started:.0f} s")
    started = time.perf_counter()
    exports_matrix(release, work)
    print(f"exports: {time.perf_counter() - started:.0f} s")
    print(f"{len(passed)} passed, {len(failures)} failed")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
