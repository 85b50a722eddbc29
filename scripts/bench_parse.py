#!/usr/bin/env python3
"""Parse throughput of a full-scale Motive CSV take: datagrace side by side with
pandas.read_csv and polars.read_csv, as a user would write them, in one run.

Writes a `--seconds 180` synthetic study (one participant), then times the fastest of N
runs of each reader, taken in turns (the machine's speed drifts within a minute; in turns,
every reader sees the same drift):
  datagrace  `datagrace inspect TAKE`   (full parse into typed bone/marker tracks, plus
                                         per-marker coverage; includes process start-up)
  pandas     pd.read_csv(TAKE, skiprows=6)
  polars     pl.read_csv(TAKE, skip_rows=6)  (polars counts the blank line 2 itself)
and prints MB/s and the ratio to pandas.

usage: bench_parse.py [--bin target/release/datagrace] [--runs 7] [--seconds 180] [--json FILE]
(--json writes the rows scripts/bench puts in its table)
"""
import argparse
import json
import os
import platform
import subprocess
import tempfile
import time


def best_in_turns(runs, readers):
    """(name, fastest seconds) of each (name, fn), the readers run in turns."""
    best = {name: float("inf") for name, _ in readers}
    for _ in range(runs):
        for name, fn in readers:
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return list(best.items())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/datagrace")
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--seconds", type=float, default=180)
    ap.add_argument("--json")
    args = ap.parse_args()
    import pandas as pd
    import polars as pl

    with tempfile.TemporaryDirectory() as tmp:
        raw = os.path.join(tmp, "raw")
        subprocess.run([args.bin, "synth", raw, "--participants", "1", "--seconds", str(args.seconds)], check=True,
                       capture_output=True)
        take = os.path.join(raw, "takes", sorted(os.listdir(os.path.join(raw, "takes")))[0])
        mb = os.path.getsize(take) / 1e6

        rows = {}

        def ours():
            subprocess.run([args.bin, "inspect", take], check=True, capture_output=True)

        def with_pandas():
            rows["pandas"] = len(pd.read_csv(take, skiprows=6))

        def with_polars():
            rows["polars"] = pl.read_csv(take, skip_rows=6).height

        results = best_in_turns(args.runs, [("datagrace", ours), ("pandas", with_pandas), ("polars", with_polars)])
        assert rows["pandas"] == rows["polars"], rows
        print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
              f"pandas {pd.__version__}, polars {pl.__version__}")
        print(f"take: {mb:.1f} MB, {rows['pandas']} frames")
        pandas_time = dict(results)["pandas"]
        print(f"{'reader':<10} {'seconds':>8} {'MB/s':>8} {'vs pandas':>10}")
        for name, t in results:
            print(f"{name:<10} {t:8.3f} {mb / t:8.1f} {pandas_time / t:9.2f}x")
        if args.json:
            ours = dict(results)["datagrace"]
            rows = [{"benchmark": f"parse one Motive CSV take ({mb:.0f} MB)", "measure": "MB/s",
                     "ours": f"{mb / ours:.0f} MB/s", "peer": f"{mb / t:.0f} MB/s", "peer_name": name,
                     "ratio": t / ours} for name, t in results if name != "datagrace"]
            with open(args.json, "w") as f:
                json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
