#!/usr/bin/env python3
"""The cost curve of every step (docs/scaling.md): studies of 1x, 10x, 30x and 100x
DataGRACE (11, 110, 330, 1100 participants x 4 conditions, 5-s takes by default) run
through synth -> validate -> kappa -> release -> verify, and the same study as
`release --shard K/N` x N (the fit phase), `release --shard K/N --phase mesh` x N,
`release --shard K/N --phase labels` x N and `merge`, the merged release checked byte-identical to the one-machine one, and the release again with a cache one release filled (`--cache`), checked
byte-identical too: of the same study, then with one score cell corrected and with one take
replaced (its frames exported in reverse order), each checked byte-identical to a release
of the changed study from scratch and measured against it. Per scale it
also prints the sharded speedup, one-machine release CPU / (largest fit shard + largest
mesh shard + largest labels shard + merge CPU), the merge's share of the one-machine release CPU and the release's
label rows per CPU-second. Each step's wall time, CPU time (user + system) and peak RSS come from
wait4; the page cache is written back (sync) before each step, so no step pays for the
previous one's writes. Before each step a fixed job (SHA-256 of 128 MiB) times the host,
and user CPU time is scaled to the run's fastest host, so a host that slowed down (a busy
neighbour on a VM) does not pass for a step that grows; the steal time of each step is
kept too. Per step, the growth exponent k of that CPU time ∝ size^k is fitted by least squares on log-log over the scales from 10x up (at 1x start-up
dominates). The size is the number of users, except for the steps whose work is the
labels table (release, merge, verify): users × |Θ_union| labels, which grows faster than
users because Θ_union does. The script fails when a k is over --max-exponent (1.15): a
superlinear step is a bug, not a figure.

usage: bench_scaling.py DATAGRACE_BIN [--scales 1 10 30 100] [--seconds 5] [--shards 8]
                        [--work DIR] [--json FILE] [--svg FILE] [--max-exponent 1.15]
                        [--sharded-only]
  the 1000x run: --scales 1000 --seconds 1 --sharded-only
"""
import argparse
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

EPOCH = "1797120000"
PHASES = ("fit", "mesh", "labels")
CHANGES = ("one score cell corrected", "one take replaced")
STEPS = ["synth", "validate", "kappa", "release", "release (warm cache)",
         *(f"release ({change}, cache)" for change in CHANGES), "verify",
         *(f"{phase} shard (largest)" for phase in PHASES), "merge"]
LABEL_BOUND = {"release", "release (warm cache)", "verify", "merge",
               *(f"release ({change}, cache)" for change in CHANGES)}


def steal_seconds():
    """CPU time the hypervisor gave to others, all cores, from /proc/stat."""
    fields = open("/proc/stat").readline().split()
    return int(fields[8]) / os.sysconf("SC_CLK_TCK")


def calibration():
    """Seconds of one fixed single-threaded job (SHA-256 of 128 MiB): how fast this core
    is just now, to tell a slower host from a slower step."""
    block = b"\0" * (1 << 20)
    start = time.perf_counter()
    h = hashlib.sha256()
    for _ in range(128):
        h.update(block)
    return time.perf_counter() - start


def measure(cmd, threads=None):
    """Runs cmd; returns (wall s, cpu s, peak RSS MB, user cpu s, steal s, calibration s)."""
    os.sync()
    calib, steal = calibration(), steal_seconds()
    env = dict(os.environ, SOURCE_DATE_EPOCH=EPOCH)
    if threads:
        env["RAYON_NUM_THREADS"] = str(threads)
    start = time.perf_counter()
    proc = subprocess.Popen([str(c) for c in cmd], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{' '.join(str(c) for c in cmd)} failed:\n{proc.stderr.read().decode()}")
    return (wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024, usage.ru_utime,
            steal_seconds() - steal, calib)


def sums(release):
    return (release / "SHA256SUMS").read_text()


def labels_entry(release):
    manifest = json.loads((release / "manifest.json").read_text())
    return next(f for f in manifest["files"] if f["path"] == "labels.parquet")


def correct_one_score(raw):
    """One score of the first score sheet's first data row corrected: its Fugl-Meyer
    shoulder retraction (column S, scale 0–2, no rule ties it to another item, as ARAT's
    first items are), 0 → 1, 1 → 0, 2 → 1."""
    sheet = sorted((raw / "scores").iterdir())[0]
    cell = re.compile(rb'(<c r="S2"[^>]*><v>)(\d+)(</v>)')
    if sheet.suffix == ".xlsx":
        with zipfile.ZipFile(sheet) as z:
            members = [(i, z.read(i)) for i in z.infolist()]
        with zipfile.ZipFile(sheet, "w", zipfile.ZIP_DEFLATED) as z:
            for info, data in members:
                if info.filename == "xl/worksheets/sheet1.xml":
                    data, n = cell.subn(lambda m: m[1] + (b"0" if m[2] == b"1" else b"1") + m[3], data)
                    assert n == 1, f"{sheet}: no score in cell S2"
                z.writestr(info, data)
    else:
        lines = sheet.read_text().splitlines(keepends=True)
        cells = lines[1].split(",")
        cells[18] = "0" if cells[18] == "1" else "1"
        lines[1] = ",".join(cells)
        sheet.write_text("".join(lines))


def replace_one_take(raw):
    """The first take exported again with its frames in reverse order (frame numbers and
    times kept): other bytes, other fit, the same Θ_bound."""
    take = sorted((raw / "takes").iterdir())[0]
    lines = take.read_text().splitlines(keepends=True)
    header = next(i for i, l in enumerate(lines) if l.startswith("Frame,"))
    rows = [l.rstrip("\r\n").split(",") for l in lines[header + 1:]]
    values = [r[2:] for r in rows][::-1]
    body = "".join(",".join(r[:2] + v) + "\n" for r, v in zip(rows, values))
    take.write_text("".join(lines[:header + 1]) + body)


def scale_rows(binary, scale, seconds, shards, work, sharded_only=False):
    """Every step of one scale: {step: (wall, cpu, rss, user cpu)} and the facts of its
    release. With sharded_only the one-machine release is skipped and verify checks the
    merged release."""
    raw, one, parts, merged, cache, cached = (
        work / f"{name}-{scale}x" for name in ("raw", "one", "shards", "merged", "cache", "cached"))
    for d in (raw, one, parts, merged, cache, cached):
        shutil.rmtree(d, ignore_errors=True)
    out = {"synth": measure([binary, "synth", raw, "--participants", 11 * scale, "--seconds", seconds])}
    out["validate"] = measure([binary, "validate", raw])
    out["kappa"] = measure([binary, "kappa", raw])
    if not sharded_only:
        out["release"] = measure([binary, "release", raw, "--version", "1.0.0", "--out", one])
        # The cache filled by one release, then a release that reuses all of it.
        measure([binary, "release", raw, "--version", "1.0.0", "--out", cached / "cold", "--cache", cache])
        out["release (warm cache)"] = measure([binary, "release", raw, "--version", "1.0.0",
                                               "--out", cached / "warm", "--cache", cache])
        # A corrected score cell, then a replaced take, each released with that cache and
        # from scratch: the cost relative to the full release of the changed study.
        for change, alter in zip(CHANGES, (correct_one_score, replace_one_take)):
            slug = change.replace(" ", "-")
            changed = work / f"raw-{scale}x-{slug}"
            shutil.rmtree(changed, ignore_errors=True)
            shutil.copytree(raw, changed)
            # The copy released once with the cache as it stands, then changed in place,
            # as a maintainer corrects a study: the cache knows the copy's takes by their
            # identity once they have settled (2 s, docs/scaling.md).
            time.sleep(2.1)
            measure([binary, "release", changed, "--version", "1.0.0", "--out", cached / f"{slug}-before",
                     "--cache", cache])
            alter(changed)
            out[f"release ({change}, cache)"] = measure(
                [binary, "release", changed, "--version", "1.0.0", "--out", cached / slug, "--cache", cache])
            out[f"release ({change}, no cache)"] = measure(
                [binary, "release", changed, "--version", "1.0.0", "--out", cached / f"{slug}-fresh"])
            if sums(cached / slug / "datagrace-1.0.0") != sums(cached / f"{slug}-fresh" / "datagrace-1.0.0"):
                sys.exit(f"{scale}x, {change}: the cached release differs from the one from scratch")
            if sums(cached / slug / "datagrace-1.0.0") == sums(one / "datagrace-1.0.0"):
                sys.exit(f"{scale}x, {change}: the change did not change the release")
            shutil.rmtree(changed)
    for phase in PHASES:
        runs = [measure([binary, "release", raw, "--version", "1.0.0", "--shard", f"{k}/{shards}",
                         "--phase", phase, "--out", parts]) for k in range(shards)]
        out[f"{phase} shard (largest)"] = tuple(max(r[i] for r in runs) for i in range(6))
    out["merge"] = measure([binary, "merge", parts, "--version", "1.0.0", "--out", merged])
    release = (merged if sharded_only else one) / "datagrace-1.0.0"
    out["verify"] = measure([binary, "verify", release])
    if not sharded_only and sums(merged / "datagrace-1.0.0") != sums(release):
        sys.exit(f"{scale}x: the merge of {shards} shards differs from the one-machine release")
    for build in ("cold", "warm"):
        if not sharded_only and sums(cached / build / "datagrace-1.0.0") != sums(release):
            sys.exit(f"{scale}x: the release with a {build} cache differs from the one without")
    users = sum(1 for _ in (raw / "takes").iterdir())
    labels = labels_entry(release)
    facts = {"users": users, "labels": labels["rows"], "label_bytes": labels["bytes"],
             "raw_bytes": sum(f.stat().st_size for f in raw.rglob("*") if f.is_file()),
             "release_bytes": sum(f.stat().st_size for f in release.iterdir())}
    for d in (raw, one, parts, merged, cache, cached):
        shutil.rmtree(d, ignore_errors=True)
    return out, facts


def exponent(points):
    """Least-squares slope of log(cost) on log(users)."""
    xs = [math.log(u) for u, _ in points]
    ys = [math.log(max(c, 1e-3)) for _, c in points]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx else float("nan")


def svg(results, path):
    """Log-log CPU time against users, one polyline per step."""
    w, h, pad, legend = 860, 420, 60, 160
    steps = [s for s in STEPS if all(s in r["steps"] for r in results)]
    users = [r["facts"]["users"] for r in results]
    cpus = [r["steps"][s][1] for r in results for s in steps]
    lx = (math.log10(min(users)), math.log10(max(users)))
    ly = (math.log10(max(min(cpus), 0.01)), math.log10(max(cpus)))
    px = lambda u: pad + (math.log10(u) - lx[0]) / (lx[1] - lx[0] or 1) * (w - 2 * pad - legend)
    py = lambda c: h - pad - (math.log10(max(c, 0.01)) - ly[0]) / (ly[1] - ly[0] or 1) * (h - 2 * pad)
    colours = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02", "#a6761d", "#666666",
               "#1f78b4"]
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" '
             f'font-size="12"><title>CPU time of each step against users, log-log</title><desc>One polyline per step: its CPU time in seconds at each scale; the dashed grey line has slope 1, linear growth.</desc>'
             f'<rect width="{w}" height="{h}" fill="white"/>',
             f'<line x1="{pad}" y1="{h - pad}" x2="{w - pad - legend}" y2="{h - pad}" stroke="black"/>',
             f'<line x1="{pad}" y1="{pad}" x2="{pad}" y2="{h - pad}" stroke="black"/>',
             f'<text x="{(w - legend) / 2}" y="{h - 15}" text-anchor="middle">users (log scale)</text>',
             f'<text x="15" y="{h / 2}" transform="rotate(-90 15 {h / 2})" text-anchor="middle">'
             f'CPU time, s (log scale)</text>']
    for u in users:
        parts.append(f'<text x="{px(u):.1f}" y="{h - pad + 16}" text-anchor="middle">{u}</text>')
    for e in range(math.floor(ly[0]), math.ceil(ly[1]) + 1):
        if ly[0] <= e <= ly[1]:
            parts.append(f'<text x="{pad - 6}" y="{py(10 ** e) + 4:.1f}" text-anchor="end">{10 ** e:g}</text>')
    for i, step in enumerate(steps):
        pts = " ".join(f"{px(r['facts']['users']):.1f},{py(r['steps'][step][1]):.1f}" for r in results)
        parts.append(f'<polyline points="{pts}" fill="none" stroke="{colours[i]}" stroke-width="2"/>')
        parts.append(f'<text x="{w - legend - pad + 16}" y="{pad + 16 * i}" fill="{colours[i]}">{step}</text>')
    # A line of slope 1 through the first step's first point: what linear growth looks like.
    u0, u1 = min(users), max(users)
    c0 = results[0]["steps"][steps[0]][1]
    parts.append(f'<line x1="{px(u0):.1f}" y1="{py(c0):.1f}" x2="{px(u1):.1f}" y2="{py(c0 * u1 / u0):.1f}" '
                 f'stroke="grey" stroke-dasharray="4 4"/>')
    parts.append(f'<text x="{w - legend - pad + 16}" y="{pad + 16 * len(steps)}" fill="grey">'
                 f'slope 1 (linear)</text>')
    parts.append("</svg>\n")
    Path(path).write_text("\n".join(parts))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary", type=Path)
    ap.add_argument("--scales", type=int, nargs="+", default=[1, 10, 30, 100])
    ap.add_argument("--seconds", type=float, default=5)
    ap.add_argument("--shards", type=int, default=8)
    ap.add_argument("--work", type=Path)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--svg", type=Path)
    ap.add_argument("--max-exponent", type=float, default=1.15)
    ap.add_argument("--sharded-only", action="store_true",
                    help="no one-machine release (the 1000x run): shards, merge, verify of the merge")
    a = ap.parse_args()
    work = a.work or Path(tempfile.mkdtemp(prefix="datagrace-scaling-"))
    work.mkdir(parents=True, exist_ok=True)
    results = []
    for scale in a.scales:
        steps, facts = scale_rows(a.binary.resolve(), scale, a.seconds, a.shards, work, a.sharded_only)
        results.append({"scale": scale, "steps": steps, "facts": facts})
        print(f"{scale}x done: {facts['users']} users", file=sys.stderr, flush=True)
    if not a.work:
        shutil.rmtree(work)
    header = " | ".join(f"{r['scale']}× ({r['facts']['users']} users)" for r in results)
    print(f"| step | {header} | k (users) | k (size) | k (RSS) |")
    print("|---|" + "---|" * len(results) + "---|---|---|")
    fitted = [r for r in results if r["scale"] >= 10] or results
    fastest = min(v[5] for r in results for v in r["steps"].values())
    bad = []
    steps = [s for s in STEPS if all(s in r["steps"] for r in results)]
    for step in steps:
        cells = " | ".join(f"{r['steps'][step][0]:.2f} s, {r['steps'][step][1]:.2f} CPU-s, "
                           f"{r['steps'][step][2]:.0f} MB" for r in results)
        size = "labels" if step in LABEL_BOUND else "users"
        # User CPU time at the run's fastest calibration: a host that slowed down between
        # steps does not pass for a step that grows.
        work = lambda r: r["steps"][step][3] * fastest / r["steps"][step][5]
        k_users = exponent([(r["facts"]["users"], work(r)) for r in fitted])
        k_size = exponent([(r["facts"][size], work(r)) for r in fitted])
        k_rss = exponent([(r["facts"]["users"], r["steps"][step][2]) for r in fitted])
        print(f"| {step} | {cells} | {k_users:.2f} | {k_size:.2f} ({size}) | {k_rss:.2f} |")
        if len(fitted) > 1 and k_size > a.max_exponent:
            bad.append(f"{step}: user CPU time grows as {size}^{k_size:.2f}")
    print("| labels (rows, bytes/label) | " + " | ".join(
        f"{r['facts']['labels']:,}, {r['facts']['label_bytes'] / r['facts']['labels']:.3f} B" for r in results) + " | | | |")
    if not a.sharded_only:
        print("\n| scale | sharded speedup | merge / release CPU | warm cache / release CPU | "
              + " | ".join(f"{c}, cache / from scratch CPU" for c in CHANGES) + " | release label rows per CPU-s |")
        print("|---|---|---|---|---|---|---|")
        for r in results:
            st = r["steps"]
            sharded = sum(st[f"{phase} shard (largest)"][1] for phase in PHASES) + st["merge"][1]
            print(f"| {r['scale']}× | {st['release'][1] / sharded:.2f} | {st['merge'][1] / st['release'][1]:.1%} "
                  f"| {st['release (warm cache)'][1] / st['release'][1]:.1%} | "
                  + " | ".join(f"{st[f'release ({c}, cache)'][1] / st[f'release ({c}, no cache)'][1]:.1%}"
                               for c in CHANGES) + " "
                  f"| {r['facts']['labels'] / st['release'][1] / 1e6:.0f} M |")
    same = "" if a.sharded_only else ("; every merge and every cached release byte-identical to the "
                                      "one-machine release")
    print(f"\n{a.shards} shards, each run alone with all threads{same}. Host: calibration "
          f"{fastest:.3f}–{max(v[5] for r in results for v in r['steps'].values()):.3f} s, steal "
          f"{sum(v[4] for r in results for v in r['steps'].values()):.0f} s in all.")
    if a.json:
        a.json.write_text(json.dumps(results, indent=1) + "\n")
    if a.svg:
        svg(results, a.svg)
    if bad:
        sys.exit("superlinear: " + "; ".join(bad))


if __name__ == "__main__":
    main()
