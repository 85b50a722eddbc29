#!/usr/bin/env python3
"""datagrace's C3D reader against both reference readers, ezc3d and the `c3d` package, on
every C3D file of the corpus (tests/corpus/c3d, vendors/ included): frame count, rate,
marker labels, every position within 1e-3 mm, the same invalid samples (datagrace's
`invalid_samples` per marker in `inspect --json` equal to the reference's count), for each
reference that reads the file. Where a reference misreads a file, DISAGREEMENTS gives the
reason (decided by the C3D format's rules; ingest/tests/it/corpus.rs tests each decision) and
that reference's comparison is skipped; a file neither reference reads must be refused
with exit 1, naming the file. datagrace's side is `inspect --json` and `convert --out
FILE.parquet`; the references' are read in the file's units and taken to mm here.

Then datagrace's C3D writer: the corpus Motive take converted to C3D (`convert --out
FILE.c3d`) and a synth C3D take, read by ezc3d and the `c3d` package, against datagrace's
own table of the source take (every position within 1e-3 mm, the same gaps) and, for the
synth take, its PROCESSING subject measures against the ones synth drew.

usage: c3d_vs_references.py DATAGRACE_BIN CORPUS_DIR
"""
import json
import warnings
import subprocess
import sys
import tempfile
from pathlib import Path

import c3d as c3d_package
import ezc3d
import numpy as np
import pyarrow.parquet as pq

warnings.simplefilter("ignore")  # the c3d package warns on every vendor quirk

TO_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0}
MODEL_OUTPUTS = ["ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS"]
failures = []

# (file, reference): why the reference's reading is not the file's.
DISAGREEMENTS = {
    ("admarche2.c3d", "c3d"): "its float camera/residual words are 1.7e38, not negative, so "
    "valid; the c3d package casts them to int32, which wraps them negative",
    ("type1.c3d", "ezc3d"): "ezc3d takes the missing ANALOG:RATE for no analog samples and reads "
    "every frame 6 samples out of step; the header's 6 analog samples per frame fill the data "
    "section exactly",
    ("kyowa_dengyo.c3d", "ezc3d"): "ezc3d reads POINT:USED's 12 points (145 frames, trajectories "
    "jumping by metres); the header, POINT:LABELS and the data section have 11 points, 152 frames",
}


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


def unit_to_mm(text):
    """POINT:UNITS as writers pad it (spaces, NULs); a file without it is in mm."""
    return TO_MM[(text or "mm").strip().strip("\x00").strip()]


def markers_of(labels, outputs):
    return [i for i, l in enumerate(labels) if l.strip() not in outputs and marker_name(l) not in outputs]


def with_ezc3d(path):
    c = ezc3d.c3d(str(path))
    point = c["parameters"]["POINT"]
    outputs = {l.strip() for g in MODEL_OUTPUTS if g in point for l in point[g]["value"]}
    labels = point["LABELS"]["value"][: c["header"]["points"]["size"]]
    keep = markers_of(labels, outputs)
    units = point["UNITS"]["value"] if "UNITS" in point else []
    scale = unit_to_mm(units[0] if units else None)
    xyz = c["data"]["points"][:3][:, keep, :] * scale  # 3 x markers x frames, NaN where invalid
    return {
        "rate": float(c["header"]["points"]["frame_rate"]),
        "labels": distinct([marker_name(labels[i]) for i in keep]),
        "xyz": np.transpose(xyz, (2, 1, 0)),  # frames x markers x 3
    }


def with_c3d_package(path):
    with open(path, "rb") as f:
        r = c3d_package.Reader(f)
        units = r.get("POINT:UNITS")
        frames = [points.copy() for _, points, _ in r.read_frames()]
        labels = list(r.point_labels[: r.point_used])
        outputs = {l.strip() for g in MODEL_OUTPUTS if r.get("POINT:" + g) is not None
                   for l in r.get("POINT:" + g).string_array}
        rate = float(r.point_rate)
    keep = markers_of(labels, outputs)
    data = np.stack(frames)[:, keep, :]  # frames x markers x 5 (x, y, z, residual, cameras)
    xyz = data[:, :, :3].astype(float) * unit_to_mm(units.string_value if units else None)
    xyz[data[:, :, 3] < 0] = np.nan
    return {"rate": rate, "labels": distinct([marker_name(labels[i]) for i in keep]), "xyz": xyz}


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
    """The file against every reference that reads it; True if one did."""
    info, labels, xyz = with_datagrace(binary, path, tmp)
    read = False
    for reference, reader in [("c3d", with_c3d_package), ("ezc3d", with_ezc3d)]:
        why = DISAGREEMENTS.get((path.name, reference))
        try:
            ref = reader(path)
        except Exception as e:  # the reference refuses the file
            print(f"--   {path.name}: {reference} does not read it ({type(e).__name__}: {str(e)[:60]})")
            continue
        read = True
        if why:
            print(f"--   {path.name} vs {reference}: not compared, {why}")
            continue
        name = f"{path.name} vs {reference}:"
        check(info["frames"] == ref["xyz"].shape[0], f"{name} frames {info['frames']}")
        check(abs(info["rate_hz"] - ref["rate"]) < 1e-3, f"{name} rate {info['rate_hz']} Hz")
        check(labels == ref["labels"], f"{name} {len(labels)} marker labels in order")
        if labels != ref["labels"] or xyz.shape != ref["xyz"].shape:
            continue
        missing = np.isnan(ref["xyz"][:, :, 0])
        check(np.array_equal(np.isnan(xyz), np.isnan(ref["xyz"])),
              f"{name} the same {int(missing.sum())} invalid samples")
        invalid = [m["invalid_samples"] for m in info["markers"]]
        check(invalid == missing.sum(axis=0).tolist(), f"{name} invalid samples per marker")
        diff = np.nanmax(np.abs(xyz - ref["xyz"])) if not np.isnan(xyz).all() else 0.0
        check(diff <= 1e-3, f"{name} every position within 1e-3 mm (largest {diff:.2e} mm)")
        coverage = 1 - missing.mean(axis=0)
        ours = np.array([m["coverage"] for m in info["markers"]])
        check(np.allclose(ours, coverage, atol=1e-12), f"{name} coverage of every marker")
    return read


def refused(binary, path):
    r = subprocess.run([binary, "inspect", str(path)], capture_output=True, text=True)
    check(r.returncode == 1 and path.name in r.stderr,
          f"{path.name}: no reference reads it; refused with exit 1, naming the file ({r.stderr.strip()[:160]})")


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
    files = sorted((corpus / "c3d").glob("**/*.c3d")) + [corpus / "motive124_skeleton_full.c3d"]
    with tempfile.TemporaryDirectory() as tmp:
        for path in files:
            ours = subprocess.run([binary, "inspect", str(path)], capture_output=True, text=True)
            if ours.returncode != 0:
                # Refused: only right where no reference reads the file either.
                read_by = [n for n, reader in [("c3d", with_c3d_package), ("ezc3d", with_ezc3d)]
                           if reads(reader, path)]
                check(not read_by, f"{path.name}: refused, and no reference reads it (read by {read_by})")
                refused(binary, path)
                continue
            if not compare(binary, path, tmp):
                print(f"--   {path.name}: read by datagrace, by no reference (the decision is tested in ingest/tests/it/corpus.rs)")
        written(binary, corpus, tmp)
    print(f"{len(failures)} failure(s)")
    sys.exit(1 if failures else 0)


def reads(reader, path):
    try:
        reader(path)
        return True
    except Exception:
        return False


if __name__ == "__main__":
    main()
