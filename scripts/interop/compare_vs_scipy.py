#!/usr/bin/env python3
"""`datagrace compare` against scipy (docs/researchers.md, "Compare methods"): for every
pair of methods the paired t-test and the Wilcoxon signed-rank test on the per-fold nMCC
must equal scipy.stats.ttest_rel and scipy.stats.wilcoxon (their defaults, two-sided) to
1e-9, and each method's per-fold nMCC must equal `datagrace eval --json`'s.

usage: compare_vs_scipy.py DATAGRACE_BIN RELEASE
The methods: the two baselines of every scheme, and a third made from the release's own
labels with a share of points flipped per user (so that no two methods tie).
"""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import scipy.stats as st

TOLERANCE = 1e-9


def run(binary, *args):
    p = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return p.stdout


def noisy_labels(release, out, seed):
    """Every user's labels with a per-user share of points flipped: a third method."""
    labels = pq.read_table(release / "labels.parquet")
    rng = np.random.default_rng(seed)
    users = labels["user_id"].to_numpy(zero_copy_only=False)
    share = {u: rng.uniform(0.02, 0.3) for u in np.unique(users)}
    flip = rng.random(len(users)) < np.vectorize(share.get)(users)
    label = labels["label"].to_numpy(zero_copy_only=False)
    table = pa.table({"user_id": labels["user_id"], "grid_id": labels["grid_id"], "label": label ^ flip})
    pq.write_table(table, out)


def main():
    binary, release = sys.argv[1], Path(sys.argv[2])
    work = Path(tempfile.mkdtemp())
    checked = 0
    # benchmark over all five seeds: five folds to pair.
    for scheme, seed in [("leave-one-user-out", None), ("held-out-participant", None), ("benchmark", None)]:
        seeded = ["--seed", seed] if seed is not None else []
        files = []
        for method in ["user-agnostic", "condition"]:
            f = work / f"{scheme}-{method}.parquet"
            run(binary, "baseline", release, "--scheme", scheme, *seeded, "--method", method, "--out", f)
            files.append(f)
        noisy = work / f"{scheme}-noisy.parquet"
        noisy_labels(release, noisy, len(files) + len(scheme))
        files.append(noisy)
        args = [a for f in files for a in ("--predictions", f)]
        report = json.loads(run(binary, "compare", release, "--scheme", scheme, *seeded, *args, "--json"))
        folds = {}
        for f, m in zip(files, report["methods"]):
            ev = json.loads(run(binary, "eval", release, "--scheme", scheme, *seeded, "--predictions", f, "--json"))
            assert m["folds"] == [x["nmcc"] for x in ev["folds"]], f"{f.name}: per-fold nMCC differs from eval"
            assert m["mean"] == ev["mean"] and m["sd"] == ev["sd"]
            folds[str(f)] = np.array(m["folds"])
        for pair in report["pairs"]:
            a, b = folds[pair["a"]], folds[pair["b"]]
            t = st.ttest_rel(a, b)
            w = st.wilcoxon(a, b)
            got = pair["t_test"], pair["wilcoxon"]
            for name, mine, ref in [("t", got[0]["t"], t.statistic), ("t-test p", got[0]["p"], t.pvalue),
                                    ("df", got[0]["df"], t.df), ("W", got[1]["statistic"], w.statistic),
                                    ("Wilcoxon p", got[1]["p"], w.pvalue)]:
                undefined = mine is None and np.isnan(ref)  # JSON has no NaN: null
                assert undefined or abs(mine - ref) <= TOLERANCE, f"{scheme} {Path(pair['a']).name} vs {Path(pair['b']).name}: {name} {mine} != scipy {ref}"
            checked += 1
            print(f"{scheme}: {Path(pair['a']).stem} vs {Path(pair['b']).stem} ({pair['n']} folds): "
                  f"t {t.statistic:.6f} p {t.pvalue:.3e}; W {w.statistic:g} p {w.pvalue:.3e} ({got[1]['method']}) = scipy")
    print(f"compare vs scipy {st.__name__ and __import__('scipy').__version__}: {checked} pairs equal to 1e-9")


if __name__ == "__main__":
    main()
