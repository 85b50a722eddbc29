#!/usr/bin/env python3
"""GRACE's learning curve on users held out of training: nMCC against epochs.

Trains `datagrace baseline --method grace` on the benchmark scheme's fold of one seed
(its training users) for 1, 2, … epochs and scores each model on that fold's held-out
users only (`datagrace eval --scheme benchmark --seed S`). The seed should be one whose
scores nobody reports as a result, so that no choice is made on a test fold. A run of E
epochs draws the same numbers in the same order as the first E epochs of a longer run,
so each point is the longer run's model after E epochs. condition's and user-agnostic's
nMCC on the same users are printed beside it.

usage:
  grace_learning_curve.py DATAGRACE_BIN RELEASE WORK [--seed 1] [--epochs 1 2 3 5 10] [--json OUT]
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path


def run(cmd):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(map(str, cmd))} failed:\n{proc.stderr}")
    return proc.stdout


def score(binary, release, seed, out, method, *extra):
    run([binary, "baseline", release, "--scheme", "benchmark", "--seed", seed, "--method", method,
         *extra, "--out", out, "--force"])
    report = json.loads(run([binary, "eval", release, "--scheme", "benchmark", "--seed", seed,
                             "--predictions", out, "--json"]))
    return report["mean"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("release", type=Path)
    ap.add_argument("work", type=Path)
    ap.add_argument("--seed", default="1")
    ap.add_argument("--epochs", type=int, nargs="+", default=[1, 2, 3, 5, 7, 10])
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    rows = {m: score(a.binary, a.release, a.seed, a.work / f"{m}.parquet", m)
            for m in ("user-agnostic", "condition")}
    curve = []
    for e in a.epochs:
        nmcc = score(a.binary, a.release, a.seed, a.work / f"grace-{e}.parquet", "grace",
                     "--epochs", e)
        curve.append({"epochs": e, "nmcc": nmcc})
        print(f"grace, {e} epoch(s): nMCC {nmcc:.4f}", file=sys.stderr)
    print(f"held-out users of benchmark seed {a.seed}: user-agnostic {rows['user-agnostic']:.4f}, "
          f"condition {rows['condition']:.4f}")
    print("| epochs | " + " | ".join(str(c["epochs"]) for c in curve) + " |")
    print("|---|" + "---|" * len(curve))
    print("| grace nMCC | " + " | ".join(f"{c['nmcc']:.4f}" for c in curve) + " |")
    if a.json:
        a.json.write_text(json.dumps({"seed": a.seed, "baselines": rows, "grace": curve}, indent=2))


if __name__ == "__main__":
    main()
