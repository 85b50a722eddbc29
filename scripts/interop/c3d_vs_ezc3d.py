#!/usr/bin/env python3
"""datagrace's C3D reader against ezc3d (and the `c3d` package for the SGI/MIPS file, which
ezc3d does not read): frame count, rate, marker labels, every position within 1e-3 mm with
the same missing samples (negative residual), and each marker's coverage, for every C3D
file of the shared corpus. datagrace's side is `inspect --json` and `convert --out
FILE.parquet`; the reference's is read in the file's units and taken to mm here.

Then datagrace's C3D writer: the corpus Motive take converted to C3D (`convert --out
FILE.c3d`) and a synth C3D take, read by ezc3d and the `c3d` package, against datagrace's
own table of the source take (every position within 1e-3 mm, the same gaps) and, for the
synth take, its PROCESSING subject measures against the ones synth drew.

usage: c3d_vs_ezc3d.py DATAGRACE_BIN CORPUS_DIR
"""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import c3d as c3d_package
import ezc3d
import numpy as np
import pyarrow.parquet as pq

TO_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0}
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def marker_name(label):
    return label.strip().rsplit(":", 1)[-1].strip()


def distinct(labels):
    """A repeated label's later occurrences as `LABEL#2`, `#3` (docs/takes.md)."""
    seen, out = {}, []
    for l in labels:
        seen[l] = seen.get(l, 0) + 1
        out.append(l if seen[l] == 1 else f"{l}#{seen[l]}")
    return out


def with_ezc3d(path):
    c = ezc3d.c3d(str(path))
    point = c["parameters"]["POINT"]
    outputs = {l.strip() for g in ["ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS"]
               if g in point for l in point[g]["value"]}
    labels = point["LABELS"]["value"][: c["header"]["points"]["size"]]
    keep = [i for i, l in enumerate(labels) if l.strip() not in outputs and marker_name(l) not in outputs]
    scale = TO_MM[point["UNITS"]["value"][0].strip()]
    xyz = c["data"]["points"][:3][:, keep, :] * scale  # 3 x markers x frames, NaN where invalid
    return {
        "rate": float(c["header"]["points"]["frame_rate"]),
        "labels": distinct([marker_name(labels[i]) for i in keep]),
        "xyz": np.transpose(xyz, (2, 1, 0)),  # frames x markers x 3
    }


def with_c3d_package(path):
    with open(path, "rb") as f:
        r = c3d_package.Reader(f)
        unit = r.get("POINT:UNITS").string_value.strip()
        frames = [points.copy() for _, points, _ in r.read_frames()]
        labels = distinct([marker_name(l) for l in r.point_labels[: r.point_used]])
        rate = float(r.point_rate)
    data = np.stack(frames)  # frames x markers x 5 (x, y, z, residual, cameras)
    xyz = data[:, :, :3] * TO_MM[unit]
    xyz[data[:, :, 3] < 0] = np.nan
    return {"rate": rate, "labels": labels, "xyz": xyz}


def with_datagrace(binary, path, tmp):
    info = json.loads(subprocess.run([binary, "inspect", str(path), "--json"], check=True,
                                     capture_output=True, text=True).stdout)
    out = Path(tmp) / (path.name + ".parquet")
    subprocess.run([binary, "convert", str(path), "--out", str(out)], check=True, capture_output=True)
    table = pq.read_table(out)
    labels = [m["label"] for m in info["markers"]]
    xyz = np.stack([
        np.stack([table.column(f"{l}_{a}_mm").to_numpy(zero_copy_only=False) for a in "xyz"], axis=1)
        for l in labels
    ], axis=1).astype(float)
    return info, labels, xyz


def compare(binary, path, tmp):
    ref = with_c3d_package(path) if path.name.startswith("sgi") else with_ezc3d(path)
    reference = "c3d" if path.name.startswith("sgi") else "ezc3d"
    info, labels, xyz = with_datagrace(binary, path, tmp)
    name = f"{path.name} vs {reference}:"
    check(info["frames"] == ref["xyz"].shape[0], f"{name} frames {info['frames']}")
    check(abs(info["rate_hz"] - ref["rate"]) < 1e-9, f"{name} rate {info['rate_hz']} Hz")
    check(labels == ref["labels"], f"{name} {len(labels)} marker labels in order")
    if labels != ref["labels"] or xyz.shape != ref["xyz"].shape:
        return
    same_missing = np.array_equal(np.isnan(xyz), np.isnan(ref["xyz"]))
    check(same_missing, f"{name} the same {int(np.isnan(xyz[:, :, 0]).sum())} missing samples")
    diff = np.nanmax(np.abs(xyz - ref["xyz"])) if not np.isnan(xyz).all() else 0.0
    check(diff <= 1e-3, f"{name} every position within 1e-3 mm (largest {diff:.2e} mm)")
    coverage = 1 - np.isnan(ref["xyz"][:, :, 0]).mean(axis=0)
    ours = np.array([m["coverage"] for m in info["markers"]])
    check(np.allclose(ours, coverage, atol=1e-12), f"{name} coverage of every marker")


def written(binary, corpus, tmp):
    """C3D files datagrace writes, read back by both references."""
    source = corpus / "motive124_skeleton_full.csv"
    out = Path(tmp) / "motive_take.c3d"
    subprocess.run([binary, "convert", str(source), "--out", str(out)], check=True, capture_output=True)
    info, labels, xyz = with_datagrace(binary, source, tmp)
    for reader, ref in [("ezc3d", with_ezc3d(out)), ("c3d", with_c3d_package(out))]:
        name = f"written {out.name} read by {reader}:"
        check(ref["labels"] == labels, f"{name} {len(labels)} labels")
        check(abs(ref["rate"] - info["rate_hz"]) < 1e-9, f"{name} rate")
        if ref["xyz"].shape != xyz.shape:
            check(False, f"{name} shape {ref['xyz'].shape} vs {xyz.shape}")
            continue
        check(np.array_equal(np.isnan(ref["xyz"]), np.isnan(xyz)), f"{name} the same gaps")
        diff = np.nanmax(np.abs(ref["xyz"] - xyz))
        check(diff <= 1e-3, f"{name} every position within 1e-3 mm (largest {diff:.2e} mm)")
    raw = Path(tmp) / "synth"
    subprocess.run([binary, "synth", str(raw), "--participants", "1", "--seconds", "2",
                    "--take-format", "c3d"], check=True, capture_output=True)
    take = sorted((raw / "takes").glob("*.c3d"))[0]
    processing = ezc3d.c3d(str(take))["parameters"]["PROCESSING"]
    height = float(open(raw / "participants.csv").read().splitlines()[1].split(",")[3])
    for key, at_178 in [("RSHOULDEROFFSET", 38.5), ("RELBOWWIDTH", 70.0), ("RWRISTWIDTH", 32.6)]:
        want = round(at_178 * height / 178.0 * 10) / 10
        got = float(processing[key]["value"][0])
        check(abs(got - want) < 1e-4, f"synth {take.name} PROCESSING:{key} {got:.1f} mm")


def main():
    binary, corpus = sys.argv[1], Path(sys.argv[2])
    files = sorted((corpus / "c3d").glob("*.c3d")) + [corpus / "motive124_skeleton_full.c3d"]
    with tempfile.TemporaryDirectory() as tmp:
        for path in files:
            if path.name.startswith("bad_"):
                r = subprocess.run([binary, "inspect", str(path)], capture_output=True, text=True)
                check(r.returncode == 1 and path.name in r.stderr and "C3D" in r.stderr,
                      f"{path.name}: refused with exit 1, naming the file ({r.stderr.strip()})")
                continue
            compare(binary, path, tmp)
        written(binary, corpus, tmp)
    print(f"{len(failures)} failure(s)")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
