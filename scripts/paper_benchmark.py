#!/usr/bin/env python3
"""The paper's experiment table on a release: for each split scheme, the four methods'
predictions (`datagrace baseline`), then `datagrace compare` on them, as one Markdown row.

Each method runs as its own child process; its wall time, CPU time and peak RSS come from
wait4. Predictions are kept in WORK (one directory per scheme), so a row can be rerun alone.

usage:
  paper_benchmark.py DATAGRACE_BIN RELEASE WORK [--scheme S …] [--points-per-user N] [--json OUT]
"""
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

SCHEMES = ["leave-one-user-out", "held-out-participant", "held-out-condition", "within-condition"]
METHODS = ["user-agnostic", "condition", "score-knn", "grace"]
BASELINES = METHODS[:-1]


def output(cmd):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stderr}")
    return proc.stdout


def run_method(binary, release, scheme, method, out, points):
    cmd = [binary, "baseline", release, "--scheme", scheme, "--method", method,
           "--out", out, "--force"]
    if method == "grace" and points:
        cmd += ["--points-per-user", points]
    start = time.perf_counter()
    proc = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{' '.join(map(str, cmd))} failed:\n{proc.stderr.read()}")
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime,
            "peak_rss_mb": usage.ru_maxrss / 1024}


def row(binary, release, work, scheme, points):
    folder = work / scheme
    folder.mkdir(parents=True, exist_ok=True)
    files = {m: folder / f"{m}.parquet" for m in METHODS}
    costs = {}
    for method in METHODS:
        costs[method] = run_method(binary, release, scheme, method, files[method], points)
        print(f"{scheme} {method}: {costs[method]['wall_s']:.1f} s, "
              f"{costs[method]['peak_rss_mb']:.0f} MB", file=sys.stderr)
    cmd = [binary, "compare", release, "--scheme", scheme, "--json"]
    for method in METHODS:
        cmd += ["--predictions", files[method]]
    report = json.loads(output(cmd))
    by_file = {Path(m["predictions"]).stem: m for m in report["methods"]}
    tests = {}
    for pair in report["pairs"]:
        a, b = Path(pair["a"]).stem, Path(pair["b"]).stem
        if "grace" in (a, b):
            other = b if a == "grace" else a
            tests[other] = {"t": pair["t_test"]["t"], "df": pair["t_test"]["df"],
                            "p": pair["t_test"]["p"], "wilcoxon_p": pair["wilcoxon"]["p"]}
    return {"scheme": scheme, "folds": len(by_file["grace"]["folds"]),
            "methods": {m: {"mean": by_file[m]["mean"], "sd": by_file[m]["sd"], **costs[m]}
                        for m in METHODS},
            "grace_vs": tests}


def p_text(p):
    return "—" if p != p else (f"{p:.2g}" if p >= 1e-3 else f"{p:.1e}")


def markdown(rows):
    head = ("| scheme | folds | " + " | ".join(METHODS)
            + " | p grace vs " + " | p vs ".join(BASELINES) + " |")
    lines = [head, "|" + "---|" * (2 + len(METHODS) + len(BASELINES))]
    for r in rows:
        cells = [r["scheme"], str(r["folds"])]
        cells += [f"{r['methods'][m]['mean']:.4f} ± {r['methods'][m]['sd']:.4f}" for m in METHODS]
        cells += [p_text(r["grace_vs"][b]["p"]) for b in BASELINES]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("binary")
    ap.add_argument("release", type=Path)
    ap.add_argument("work", type=Path)
    ap.add_argument("--scheme", action="append", choices=SCHEMES)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--points-per-user", help="grace's points per user and epoch")
    a = ap.parse_args()
    rows = [row(a.binary, a.release, a.work, s, a.points_per_user) for s in (a.scheme or SCHEMES)]
    if a.json:
        a.json.write_text(json.dumps(rows, indent=2) + "\n")
    print(markdown(rows))


if __name__ == "__main__":
    main()
