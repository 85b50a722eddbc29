#!/usr/bin/env python3
"""The Python package at full scale (docs/python.md, "Memory"): peak RSS and wall time of
the documented snippets, each in a fresh interpreter, on a DataGRACE-sized release (the
demo's). Run it with the interpreter of a venv the wheel is installed in:

    python scripts/python_memory.py datagrace-demo/releases/datagrace-1.0.0

1. fold("leave-one-user-out", 0).to_numpy(): wall time (open and verify included) and
   peak RSS of the whole process; bounds 3 s and 1 GB.
2. fold("leave-one-user-out", 0).batches(): wide rows per second over the whole fold,
   default batch size; bound 50 M rows/s.
3. evaluate() of a leave-one-user-out predictions DataFrame (every user's labels, 42 M
   rows, user_id as text): the DataFrame's own size, then the time and the peak RSS the
   call adds on top of the process with the frame loaded; bounds 5 s and 1 GB. The
   pandas of the venv decides what the frame's user_id is (pandas 2: object strings;
   pandas 3: its string dtype), and the JSON says which pandas it was.
It prints one JSON object and fails when a figure is over its bound.
"""
import json
import os
import subprocess
import sys
import time

TO_NUMPY = r"""
import datagrace, json, resource, sys, time
start = time.perf_counter()
release = datagrace.open(sys.argv[1])
arrays = release.fold("leave-one-user-out", 0).to_numpy()
print(json.dumps({"rows": len(arrays.label), "users": len(arrays.user_ids),
                  "seconds": time.perf_counter() - start,
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""

BATCHES = r"""
import datagrace, json, sys, time
fold = datagrace.open(sys.argv[1]).fold("leave-one-user-out", 0)
fold.users, fold.points
start = time.perf_counter()
rows = sum(b.num_rows for b in fold.batches())
seconds = time.perf_counter() - start
print(json.dumps({"rows": rows, "seconds": seconds, "rows_per_second": rows / seconds}))
"""

EVALUATE = r"""
import datagrace, json, resource, sys, time
import pandas
import pyarrow.parquet as pq
release = datagrace.open(sys.argv[1])
frame = pq.read_table(f"{sys.argv[1]}/labels.parquet").to_pandas()
frame_mb = frame.memory_usage(deep=True).sum() / 2**20
def rss_mb():
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
before = rss_mb()
# The peak so far, forgotten: what the call adds is measured from here.
open("/proc/self/clear_refs", "w").write("5")
start = time.perf_counter()
report = datagrace.evaluate(release, "leave-one-user-out", frame)
seconds = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
for line in open("/proc/self/status"):
    if line.startswith("VmHWM:"):
        peak = int(line.split()[1]) / 1024
print(json.dumps({"pandas": pandas.__version__, "user_id_dtype": str(frame["user_id"].dtype),
                  "rows": len(frame), "frame_mb": frame_mb, "rss_before_mb": before,
                  "seconds": seconds, "peak_mb": peak, "added_mb": peak - before,
                  "mean_nmcc": report["mean"]}))
"""


def run(snippet, release):
    out = subprocess.run([sys.executable, "-c", snippet, release], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)


def main():
    release = sys.argv[1]
    results = {
        "to_numpy": run(TO_NUMPY, release),
        "batches": run(BATCHES, release),
        "evaluate_pandas": run(EVALUATE, release),
    }
    print(json.dumps(results, indent=2))
    failures = []
    t = results["to_numpy"]
    if t["seconds"] > 3 or t["peak_mb"] > 1024:
        failures.append("to_numpy over 3 s or over 1 GB")
    if results["batches"]["rows_per_second"] < 50e6:
        failures.append("batches under 50 M rows/s")
    e = results["evaluate_pandas"]
    if e["seconds"] > 5 or e["added_mb"] > 1024:
        failures.append("evaluate over 5 s or over 1 GB on top of the frame")
    if failures:
        sys.exit("; ".join(failures))


if __name__ == "__main__":
    main()
