#!/usr/bin/env python3
"""Marker-based joint centres against pycgm (PyPI), a public Plug-in Gait implementation:
on a real recording with the Plug-in Gait upper-body markers and no skeleton solve (the
corpus NexGen C3D, 721 frames at 128 Hz), `datagrace angles --from-markers` must give the
right shoulder (GH), elbow (EJC) and wrist (WJC) joint centres of pycgm's thoraxJC,
findwandmarker, findshoulderJC and elbowJointCenter within 0.1 mm in every frame.

usage: markers_vs_pycgm.py DATAGRACE_BIN CORPUS_DIR
"""
import subprocess
import sys
import tempfile
from pathlib import Path

import ezc3d
import numpy as np
import pandas as pd
from pyCGM_Single import pyCGM

SHOULDER_OFFSET, ELBOW_WIDTH, WRIST_WIDTH = 40.0, 70.0, 55.0
VSK = {f"{side}{name}": value for side in ("Right", "Left") for name, value in
       (("ShoulderOffset", SHOULDER_OFFSET), ("ElbowWidth", ELBOW_WIDTH), ("WristWidth", WRIST_WIDTH))}
MARKERS = ["C7", "CLAV", "STRN", "T10", "RSHO", "LSHO", "RELB", "LELB", "RWRA", "RWRB", "LWRA", "LWRB"]


def pycgm_centres(path):
    c = ezc3d.c3d(str(path))
    point = c["parameters"]["POINT"]
    scale = {"mm": 1.0, "m": 1000.0}[point["UNITS"]["value"][0].strip()]
    labels = [l.strip() for l in point["LABELS"]["value"]]
    xyz = c["data"]["points"][:3] * scale
    out = []
    for f in range(xyz.shape[2]):
        frame = {m: xyz[:, labels.index(m), f] for m in MARKERS}
        thorax = pyCGM.thoraxJC(frame)
        wand = pyCGM.findwandmarker(frame, thorax)
        shoulder = pyCGM.findshoulderJC(frame, thorax, wand, VSK)
        elbow = pyCGM.elbowJointCenter(frame, thorax, shoulder, wand, VSK)
        out.append(np.concatenate([shoulder[0], elbow[0][0], elbow[2][0]]))
    return np.array(out)


def main():
    binary, corpus = sys.argv[1], Path(sys.argv[2])
    take = corpus / "c3d/nexgen_upperbody_m_128hz.c3d"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "angles.csv"
        subprocess.run([binary, "angles", str(take), "--from-markers",
                        "--shoulder-offset-mm", str(SHOULDER_OFFSET), "--elbow-width-mm", str(ELBOW_WIDTH),
                        "--wrist-width-mm", str(WRIST_WIDTH), "--out", str(out)], check=True, capture_output=True)
        ours = pd.read_csv(out)
    names = [f"{j}_{a}_mm" for j in ("gh", "ejc", "wjc") for a in "xyz"]
    reference = pycgm_centres(take)
    diff = np.abs(ours[names].to_numpy() - reference)
    failures = 0
    for k, joint in enumerate(("GH", "EJC", "WJC")):
        worst = np.nanmax(diff[:, 3 * k:3 * k + 3])
        ok = worst <= 0.1 and not np.isnan(diff[:, 3 * k:3 * k + 3]).any()
        failures += not ok
        print(f"{'ok  ' if ok else 'FAIL'} {joint}: {len(reference)} frames, largest difference {worst:.2e} mm (≤ 0.1 mm)")
    print(f"{failures} failure(s)")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
