#!/usr/bin/env python3
"""Benchmark: raw study -> release, datagrace beside a Python reference pipeline.

The reference peer does the same steps with the usual tools: pandas reads every Motive
CSV take, numpy/scipy compute the ISB shoulder angles and elbow flexion with plausibility
flags and marker coverage/gap QC, pandas reads the score sheets (CSV and XLSX) and
scikit-learn computes kappa, scikit-learn's OneClassSVM (libsvm) fits every user's fROM,
its decision_function labels the 40^4 Theta_bound mesh, and pyarrow writes the frames,
models, grid and labels tables (zstd) with a SHA256SUMS file.

Both run as child processes on the same raw study; wall time and peak RSS are measured
the same way for each (wait4 rusage of the child). Then `datagrace verify` is timed on
the release beside `sha256sum -c SHA256SUMS`, in MB/s: the fastest of five runs of each,
taken in turns (the first reads the disk, the others the page cache).

usage:
  bench_release.py DATAGRACE_BIN [--participants 11] [--seconds 180] [--raw DIR]
  bench_release.py peer RAW OUT      # the reference pipeline alone
"""
import argparse
import json
import hashlib
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd

STEPS = 40
GAMMA, NU = 0.0003, 0.01
A_THORAX = np.column_stack([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
A_HUMERUS = np.column_stack([[0, 0, 1], [1, 0, 0], [0, 1, 0]])
DOFS = ["plane_of_elevation", "elevation", "axial_rotation", "elbow_flexion"]


# ----------------------------------------------------------------------------- peer
def read_take(path):
    head = pd.read_csv(path, skiprows=2, nrows=5, header=None, dtype=str, keep_default_na=False)
    types, names, comps, axes = (head.iloc[i].tolist() for i in (0, 1, 3, 4))
    data = pd.read_csv(path, skiprows=7, header=None, dtype=np.float64).to_numpy()

    def cols(kind, name_end, comp, ax):
        return [next(j for j in range(len(types))
                     if types[j] == kind and names[j].endswith(name_end) and comps[j] == comp and axes[j] == a)
                for a in ax]

    bones = {b: (data[:, cols("Bone", ":" + b, "Rotation", "XYZW")], data[:, cols("Bone", ":" + b, "Position", "XYZ")])
             for b in ["Chest", "RUArm", "RFArm", "RHand"]}
    markers = sorted({names[j] for j in range(len(types)) if types[j] == "Marker"})
    marker_xyz = {m: data[:, cols("Marker", m, "Position", "XYZ")] for m in markers}
    return data[:, 0].astype(np.int64), data[:, 1], bones, marker_xyz


def marker_qc(marker_xyz, rate):
    rows = []
    for m, xyz in marker_xyz.items():
        present = ~np.isnan(xyz).any(axis=1)
        edges = np.diff(np.r_[0, (~present).astype(np.int8), 0])
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        longest = (ends - starts).max() / rate if len(starts) else 0.0
        rows.append((m, present.mean(), len(starts), longest))
    return rows


def isb_angles(bones, ranges):
    from scipy.spatial.transform import Rotation
    q_chest, _ = bones["Chest"]
    q_uarm, p_uarm = bones["RUArm"]
    _, p_farm = bones["RFArm"]
    _, p_hand = bones["RHand"]
    missing = np.isnan(np.c_[q_chest, q_uarm, p_uarm, p_farm, p_hand]).any(axis=1)
    safe = lambda q: np.where(np.isnan(q), [0, 0, 0, 1], q)
    thorax = Rotation.from_quat(safe(q_chest)).as_matrix() @ A_THORAX
    humerus = Rotation.from_quat(safe(q_uarm)).as_matrix() @ A_HUMERUS
    r = np.einsum("nji,njk->nik", thorax, humerus)
    e = np.degrees(np.arccos(np.clip(r[:, 1, 1], -1, 1)))
    pe = np.degrees(np.arctan2(-r[:, 0, 1], -r[:, 2, 1]))
    ar = np.degrees(np.arctan2(-r[:, 1, 0], r[:, 1, 2]))
    upper, fore = p_farm - p_uarm, p_hand - p_farm
    cos = np.sum(upper * fore, 1) / np.linalg.norm(upper, axis=1) / np.linalg.norm(fore, axis=1)
    flex = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    angles = np.c_[pe, e, ar, flex]
    angles[missing] = np.nan
    lo, hi = np.array([ranges[d][0] for d in DOFS]), np.array([ranges[d][1] for d in DOFS])
    implausible = ((angles < lo) | (angles > hi)).any(axis=1)
    gimbal = (e < 1e-6) | (e > 180 - 1e-6)
    return angles, missing, implausible, gimbal


def kappas(raw):
    from sklearn.metrics import cohen_kappa_score
    sheets = []
    for f in sorted((raw / "scores").iterdir()):
        if f.suffix == ".csv":
            s = pd.read_csv(f)
        elif f.suffix == ".xlsx":
            s = pd.read_excel(f)
        else:
            continue
        s = s.drop(columns=[c for c in ["notes"] if c in s.columns])
        if "item_id" not in s.columns:
            s = s.melt(id_vars=["participant_id", "condition_id", "rater"], var_name="item_id", value_name="score")
        sheets.append(s.dropna(subset=["score"]))
    scores = pd.concat(sheets).astype({"score": int})
    live = scores[scores.rater == "live"]
    video = scores[scores.rater == "video"]
    both = live.merge(video, on=["participant_id", "condition_id", "item_id"], suffixes=("_live", "_video"))
    both["instrument"] = np.where(both.item_id.str.startswith("arat"), "arat", "fma_ue")
    out = {"overall": cohen_kappa_score(both.score_live, both.score_video, labels=[0, 1, 2, 3])}
    for inst, g in both.groupby("instrument"):
        out[inst] = cohen_kappa_score(g.score_live, g.score_video, labels=[0, 1, 2, 3] if inst == "arat" else [0, 1, 2])
    return scores, out


def peer(raw, out):
    import pyarrow as pa
    import pyarrow.parquet as pq
    from sklearn.svm import OneClassSVM

    raw, out = Path(raw), Path(out)
    out.mkdir(parents=True)
    study = tomllib.loads((raw / "study.toml").read_text())
    ranges = study["release"]["plausible_ranges"]
    sessions = pd.read_csv(raw / "sessions.csv", keep_default_na=False)
    sessions = sessions[sessions.status == "ok"]
    frames, usable, qc = [], {}, []
    for s in sessions.itertuples():
        user = f"{s.participant_id}-{s.condition_id}"
        frame, t, bones, marker_xyz = read_take(raw / s.take_file)
        rate = 1.0 / np.median(np.diff(t))
        qc += [(user, *row) for row in marker_qc(marker_xyz, rate)]
        angles, missing, implausible, gimbal = isb_angles(bones, ranges)
        ok = ~(missing | implausible | gimbal)
        usable[user] = angles[ok]
        df = pd.DataFrame(angles, columns=[d + "_deg" for d in DOFS])
        df.insert(0, "time_s", t)
        df.insert(0, "frame", frame)
        df.insert(0, "user_id", user)
        df["missing"], df["gimbal_lock"], df["implausible"], df["usable"] = missing, gimbal, implausible, ok
        frames.append(df)
    pq.write_table(pa.Table.from_pandas(pd.concat(frames), preserve_index=False), out / "frames.parquet",
                   compression="zstd")
    pq.write_table(pa.Table.from_pandas(pd.DataFrame(qc, columns=["user_id", "marker", "coverage", "gaps", "longest_gap_s"]),
                                        preserve_index=False), out / "marker_qc.parquet", compression="zstd")
    scores, kappa = kappas(raw)
    pq.write_table(pa.Table.from_pandas(scores, preserve_index=False), out / "scores.parquet", compression="zstd")

    models = {u: OneClassSVM(kernel="rbf", gamma=GAMMA, nu=NU).fit(x) for u, x in usable.items()}
    sv = pd.concat([pd.DataFrame(m.support_vectors_, columns=DOFS).assign(user_id=u, alpha=m.dual_coef_[0],
                                                                          rho=-m.intercept_[0])
                    for u, m in models.items()])
    pq.write_table(pa.Table.from_pandas(sv, preserve_index=False), out / "from_models.parquet", compression="zstd")

    every = np.concatenate(list(usable.values()))
    axes = [np.linspace(lo, hi, STEPS) for lo, hi in zip(every.min(0), every.max(0))]
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 4)
    inside = np.stack([m.decision_function(mesh) > 0 for m in models.values()])
    union = np.flatnonzero(inside.any(0))
    grid = pd.DataFrame(mesh, columns=DOFS)
    grid.insert(0, "grid_id", np.arange(len(mesh), dtype=np.uint32))
    grid["in_union"] = inside.any(0)
    pq.write_table(pa.Table.from_pandas(grid, preserve_index=False), out / "grid.parquet", compression="zstd")
    labels = pa.table({"user_id": np.repeat(list(models), len(union)),
                       "grid_id": np.tile(union.astype(np.uint32), len(models)),
                       "label": inside[:, union].reshape(-1)})
    pq.write_table(labels, out / "labels.parquet", compression="zstd")

    lines = []
    for f in sorted(out.iterdir()):
        lines.append(f"{hashlib.sha256(f.read_bytes()).hexdigest()}  {f.name}\n")
    (out / "SHA256SUMS").write_text("".join(lines))
    print(f"peer: {len(models)} users, {sum(len(f) for f in frames)} frames, "
          f"Θ_union {len(union)} of {len(mesh)}, kappa {kappa['overall']:.3f}")


# ------------------------------------------------------------------------ benchmark
def measured(cmd, **kw):
    """Runs cmd as a child; returns (wall seconds, peak RSS in MiB, stdout)."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, **kw)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    output = proc.stdout.read()
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{cmd[0]} failed:\n{output}")
    return wall, usage.ru_maxrss / 1024, usage.ru_utime + usage.ru_stime, output.strip()


def best_of_alternating(ours, peer, runs=5):
    """The fastest of `runs` runs of each, taken in turns. The release is written before
    the Python peer's ten minutes, by which time the machine's proactive reclaim (DAMON)
    has evicted its pages (`fincore`: 0 of 7 582 pages of frames.parquet resident): the
    first run reads the disk, the ones after it the page cache."""
    results = [(ours(), peer()) for _ in range(runs)]
    return min((r[0] for r in results), key=lambda m: m[0]), min((r[1] for r in results), key=lambda m: m[0])


def tree_bytes(d):
    return sum(f.stat().st_size for f in Path(d).rglob("*") if f.is_file())


def bench(args):
    work = Path(tempfile.mkdtemp(prefix="datagrace-bench-"))
    try:
        raw = Path(args.raw) if args.raw else work / "raw"
        if not args.raw:
            subprocess.run([args.binary, "synth", raw, "--participants", str(args.participants),
                            "--seconds", str(args.seconds)], check=True, stdout=subprocess.DEVNULL)
        raw_mb = tree_bytes(raw) / 1e6
        env = dict(os.environ, SOURCE_DATE_EPOCH="1797120000")
        rust = measured([args.binary, "release", raw, "--version", "1.0.0", "--out", work / "rust"], env=env)
        py = measured([sys.executable, __file__, "peer", raw, work / "python"])
        release = work / "rust" / "datagrace-1.0.0"
        mb = tree_bytes(release) / 1e6
        verify, sums = best_of_alternating(
            lambda: measured([args.binary, "verify", release]),
            lambda: measured(["sha256sum", "--quiet", "-c", "SHA256SUMS"], cwd=release))
        print(f"raw study: {raw_mb:.0f} MB ({args.participants} participants, {args.seconds} s takes)")
        print(f"datagrace: {rust[3]}")
        print(f"python:    {py[3]}")
        print()
        print("| step | datagrace | Python peer | ratio |")
        print("|---|---|---|---|")
        print(f"| raw → release, wall | {rust[0]:.1f} s | {py[0]:.1f} s | {py[0] / rust[0]:.1f}× |")
        print(f"| raw → release, CPU | {rust[2]:.1f} s | {py[2]:.1f} s | {py[2] / rust[2]:.1f}× |")
        print(f"| peak memory | {rust[1]:.0f} MiB | {py[1]:.0f} MiB | {py[1] / rust[1]:.1f}× |")
        print(f"| verify ({mb:.0f} MB) vs sha256sum -c | {mb / verify[0]:.0f} MB/s | {mb / sums[0]:.0f} MB/s | "
              f"{sums[0] / verify[0]:.2f}× |")
        if args.json:
            study = f"raw → release ({raw_mb:.0f} MB raw)"
            peer_name = "Python (pandas, scipy, scikit-learn, pyarrow)"
            rows = [{"benchmark": study, "measure": "wall", "ours": f"{rust[0]:.1f} s", "peer": f"{py[0]:.1f} s",
                     "peer_name": peer_name, "ratio": py[0] / rust[0]},
                    {"benchmark": study, "measure": "CPU", "ours": f"{rust[2]:.1f} s", "peer": f"{py[2]:.1f} s",
                     "peer_name": peer_name, "ratio": py[2] / rust[2]},
                    {"benchmark": study, "measure": "peak RSS", "ours": f"{rust[1]:.0f} MiB",
                     "peer": f"{py[1]:.0f} MiB", "peer_name": peer_name, "ratio": py[1] / rust[1]},
                    {"benchmark": f"verify a {mb:.0f} MB release", "measure": "MB/s", "ours": f"{mb / verify[0]:.0f} MB/s",
                     "peer": f"{mb / sums[0]:.0f} MB/s", "peer_name": "sha256sum -c", "ratio": sums[0] / verify[0]}]
            with open(args.json, "w") as f:
                json.dump(rows, f, indent=1)
    finally:
        shutil.rmtree(work)


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "peer":
        peer(sys.argv[2], sys.argv[3])
        return
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("binary")
    p.add_argument("--participants", type=int, default=11)
    p.add_argument("--seconds", type=float, default=180)
    p.add_argument("--raw", help="an existing raw study instead of a fresh synth")
    p.add_argument("--json", help="write the rows scripts/bench puts in its table")
    bench(p.parse_args())


if __name__ == "__main__":
    main()
