#!/usr/bin/env python3
"""The Python package at full scale (docs/python.md, "Memory"): peak RSS and wall time of
the documented snippets, each in a fresh interpreter, on a DataGRACE-sized release (the
demo's). Run it with the interpreter of a venv the wheel is installed in:

    python scripts/python_memory.py datagrace-demo/releases/datagrace-1.0.0

1. fold("leave-one-user-out", 0).to_numpy(): peak RSS of the whole process.
2. evaluate() of a leave-one-user-out predictions DataFrame (every user's labels, 42 M
   rows, user_id as text): the DataFrame's own size, then the time and the peak RSS the
   call adds on top of the process with the frame loaded.
It prints one JSON object and fails when a figure is over the issue's bound.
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

EVALUATE = r"""
import datagrace, json, resource, sys, time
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
print(json.dumps({"rows": len(frame), "frame_mb": frame_mb, "rss_before_mb": before,
                  "seconds": seconds, "peak_mb": peak, "added_mb": peak - before,
                  "mean_nmcc": report["mean"]}))
"""


def run(snippet, release):
    out = subprocess.run([sys.executable, "-c", snippet, release], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)


def main():
    release = sys.argv[1]
    results = {"to_numpy": run(TO_NUMPY, release), "evaluate_pandas": run(EVALUATE, release)}
    print(json.dumps(results, indent=2))
    failures = []
    if results["to_numpy"]["peak_mb"] > 1.5 * 1024:
        failures.append("to_numpy over 1.5 GB")
    e = results["evaluate_pandas"]
    if e["seconds"] > 5 or e["added_mb"] > 1024:
        failures.append("evaluate over 5 s or over 1 GB on top of the frame")
    if failures:
        sys.exit("; ".join(failures))


if __name__ == "__main__":
    main()
