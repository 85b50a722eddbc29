#!/usr/bin/env python3
"""Predictions files as other programs write them, scored by `datagrace eval`.

`datagrace baseline` writes one fold scheme's predictions (zstd, datagrace's own
writer); the same rows are then written again by pyarrow (every codec, dictionary or
plain, data page v1 or v2, string, large_string and string_view ids), pandas, polars and
duckdb (each with its defaults, then duckdb with every codec it has), with labels or
probabilities. Every file must be accepted and score exactly what the original scores.
Prints one line per writer and codec, then how many were accepted; exits 1 on the first
file that is refused or scored differently.

usage: predictions_writers.py BIN RELEASE_DIR
"""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import duckdb
import pandas as pd
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq

SCHEME = "leave-one-user-out"
CODECS = ["snappy", "gzip", "brotli", "lz4", "lz4_raw", "zstd", "none"]


def scores(binary, release, predictions):
    """eval's folds and mean for a predictions file; exits naming it if refused."""
    r = subprocess.run(
        [binary, "eval", release, "--scheme", SCHEME, "--predictions", predictions, "--json"],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        print(f"FAIL {predictions.name}: eval exited {r.returncode}: {r.stderr.strip()}")
        sys.exit(1)
    report = json.loads(r.stdout)
    return report["folds"], report["mean"], report["sd"]


def codecs_of(path):
    """The codecs the file's column chunks name, as its footer spells them (duckdb reads
    the footer itself: pyarrow names LZ4 and LZ4_RAW alike)."""
    found = duckdb.execute(
        f"SELECT DISTINCT compression FROM parquet_metadata('{path}') ORDER BY 1").fetchall()
    return ",".join(c for (c,) in found)


def pyarrow_variants(table, out):
    """(name, path) of the rows written by pyarrow: every codec both as pyarrow's default
    (dictionary, data page v1) and plain on data page v2, then each string type in both
    encodings."""
    layouts = [(codec, dictionary, page, "string") for codec in CODECS
               for dictionary, page in ((True, "1.0"), (False, "2.0"))]
    layouts += [("snappy", dictionary, "2.0", strings) for dictionary in (True, False)
                for strings in ("large_string", "string_view")]
    ids = table.column("user_id")
    for codec, dictionary, page, strings in layouts:
        kind = {"string": pa.string(), "large_string": pa.large_string(),
                "string_view": pa.string_view()}[strings]
        t = table.set_column(0, pa.field("user_id", kind, nullable=False), ids.cast(kind))
        name = f"pyarrow-{codec}-{'dict' if dictionary else 'plain'}-v{page}-{strings}"
        path = out / f"{name}.parquet"
        pq.write_table(t, path, compression=codec, use_dictionary=dictionary,
                       data_page_version=page, row_group_size=1 << 18)
        yield name, path


def main():
    binary, release = sys.argv[1], Path(sys.argv[2])
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        original = out / "datagrace.parquet"
        r = subprocess.run([binary, "baseline", release, "--scheme", SCHEME,
                            "--method", "user-agnostic", "--out", original],
                           capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"baseline failed: {r.stderr}")
        want = scores(binary, release, original)
        # What a researcher writes: the test user, the point and the label, no fold columns.
        rows = pq.read_table(original, columns=["user_id", "grid_id", "label"])
        rows = rows.replace_schema_metadata(None)
        files = list(pyarrow_variants(rows, out))

        frame = rows.to_pandas()
        frame["label"] = frame["label"].astype("int64")
        path = out / "pandas-default.parquet"
        frame.to_parquet(path)
        files.append(("pandas-default", path))
        path = out / "pandas-probability.parquet"
        frame.assign(probability=frame["label"] * 0.8 + 0.1).drop(columns="label").to_parquet(path)
        files.append(("pandas-probability", path))
        path = out / "pandas-pyarrow-strings.parquet"
        frame.astype({"user_id": "string[pyarrow]"}).to_parquet(path)
        files.append(("pandas-pyarrow-strings", path))

        lazy = pl.from_arrow(rows)
        path = out / "polars-default.parquet"
        lazy.write_parquet(path)
        files.append(("polars-default", path))
        path = out / "polars-probability.parquet"
        lazy.with_columns((pl.col("label").cast(pl.Float32) * 0.8 + 0.1).alias("probability")) \
            .drop("label").write_parquet(path)
        files.append(("polars-probability", path))

        con = duckdb.connect()
        con.register("rows", rows)
        path = out / "duckdb-default.parquet"
        con.execute(f"COPY rows TO '{path}' (FORMAT parquet)")
        files.append(("duckdb-default", path))
        for codec in ["snappy", "gzip", "zstd", "brotli", "lz4", "lz4_raw", "uncompressed"]:
            path = out / f"duckdb-{codec}.parquet"
            con.execute(f"COPY rows TO '{path}' (FORMAT parquet, COMPRESSION {codec})")
            files.append((f"duckdb-{codec}", path))

        for name, path in files:
            got = scores(binary, release, path)
            if got != want:
                print(f"FAIL {name}: scored {got[1]} ± {got[2]}, the original {want[1]} ± {want[2]}")
                sys.exit(1)
            print(f"ok   {name:48} {codecs_of(path)}")
        print(f"ok   {len(files)} writer/codec/layout combinations accepted, each scoring "
              f"nMCC {want[1]:.6f} ± {want[2]:.6f} as datagrace's own file does")


if __name__ == "__main__":
    main()
