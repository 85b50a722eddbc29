#!/usr/bin/env python3
"""`datagrace bids` checked from outside (docs/bids.md): the dataset it writes for a release
passes the BIDS validator with no errors, and every recording's values equal
frames.parquet's row for row (the printed text reads back as the same float64).

usage: bids_check.py DATAGRACE_BIN RELEASE VALIDATOR [--keep DIR]
  VALIDATOR: the npm bids-validator's command (node_modules/.bin/bids-validator)
Prints the validator's warnings (code and count) and fails on any error or mismatch.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from decimal import Decimal
from pathlib import Path

import pyarrow.parquet as pq


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("release", type=Path)
    ap.add_argument("validator")
    ap.add_argument("--keep", type=Path, help="write the dataset here and keep it")
    a = ap.parse_args()
    work = Path(tempfile.mkdtemp())
    out = a.keep or work / "bids"
    run = lambda *args: subprocess.run([a.binary, *map(str, args)], capture_output=True, text=True)
    made = run("bids", a.release, "--out", out)
    assert made.returncode == 0, made.stderr
    print(made.stdout.strip())
    again = run("bids", a.release, "--out", out)
    assert again.returncode == 1 and "not empty" in again.stderr, again.stderr

    report = validate(a.validator, out)
    recordings = equal_to_frames(a.release, out)
    participants = equal_participants(a.release, out)
    print(f"equal to frames.parquet: {recordings} recordings; participants.tsv: {participants} rows")


def validate(validator, out):
    p = subprocess.run([validator, str(out), "--json"], capture_output=True, text=True)
    try:
        result = json.loads(p.stdout)
    except json.JSONDecodeError:
        sys.exit(f"bids-validator gave no JSON (exit {p.returncode}): {p.stdout[-2000:]} {p.stderr[-2000:]}")
    issues = result["issues"]
    errors, warnings = issues.get("errors", []), issues.get("warnings", [])
    count = lambda issue: len(issue.get("files") or []) + (issue.get("additionalFileCount") or 0)
    for w in warnings:
        print(f"bids-validator warning {w['key']} ({count(w)} files): {w.get('reason', '')[:160]}")
    if errors:
        for e in errors:
            files = [(f.get("file") or {}).get("relativePath") for f in e.get("files") or []][:5]
            print(f"bids-validator ERROR {e['key']}: {e.get('reason', '')} {files}")
        sys.exit(f"bids-validator: {len(errors)} errors")
    print(f"bids-validator {result.get('summary', {}).get('schemaVersion', '')}: 0 errors, {len(warnings)} warnings")
    return result


def equal_to_frames(release, out):
    frames = pq.read_table(release / "frames.parquet")
    takes = pq.read_table(release / "takes.parquet").to_pylist()
    users = frames["user_id"].to_pylist()
    starts = {}
    for i, u in enumerate(users):
        starts.setdefault(u, [i, i])[1] = i + 1
    checked = 0
    for take in takes:
        user, p, c = take["user_id"], take["participant_id"], take["condition_id"]
        motion = out / f"sub-{p}" / "motion"
        [tsv] = motion.glob(f"sub-{p}_task-rom_tracksys-*_acq-{c}_motion.tsv")
        channels = list(csv.DictReader(open(str(tsv).replace("_motion.tsv", "_channels.tsv")), delimiter="\t"))
        names = [ch["name"] for ch in channels]
        rows = [line.rstrip("\n").split("\t") for line in open(tsv)]
        lo, hi = starts[user]
        assert len(rows) == hi - lo, f"{tsv.name}: {len(rows)} rows, frames.parquet has {hi - lo}"
        part = frames.slice(lo, hi - lo)
        for k, name in enumerate(names):
            column = {"latency": "time_s"}.get(name, name)
            if column not in part.column_names:
                column = f"{name}_deg"
            values = part[column].to_pylist()
            for r, (row, v) in enumerate(zip(rows, values)):
                text = row[k]
                if isinstance(v, bool):
                    ok = text == ("1" if v else "0")
                elif v is None or v != v:
                    ok = text == "n/a"
                else:
                    ok = float(text) == v and repr_shortest(text, v)
                assert ok, f"{tsv.name} row {r + 1} {name}: {text!r} is not {v!r}"
        checked += 1
    return checked


def repr_shortest(text, v):
    """The text has as many significant digits as Python's repr of v, the shortest text
    that reads back as v."""
    digits = lambda s: len(Decimal(s).normalize().as_tuple().digits)
    return digits(text) == digits(repr(v))


def equal_participants(release, out):
    table = pq.read_table(release / "participants.parquet").to_pylist()
    rows = list(csv.DictReader(open(out / "participants.tsv"), delimiter="\t"))
    assert [r["participant_id"] for r in rows] == [f"sub-{t['participant_id']}" for t in table]
    assert list(rows[0]) == list(table[0]), "participants.tsv has other columns than the release"
    return len(rows)


if __name__ == "__main__":
    main()
