#!/usr/bin/env python3
"""datagrace's one-class SVM against scikit-learn's OneClassSVM, side by side.

Inputs: solved-angle tables (keyvanian or ISB column names), or angle tables written by
`datagrace angles` (only rows with usable == true are fitted, as datagrace does), or
`--synth`, which writes a full-scale synthetic take (--seconds 180) and its angles first.
For each table: fit both (RBF, gamma 0.0003, nu 0.01, the given tol) on the
same frames, compare support-vector count and rho, and the sign of the decision on a
steps^4 grid over the file's bounding box (points with |f| < 1e-3 excluded); with
--tight also refit both at tol 1e-7 and compare decision values. Prints fit time, grid
time and peak memory of each, and their ratios. Fit times are the best of --fit-runs
(default 3) on both sides: this machine's speed drifts from one second to the next.

Targets (docs/from.md): the same SV count, rho within 1e-12 relative, sign agreement
>= 99.99%, at tol 1e-7 decision values within 1e-6. Exits 1 if a target is missed.

usage: svm_vs_sklearn.py DATAGRACE_BIN FILE.csv [...] [--steps 20] [--tight] [--json FILE]
(--json writes the timing rows scripts/bench puts in its table)
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from sklearn.svm import OneClassSVM

KEYVANIAN = ["shoulder_rotation_deg", "shoulder_abduction_deg", "shoulder_flexion_deg", "elbow_flexion_deg"]
ISB = ["plane_of_elevation_deg", "elevation_deg", "axial_rotation_deg", "elbow_flexion_deg"]


def training_frames(path):
    table = pd.read_csv(path)
    if "usable" in table:
        table = table[table.usable.astype(str).str.lower() == "true"]
    cols = KEYVANIAN if KEYVANIAN[0] in table else ISB
    return table[cols].to_numpy()


def sklearn_worker(path, tol, lo, hi, steps, fit_runs):
    """Runs in a child process so that its peak memory is its own."""
    x = training_frames(path)
    fit_s = float("inf")
    for _ in range(fit_runs):
        t0 = time.perf_counter()
        ref = OneClassSVM(kernel="rbf", gamma=0.0003, nu=0.01, tol=tol).fit(x)
        fit_s = min(fit_s, time.perf_counter() - t0)
    grid = mesh(lo, hi, steps)
    t0 = time.perf_counter()
    dec = ref.decision_function(grid)
    grid_s = time.perf_counter() - t0
    return ref, dec, fit_s, grid_s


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


def grid_eval_seconds(grid_eval, model, lo, hi, steps, corner):
    """The fastest of 3 in-process evaluations of the mesh (datasets/examples/grid_eval.rs)."""
    out = subprocess.run([grid_eval, model, corner(lo), corner(hi), str(steps), "3"],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out)["seconds"]


def compare(binary, path, steps, tol, tmp, grid_eval=None, fit_runs=1):
    x = training_frames(path)
    model = os.path.join(tmp, "model.json")
    fits = []
    for _ in range(fit_runs):
        if os.path.exists(model):
            os.remove(model)
        fits.append(run([binary, "from", "fit", path, "--out", model, "--tol", str(tol)]))
    dg_fit, dg_mem = min(f[0] for f in fits), fits[0][1]
    ours = json.load(open(model))
    lo, hi = ours["bounds"]["min"], ours["bounds"]["max"]
    # scikit-learn in a child process, measured like datagrace: wall time and peak RSS.
    result = os.path.join(tmp, "sklearn.npz")
    _, sk_mem = run([sys.executable, __file__, "--worker", path, str(tol), json.dumps([lo, hi, steps]), result,
                     str(fit_runs)])
    saved = np.load(result)
    sk_fit, sk_grid, sk_dec = float(saved["fit_s"]), float(saved["grid_s"]), saved["decision"]
    n_sk_sv, sk_rho = int(saved["n_sv"]), float(saved["rho"])
    out = os.path.join(tmp, "grid.parquet")
    corner = lambda c: ",".join(repr(v) for v in c)
    dg_grid, _ = run([binary, "from", "grid", model, "--min=" + corner(lo), "--max=" + corner(hi),
                      "--steps", str(steps), "--out", out])
    dg_dec = pq.read_table(out, columns=["decision"]).column("decision").to_numpy()
    evaluation = grid_eval_seconds(grid_eval, model, lo, hi, steps, corner) if grid_eval else None
    sure = (np.abs(sk_dec) >= 1e-3) & (np.abs(dg_dec) >= 1e-3)
    agree = np.mean(np.sign(sk_dec[sure]) == np.sign(dg_dec[sure]))
    n_sv, sk_sv = len(ours["dual_coef"]), n_sk_sv
    rho_rel = abs(ours["rho"] - sk_rho) / abs(sk_rho)
    return dict(file=os.path.basename(path), frames=len(x), sv=(n_sv, sk_sv), rho_rel=rho_rel, agree=agree,
                max_dec=np.abs(sk_dec - dg_dec).max(), fit=(dg_fit, sk_fit), grid=(dg_grid, sk_grid),
                evaluation=evaluation, mem=(dg_mem, sk_mem))


def worker(argv):
    path, tol, box, result, fit_runs = argv
    lo, hi, steps = json.loads(box)
    ref, dec, fit_s, grid_s = sklearn_worker(path, float(tol), lo, hi, steps, int(fit_runs))
    np.savez(result, decision=dec, fit_s=fit_s, grid_s=grid_s, n_sv=len(ref.support_), rho=ref.offset_[0])


def synth_angles(binary, tmp):
    raw = os.path.join(tmp, "synth")
    subprocess.run([binary, "synth", raw, "--participants", "1", "--seconds", "180"], check=True, capture_output=True)
    take = os.path.join(raw, "takes", sorted(os.listdir(os.path.join(raw, "takes")))[0])
    angles = os.path.join(tmp, "synth_" + os.path.basename(take))
    subprocess.run([binary, "angles", take, "--out", angles], check=True, capture_output=True)
    return angles


def timing_rows(r, steps):
    """Fit and grid times of one file as rows of scripts/bench's table."""
    what = f"{r['file']} ({r['frames']} frames)"
    return [{"benchmark": f"fROM fit, {what}", "measure": "s", "ours": f"{r['fit'][0]:.3f} s",
             "peer": f"{r['fit'][1]:.3f} s", "peer_name": "scikit-learn OneClassSVM.fit",
             "ratio": r["fit"][1] / r["fit"][0]},
            {"benchmark": f"fROM grid {steps}^4 (`from grid`, with its Parquet write), {what}",
             "measure": "s", "ours": f"{r['grid'][0]:.2f} s",
             "peer": f"{r['grid'][1]:.2f} s", "peer_name": "scikit-learn decision_function",
             "ratio": r["grid"][1] / r["grid"][0]}] + \
        ([{"benchmark": f"fROM grid {steps}^4, evaluation only, {what}", "measure": "s",
           "ours": f"{r['evaluation']:.3f} s", "peer": f"{r['grid'][1]:.2f} s",
           "peer_name": "scikit-learn decision_function", "ratio": r["grid"][1] / r["evaluation"]}]
         if r["evaluation"] else [])


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        return worker(sys.argv[2:])
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("files", nargs="*")
    ap.add_argument("--synth", action="store_true", help="also a full-scale synthetic take (180 s)")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--fit-runs", type=int, default=3, help="fit times are the best of this many runs")
    ap.add_argument("--tight", action="store_true")
    ap.add_argument("--json")
    ap.add_argument("--grid-eval", help="datasets' grid_eval example: also time the evaluation alone")
    args = ap.parse_args()
    ok = True
    bench_rows = []
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'file':<36} {'frames':>6} {'SV dg/sk':>11} {'rho rel':>8} {'sign agr':>9} {'fit dg/sk s':>13} "
              f"{'grid dg/sk s':>14} {'grid x':>7} {'peak MB dg/sk':>14}")
        files = list(args.files) + ([synth_angles(args.binary, tmp)] if args.synth else [])
        for path in files:
            r = compare(args.binary, path, args.steps, 1e-3, tmp, args.grid_eval, args.fit_runs)
            good = r["sv"][0] == r["sv"][1] and r["rho_rel"] <= 1e-12 and r["agree"] >= 0.9999
            ok &= good
            bench_rows += timing_rows(r, args.steps)
            print(f"{r['file']:<36} {r['frames']:>6} {r['sv'][0]:>5}/{r['sv'][1]:<5} {r['rho_rel']:8.1e} "
                  f"{100 * r['agree']:8.4f}% {r['fit'][0]:6.2f}/{r['fit'][1]:<6.2f} {r['grid'][0]:6.2f}/{r['grid'][1]:<7.2f}"
                  f" {r['grid'][1] / r['grid'][0]:6.1f} {r['mem'][0]:6.0f}/{r['mem'][1]:<6.0f} {'ok' if good else 'MISSED'}")
            if args.tight:
                t = compare(args.binary, path, min(args.steps, 12), 1e-7, tmp)
                tight_ok = t["max_dec"] < 1e-6
                ok &= tight_ok
                print(f"  tol 1e-7: max |decision diff| on the grid = {t['max_dec']:.2e} {'ok' if tight_ok else 'MISSED'}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(bench_rows, f, indent=1)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
