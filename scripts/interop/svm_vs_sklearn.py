#!/usr/bin/env python3
"""datagrace's one-class SVM against scikit-learn's OneClassSVM, side by side.

For each solved-angle table: fit both (RBF, gamma 0.0003, nu 0.01, the given tol) on the
same frames, compare support-vector count and rho, and the sign of the decision on a
steps^4 grid over the file's bounding box (points with |f| < 1e-3 excluded); with
--tight also refit both at tol 1e-7 and compare decision values. Prints fit time, grid
time and peak memory of each, and their ratios.

Targets (docs/from.md): SV count within 1%, rho within 1e-3 relative, sign agreement
>= 99.99%, at tol 1e-7 decision values within 1e-6. Exits 1 if a target is missed.

usage: svm_vs_sklearn.py DATAGRACE_BIN FILE.csv [...] [--steps 20] [--tight]
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from sklearn.svm import OneClassSVM

COLS = ["shoulder_rotation_deg", "shoulder_abduction_deg", "shoulder_flexion_deg", "elbow_flexion_deg"]


def run(cmd):
    """Runs a command; returns (seconds, peak RSS in MB)."""
    t0 = time.perf_counter()
    out = subprocess.run(["/usr/bin/time", "-f", "%M", *cmd], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed: {out.stderr}")
    return time.perf_counter() - t0, int(out.stderr.strip().splitlines()[-1]) / 1024


def mesh(lo, hi, steps):
    axes = [np.linspace(lo[d], hi[d], steps) for d in range(4)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 4)


def compare(binary, path, steps, tol, tmp):
    x = pd.read_csv(path)[COLS].to_numpy()
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    ref = OneClassSVM(kernel="rbf", gamma=0.0003, nu=0.01, tol=tol).fit(x)
    sk_fit = time.perf_counter() - t0
    model = os.path.join(tmp, "model.json")
    dg_fit, dg_mem = run([binary, "from", "fit", path, "--out", model, "--tol", str(tol)])
    ours = json.load(open(model))
    lo, hi = ours["bounds"]["min"], ours["bounds"]["max"]
    grid = mesh(lo, hi, steps)
    t0 = time.perf_counter()
    sk_dec = ref.decision_function(grid)
    sk_grid = time.perf_counter() - t0
    sk_mem = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 - rss0, 0)
    out = os.path.join(tmp, "grid.parquet")
    corner = lambda c: ",".join(repr(v) for v in c)
    dg_grid, _ = run([binary, "from", "grid", model, "--min=" + corner(lo), "--max=" + corner(hi),
                      "--steps", str(steps), "--out", out])
    dg_dec = pq.read_table(out, columns=["decision"]).column("decision").to_numpy()
    sure = (np.abs(sk_dec) >= 1e-3) & (np.abs(dg_dec) >= 1e-3)
    agree = np.mean(np.sign(sk_dec[sure]) == np.sign(dg_dec[sure]))
    n_sv, sk_sv = len(ours["dual_coef"]), len(ref.support_)
    rho_rel = abs(ours["rho"] - ref.offset_[0]) / abs(ref.offset_[0])
    return dict(file=os.path.basename(path), frames=len(x), sv=(n_sv, sk_sv), rho_rel=rho_rel, agree=agree,
                max_dec=np.abs(sk_dec - dg_dec).max(), fit=(dg_fit, sk_fit), grid=(dg_grid, sk_grid),
                mem=(dg_mem, sk_mem))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("files", nargs="+")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--tight", action="store_true")
    args = ap.parse_args()
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'file':<36} {'frames':>6} {'SV dg/sk':>11} {'rho rel':>8} {'sign agr':>9} {'fit dg/sk s':>13} "
              f"{'grid dg/sk s':>14} {'grid x':>7} {'peak MB dg/sk':>14}")
        for path in args.files:
            r = compare(args.binary, path, args.steps, 1e-3, tmp)
            sv_ok = abs(r["sv"][0] - r["sv"][1]) <= 0.01 * r["sv"][1]
            good = sv_ok and r["rho_rel"] < 1e-3 and r["agree"] >= 0.9999
            ok &= good
            print(f"{r['file']:<36} {r['frames']:>6} {r['sv'][0]:>5}/{r['sv'][1]:<5} {r['rho_rel']:8.1e} "
                  f"{100 * r['agree']:8.4f}% {r['fit'][0]:6.2f}/{r['fit'][1]:<6.2f} {r['grid'][0]:6.2f}/{r['grid'][1]:<7.2f}"
                  f" {r['grid'][1] / r['grid'][0]:6.1f} {r['mem'][0]:6.0f}/{r['mem'][1]:<6.0f} {'ok' if good else 'MISSED'}")
            if args.tight:
                t = compare(args.binary, path, min(args.steps, 12), 1e-7, tmp)
                tight_ok = t["max_dec"] < 1e-6
                ok &= tight_ok
                print(f"  tol 1e-7: max |decision diff| on the grid = {t['max_dec']:.2e} {'ok' if tight_ok else 'MISSED'}")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
