#!/usr/bin/env python3
"""Cross-check `datagrace kappa` against scikit-learn's cohen_kappa_score.

Reads the long-form sheets (scores/live.csv, scores/video.csv) of a raw study with pandas,
computes kappa (unweighted, linear, quadratic; labels = the full scale) overall, per
instrument and per participant with scikit-learn, and compares with
`datagrace kappa live.csv video.csv --json`. Exits 1 on any difference above 1e-10.

usage: kappa_vs_sklearn.py DATAGRACE_BIN RAW_STUDY
"""
import json
import subprocess
import sys

import pandas as pd
from sklearn.metrics import cohen_kappa_score

ARAT, FMA, ALL = [0, 1, 2, 3], [0, 1, 2], [0, 1, 2, 3]


def main():
    binary, raw = sys.argv[1], sys.argv[2]
    sheets = [f"{raw}/scores/live.csv", f"{raw}/scores/video.csv"]
    out = subprocess.run([binary, "kappa", *sheets, "--json"], capture_output=True, text=True, check=True)
    ours = {(a["scope"], a.get("id")): a for a in json.loads(out.stdout)["agreement"]}
    live, video = (pd.read_csv(s) for s in sheets)
    both = live.merge(video, on=["participant_id", "condition_id", "item_id"], suffixes=("_live", "_video"))
    both["instrument"] = both.item_id.map(lambda i: "arat" if i.startswith("arat") else "fma_ue")
    scopes = [(("overall", None), both, ALL)]
    scopes += [(("instrument", i), g, ARAT if i == "arat" else FMA) for i, g in both.groupby("instrument")]
    scopes += [(("participant", p), g, ALL) for p, g in both.groupby("participant_id")]
    worst = 0.0
    for key, rows, labels in scopes:
        for weights, field in [(None, "kappa"), ("linear", "kappa_linear"), ("quadratic", "kappa_quadratic")]:
            ref = cohen_kappa_score(rows.score_live, rows.score_video, labels=labels, weights=weights)
            worst = max(worst, abs(ref - ours[key][field]))
    print(f"{len(scopes)} scopes x 3 weightings: max |datagrace - scikit-learn| = {worst:.2e}")
    sys.exit(0 if worst < 1e-10 else 1)


if __name__ == "__main__":
    main()
