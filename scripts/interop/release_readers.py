#!/usr/bin/env python3
"""A release in the tools researchers already use.

  * `sha256sum -c SHA256SUMS` passes;
  * pyarrow reads every table with the manifest's row count, every field carrying a
    `unit` and a non-empty `description` in its metadata;
  * duckdb counts users per condition, frames per take and labels per user, which must
    equal `datagrace info --json` and the takes table;
  * `mlcroissant validate --jsonld croissant.json` passes with no warnings (the release
    is synthetic, and synth's study.toml states licence, citation and the rest), and
    mlcroissant reads the first record of every RecordSet;
  * python `mcap` reads a `datagrace export --format mcap` of one fold: one angles message
    per frame of each user;
  * Hugging Face `datasets` loads two tables offline by the dataset card's configs
    (`load_dataset(RELEASE_DIR, "frames")`) and by file, with the manifest's row counts.
Exits 1 on the first disagreement.

usage: release_readers.py DATAGRACE_BIN RELEASE_DIR
"""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import duckdb
import pyarrow.parquet as pq


def check(ok, what):
    print(f"{'ok' if ok else 'FAILED'}: {what}")
    if not ok:
        sys.exit(1)


def main():
    binary, release = sys.argv[1], Path(sys.argv[2])
    sums = subprocess.run(["sha256sum", "--quiet", "-c", "SHA256SUMS"], cwd=release)
    check(sums.returncode == 0, "sha256sum -c SHA256SUMS")

    manifest = json.loads((release / "manifest.json").read_text())
    tables = [f for f in manifest["files"] if f["path"].endswith(".parquet")]
    for f in tables:
        table = pq.read_table(release / f["path"])
        meta = [field.metadata or {} for field in table.schema]
        documented = all(b"unit" in m and m.get(b"description") for m in meta)
        check(table.num_rows == f["rows"] and documented,
              f"pyarrow reads {f['path']}: {table.num_rows} rows, {len(meta)} fields with unit and description")

    info = json.loads(subprocess.run([binary, "info", release, "--json"], capture_output=True,
                                     text=True, check=True).stdout)
    db = duckdb.connect()
    t = lambda name: f"read_parquet('{release / (name + '.parquet')}')"
    per_condition = dict(db.sql(f"select condition_id, count(*) from {t('takes')} group by 1").fetchall())
    check(per_condition == info["users_by_condition"], f"duckdb users per condition {per_condition}")
    mismatched, total = db.sql(f"""select count(*) filter (where f.n <> k.frames), sum(f.n) from
                                   (select user_id, count(*) n from {t('frames')} group by 1) f
                                   join {t('takes')} k using (user_id)""").fetchall()[0]
    check(mismatched == 0 and total == info["frames"],
          f"duckdb frames per take equal takes.frames and sum to info's {info['frames']} frames")
    labels = db.sql(f"select count(distinct n), min(n), count(*) from "
                    f"(select user_id, count(*) n from {t('labels')} group by 1)").fetchall()[0]
    check(labels == (1, info["union_points"], info["users"]),
          f"duckdb labels per user: every one of {labels[2]} users has Θ_union = {labels[1]} labels")
    # docs/release.md's readings of the delta-encoded labels: pyarrow with a filter, and
    # duckdb's share inside and join to the grid, agree with each other.
    import pyarrow.compute as pc
    first = db.sql(f"select min(user_id) from {t('labels')}").fetchall()[0][0]
    one = pq.read_table(release / "labels.parquet", filters=[("user_id", "=", first)])
    share = dict(db.sql(f"select user_id, avg(label::INT) from {t('labels')} group by 1").fetchall())
    joined = db.sql(f"select count(*), count(g.grid_id) from {t('labels')} l join {t('grid')} g "
                    f"using (grid_id) where l.user_id = '{first}' and g.in_union").fetchall()[0]
    check(one.num_rows == info["union_points"] == joined[0] == joined[1]
          and abs(pc.sum(one["label"]).as_py() / one.num_rows - share[first]) < 1e-12,
          f"docs/release.md's label readings agree for {first}: {one.num_rows} points, "
          f"{share[first]:.4f} inside")

    validate = subprocess.run(["mlcroissant", "validate", "--jsonld", release / "croissant.json"],
                              capture_output=True, text=True)
    print(validate.stderr.strip())
    check(validate.returncode == 0, "mlcroissant validate croissant.json")
    check("warning(s) during the validation" not in validate.stderr,
          "mlcroissant validate gives no warnings")
    import mlcroissant as mlc
    dataset = mlc.Dataset(jsonld=str(release / "croissant.json"))
    for record_set in dataset.metadata.record_sets:
        first = next(iter(dataset.records(record_set=record_set.uuid)), None)
        check(first is not None, f"mlcroissant reads a first record of {record_set.uuid}")

    from mcap.reader import make_reader
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "fold"
        subprocess.run([binary, "export", release, "--scheme", "held-out-condition", "--fold", "0",
                        "--role", "test", "--format", "mcap", "--out", out], check=True, capture_output=True)
        takes = {r[0]: r[1] for r in db.sql(f"select user_id, frames from {t('takes')}").fetchall()}
        for path in sorted(out.glob("*.mcap")):
            with open(path, "rb") as f:
                counts = {}
                for _, channel, _ in make_reader(f).iter_messages():
                    counts[channel.topic] = counts.get(channel.topic, 0) + 1
            check(counts.get("/datagrace/joint_angles") == takes[path.stem],
                  f"mcap reads {path.name}: {counts}")

    hugging_face(release, manifest)


def hugging_face(release, manifest):
    import os
    os.environ["HF_DATASETS_OFFLINE"] = "1"
    import datasets
    rows = {f["path"]: f.get("rows") for f in manifest["files"]}
    with tempfile.TemporaryDirectory() as cache:
        frames = datasets.load_dataset(str(release), "frames", split="train", cache_dir=cache)
        check(frames.num_rows == rows["frames.parquet"],
              f"datasets.load_dataset(release, 'frames'): {frames.num_rows} rows")
        vectors = datasets.load_dataset("parquet", data_files=str(release / "score_vectors.parquet"),
                                        split="train", cache_dir=cache)
        check(vectors.num_rows == rows["score_vectors.parquet"],
              f"datasets.load_dataset('parquet', score_vectors.parquet): {vectors.num_rows} rows")


if __name__ == "__main__":
    main()
