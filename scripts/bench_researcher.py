#!/usr/bin/env python3
"""Benchmark: the researcher path on a release, datagrace beside the usual Python tools.

Rows (each side a child process; wall time and peak RSS from wait4):
  * export of a leave-one-user-out train fold, normalized — peer: pyarrow reads the
    release's labels, filters the fold's users and writes them (the same labels table);
  * the same fold wide (σ and θ on every row) — peer: a polars lazy join sunk to Parquet;
  * loading the normalized fold in numpy as docs/researchers.md shows — peer:
    pyarrow.parquet.read_table of the wide file (skipped where it would not fit in memory);
  * eval of a whole LOUO predictions file (the `condition` baseline) — peer: pandas
    merges predictions and labels and scikit-learn's matthews_corrcoef scores each fold.

usage:
  bench_researcher.py DATAGRACE_BIN --participants 11 --seconds 60 --json OUT
  bench_researcher.py peer-export|peer-wide|peer-eval|load ARGS…   (the peers alone)
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def measured(cmd):
    start = time.perf_counter()
    proc = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{cmd[0]} failed:\n{proc.stderr.read()}")
    return wall, usage.ru_maxrss / 1024


def train_users(release):
    import pyarrow.parquet as pq
    s = pq.read_table(release / "splits.parquet").to_pandas()
    test = set(s[(s.scheme == "leave-one-user-out") & (s.fold == 0)].user_id)
    users = pq.read_table(release / "takes.parquet", columns=["user_id"]).column(0).to_pylist()
    return sorted(u for u in users if u not in test)


def peer_export(release, out):
    import pyarrow.compute as pc
    import pyarrow.parquet as pq
    users = train_users(release)
    labels = pq.read_table(release / "labels.parquet")
    pq.write_table(labels.filter(pc.is_in(labels["user_id"], value_set=__import__("pyarrow").array(users))),
                   out, compression="zstd")


def peer_wide(release, out):
    import polars as pl
    users = train_users(release)
    sv = pl.read_parquet(release / "score_vectors.parquet")
    sigma = sv.pivot(on="item_id", index="user_id", values="sigma")
    sigma = sigma.rename({c: f"sigma_{c}" for c in sigma.columns if c != "user_id"})
    grid = pl.scan_parquet(release / "grid.parquet").filter(pl.col("in_union")).drop("in_union")
    (pl.scan_parquet(release / "labels.parquet").filter(pl.col("user_id").is_in(users))
     .join(sigma.lazy(), on="user_id").join(grid, on="grid_id")
     .sink_parquet(out, compression="zstd"))


def peer_eval(release, predictions):
    import pandas as pd
    from sklearn.metrics import matthews_corrcoef
    labels = pd.read_parquet(release / "labels.parquet")
    pred = pd.read_parquet(predictions, columns=["fold", "user_id", "grid_id", "label"])
    m = pred.merge(labels, on=["user_id", "grid_id"], suffixes=("_pred", ""))
    scores = [(matthews_corrcoef(g["label"].astype(int), g["label_pred"]) + 1) / 2 for _, g in m.groupby("fold")]
    print(sum(scores) / len(scores))


def load(fold):
    sys.path.insert(0, str(HERE / "interop"))
    from researcher_snippet import snippet
    exec(compile(snippet(), "docs/researchers.md", "exec"), {"fold": Path(fold)})


def row(benchmark, measure, ours, peer, peer_name, unit):
    return {"benchmark": benchmark, "measure": measure, "ours": f"{ours:.1f} {unit}",
            "peer": f"{peer:.1f} {unit}" if peer is not None else "—", "peer_name": peer_name,
            "ratio": peer / ours if peer is not None else None}


def pair(name, ours, peer, peer_name):
    return [row(name, "wall", ours[0], peer and peer[0], peer_name, "s"),
            row(name, "peak RSS", ours[1], peer and peer[1], peer_name, "MiB")]


def bench(args):
    binary, py, me = args.bin, sys.executable, Path(__file__)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        subprocess.run([binary, "synth", tmp / "raw", "--participants", args.participants, "--seconds",
                        args.seconds], check=True, capture_output=True)
        subprocess.run([binary, "release", tmp / "raw", "--version", "1.0.0", "--out", tmp / "rel"],
                       check=True, capture_output=True)
        release = tmp / "rel" / "datagrace-1.0.0"
        fold = ["--scheme", "leave-one-user-out", "--fold", "0", "--role", "train"]
        rows = []
        ours = measured([binary, "export", release, *fold, "--out", tmp / "normalized"])
        peer = measured([py, me, "peer-export", release, tmp / "peer-labels.parquet"])
        rows += pair("export LOUO train fold, normalized", ours, peer, "pyarrow filter + write")
        ours = measured([binary, "export", release, *fold, "--layout", "wide", "--out", tmp / "wide.parquet"])
        peer = measured([py, me, "peer-wide", release, tmp / "peer-wide.parquet"])
        rows += pair("export LOUO train fold, wide", ours, peer, "polars lazy join + sink")
        points = int(json.loads(subprocess.run([binary, "info", release, "--json"], check=True,
                                               capture_output=True, text=True).stdout)["union_points"])
        wide_gib = points * len(train_users(release)) * 54 * 8 / 2**30
        ours = measured([py, me, "load", tmp / "normalized"])
        peer = measured([py, me, "read-wide", tmp / "wide.parquet"]) if wide_gib < 6 else None
        rows += pair("load the fold in numpy (docs snippet)", ours, peer,
                     "pyarrow read_table(wide)" if peer else f"pyarrow read_table(wide): skipped, ≈{wide_gib:.0f} GiB")
        subprocess.run([binary, "baseline", release, "--scheme", "leave-one-user-out", "--method", "condition",
                        "--out", tmp / "pred.parquet"], check=True, capture_output=True)
        ours = measured([binary, "eval", release, "--scheme", "leave-one-user-out", "--predictions",
                         tmp / "pred.parquet"])
        peer = measured([py, me, "peer-eval", release, tmp / "pred.parquet"])
        rows += pair("eval a whole LOUO predictions file", ours, peer, "pandas merge + sklearn MCC")
    json.dump(rows, open(args.json, "w"), indent=1)


def main():
    if len(sys.argv) > 1 and sys.argv[1] in ("peer-export", "peer-wide", "peer-eval", "load", "read-wide"):
        what, *rest = sys.argv[1:]
        if what == "read-wide":
            import pyarrow.parquet as pq
            pq.read_table(rest[0])
        elif what == "load":
            load(rest[0])
        else:
            {"peer-export": peer_export, "peer-wide": peer_wide, "peer-eval": peer_eval}[what](
                Path(rest[0]), Path(rest[1]))
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("bin")
    ap.add_argument("--participants", default="11")
    ap.add_argument("--seconds", default="60")
    ap.add_argument("--json", required=True)
    bench(ap.parse_args())


if __name__ == "__main__":
    main()
