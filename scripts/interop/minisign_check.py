#!/usr/bin/env python3
"""Signed releases against the real minisign tool (Debian's `minisign`, docs/release.md):

  datagrace's key and signature -> `minisign -Vm manifest.json -p datagrace.pub` accepts;
  `minisign -G` (password-protected) key -> `datagrace sign` signs, minisign accepts;
  `minisign -Sm manifest.json` signature -> `datagrace verify --trusted-key` accepts;
  one byte of manifest.json changed -> both refuse;   the wrong key -> both refuse;
  a light verifier (optional second binary) gives the same verdicts.

Every datagrace verify runs under GNU time; the script prints each check with its exit
code, wall time and peak RSS, and fails on any verdict other than the expected one.

usage: minisign_check.py DATAGRACE_BIN RELEASE_DIR [LIGHT_VERIFIER_BIN]
"""
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PASSWORD = "correct horse battery staple"


def run(args, stdin=None, env=None):
    return subprocess.run([str(a) for a in args], input=stdin, capture_output=True,
                          text=True, env=env)


def measured(args):
    """Exit code, output, seconds and peak RSS (MB) of one datagrace run."""
    with tempfile.NamedTemporaryFile() as rss:
        start = time.perf_counter()
        p = run(["/usr/bin/time", "-f", "%M", "-o", rss.name, *args])
        seconds = time.perf_counter() - start
        peak = int(Path(rss.name).read_text().split()[-1]) / 1024
    return p.returncode, p.stdout + p.stderr, seconds, peak


def main():
    datagrace, release = Path(sys.argv[1]), Path(sys.argv[2])
    light = Path(sys.argv[3]) if len(sys.argv) > 3 else None
    work = Path(tempfile.mkdtemp(prefix="minisign-check-"))
    results, failures = [], []

    def expect(name, ok, detail=""):
        results.append((name, ok))
        print(f"{'ok  ' if ok else 'FAIL'} {name} {detail}")
        if not ok:
            failures.append(name)

    def succeeds(name, p):
        expect(name, p.returncode == 0, "" if p.returncode == 0 else p.stderr)

    def verify(name, tree, key, want, binary=datagrace):
        code, out, seconds, peak = measured([binary, "verify", tree, "--trusted-key", key])
        expect(name, code == want, f"(exit {code}, {seconds:.3f} s, {peak:.0f} MB)")
        if code != want:
            print(out)

    def copy(name):
        tree = work / name
        shutil.copytree(release, tree)
        (tree / "manifest.json.minisig").unlink(missing_ok=True)
        return tree

    env = dict(os.environ, DATAGRACE_KEY_PASSWORD=PASSWORD)
    # datagrace's key pair and signature, checked by minisign.
    p = run([datagrace, "keygen", "--public", work / "dg.pub", "--secret", work / "dg.key"], env=env)
    succeeds("datagrace keygen (password from DATAGRACE_KEY_PASSWORD)", p)
    ours = copy("signed-by-datagrace")
    p = run([datagrace, "sign", ours, "--key", work / "dg.key"], env=env)
    succeeds("datagrace sign with its own protected key", p)
    p = run(["minisign", "-Vm", ours / "manifest.json", "-p", work / "dg.pub"])
    succeeds("minisign -Vm accepts datagrace's signature", p)
    verify("datagrace verify accepts its own signature", ours, work / "dg.pub", 0)

    # A key made by minisign -G (password-protected), used by datagrace unchanged.
    p = run(["minisign", "-G", "-p", work / "mk.pub", "-s", work / "mk.key"],
            stdin=f"{PASSWORD}\n{PASSWORD}\n")
    succeeds("minisign -G makes a protected key", p)
    with_theirs = copy("signed-with-minisign-key")
    p = run([datagrace, "sign", with_theirs, "--key", work / "mk.key"], env=env)
    succeeds("datagrace sign with a minisign -G key", p)
    p = run(["minisign", "-Vm", with_theirs / "manifest.json", "-p", work / "mk.pub"])
    succeeds("minisign -Vm accepts it", p)

    # A signature made by minisign -Sm, checked by datagrace.
    theirs = copy("signed-by-minisign")
    p = run(["minisign", "-Sm", theirs / "manifest.json", "-s", work / "mk.key"],
            stdin=f"{PASSWORD}\n")
    succeeds("minisign -Sm signs manifest.json", p)
    verify("datagrace verify accepts minisign's signature", theirs, work / "mk.pub", 0)
    verify("datagrace verify refuses it with the wrong key", theirs, work / "dg.pub", 1)

    # One byte of manifest.json changed after signing: both refuse.
    for name, tree, key in [("datagrace's", ours, "dg.pub"), ("minisign's", theirs, "mk.pub")]:
        tampered = work / f"tampered-{tree.name}"
        shutil.copytree(tree, tampered)
        manifest = tampered / "manifest.json"
        data = bytearray(manifest.read_bytes())
        data[len(data) // 2] ^= 0x01
        manifest.write_bytes(bytes(data))
        p = run(["minisign", "-Vm", manifest, "-p", work / key])
        expect(f"minisign -Vm refuses {name} signature after one manifest byte", p.returncode != 0)
        verify(f"datagrace verify refuses {name} signature after one manifest byte",
               tampered, work / key, 1)
    p = run(["minisign", "-Vm", ours / "manifest.json", "-p", work / "mk.pub"])
    expect("minisign -Vm refuses datagrace's signature with the wrong key", p.returncode != 0)

    if light:
        verify("light verifier accepts datagrace's signature", ours, work / "dg.pub", 0, light)
        verify("light verifier accepts minisign's signature", theirs, work / "mk.pub", 0, light)
        verify("light verifier refuses the wrong key", theirs, work / "dg.pub", 1, light)

    shutil.rmtree(work)
    print(f"{len(results) - len(failures)} passed, {len(failures)} failed")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
