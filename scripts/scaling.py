#!/usr/bin/env python3
"""Sharded releases at scale (docs/scaling.md, docs/performance.md): for studies of 1x, 4x
and 10x DataGRACE (11, 44, 110 participants x 4 conditions, 60 s takes), the one-machine
`release` beside `release --shard K/N` + `merge` with N = 1 and N = 2 local processes
(run at once, one thread each, as two single-core array tasks would), each release
checked byte-identical to the one-machine one. Wall time and peak RSS from wait4.

usage: scaling.py DATAGRACE_BIN [--scales 1 4 10] [--seconds 60] [--work DIR]
"""
import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EPOCH = "1797120000"


def start(args, threads=None):
    env = dict(os.environ, SOURCE_DATE_EPOCH=EPOCH)
    if threads:
        env["RAYON_NUM_THREADS"] = str(threads)
    return subprocess.Popen([str(a) for a in args], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def wait(procs):
    """Waits for every process; returns wall seconds and each one's peak RSS in MB."""
    t0, rss = time.perf_counter(), {}
    pending = {p.pid: p for p in procs}
    while pending:
        pid, status, usage = os.wait4(-1, 0)
        if pid in pending:
            p = pending.pop(pid)
            if os.waitstatus_to_exitcode(status) != 0:
                sys.exit(f"{' '.join(p.args)} failed: {p.stderr.read().decode()}")
            rss[pid] = usage.ru_maxrss / 1024
    return time.perf_counter() - t0, [rss[p.pid] for p in procs]


def timed(procs_fn):
    t0 = time.perf_counter()
    procs = procs_fn()
    _, rss = wait(procs)
    return time.perf_counter() - t0, rss


def sums(out):
    return (Path(out) / "datagrace-1.0.0/SHA256SUMS").read_text()


def scale_row(binary, scale, seconds, work):
    raw = work / f"raw-{scale}x"
    if not raw.exists():
        subprocess.run([binary, "synth", raw, "--participants", str(11 * scale), "--seconds", str(seconds)],
                       check=True, stdout=subprocess.DEVNULL)
    one = work / f"one-{scale}x"
    shutil.rmtree(one, ignore_errors=True)
    wall, (rss,) = timed(lambda: [start([binary, "release", raw, "--version", "1.0.0", "--out", one])])
    users = sum(1 for _ in (raw / "takes").iterdir())
    rows = [(scale, users, "release (one machine, 2 threads)", wall, rss, "")]
    for n in (1, 2):
        shards, merged = work / f"shards-{scale}x-{n}", work / f"merged-{scale}x-{n}"
        shutil.rmtree(shards, ignore_errors=True)
        shutil.rmtree(merged, ignore_errors=True)
        threads = 2 if n == 1 else 1
        cmd = lambda k: [binary, "release", raw, "--version", "1.0.0", "--shard", f"{k}/{n}", "--out", shards]
        wall, rss = timed(lambda: [start(cmd(k), threads) for k in range(n)])
        rows.append((scale, users, f"{n} shard(s) at once, {threads} thread(s) each", wall, max(rss),
                     f"{wall * n * threads / users * 1000:.0f} core-ms/user"))
        wall, (rss,) = timed(lambda: [start([binary, "merge", shards, "--version", "1.0.0", "--out", merged])])
        same = sums(merged) == sums(one)
        rows.append((scale, users, f"merge of {n}", wall, rss, "byte-identical" if same else "DIFFERS"))
        if not same:
            sys.exit(f"{scale}x N={n}: the merged release differs from the one-machine release")
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("--scales", type=int, nargs="+", default=[1, 4, 10])
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--work", type=Path)
    a = ap.parse_args()
    work = a.work or Path(tempfile.mkdtemp(prefix="datagrace-scaling-"))
    work.mkdir(parents=True, exist_ok=True)
    print("| scale | users | step | wall s | peak RSS MB | note |")
    print("|---|---|---|---|---|---|")
    for scale in a.scales:
        for s, users, step, wall, rss, note in scale_row(a.binary, scale, a.seconds, work):
            print(f"| {s}x | {users} | {step} | {wall:.1f} | {rss:.0f} | {note} |", flush=True)
    if not a.work:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()
