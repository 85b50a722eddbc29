#!/usr/bin/env python3
"""The light verifier (`--no-default-features --features verify`) against the full tool:
on a release and on damaged copies of it, `verify` (text, --json, github, junit) and
`info` (text, --json) must give byte-for-byte the same stdout, stderr, exit code and
JUnit file from both binaries; and the light binary must offer only `verify` and `info`.
Exits 1 on the first disagreement.

usage: verify_light.py FULL_BIN LIGHT_BIN RELEASE_DIR
"""
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        sys.exit(1)


def run(binary, *args):
    r = subprocess.run([str(binary), *map(str, args)], capture_output=True)
    return r.returncode, r.stdout, r.stderr


def flip_byte(path, offset):
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


def damaged_copies(release, root):
    """(name, directory) of the intact release and each way of damaging it."""
    manifest = json.loads((release / "manifest.json").read_text())
    table = next(f["path"] for f in manifest["files"] if f["path"].endswith(".parquet"))
    damage = {
        "intact": lambda d: None,
        "a table's byte flipped": lambda d: flip_byte(d / table, (d / table).stat().st_size // 2),
        "a table missing": lambda d: (d / table).unlink(),
        "a file not in the manifest": lambda d: (d / "notes.txt").write_text("extra\n"),
        "the manifest's version edited": lambda d: (d / "manifest.json").write_text(
            (d / "manifest.json").read_text().replace(manifest["version"], "9.9.9", 1)),
        "SHA256SUMS missing": lambda d: (d / "SHA256SUMS").unlink(),
        "the manifest not JSON": lambda d: (d / "manifest.json").write_text("{ not json"),
    }
    for name, harm in damage.items():
        copy = root / name.replace(" ", "_").replace("'", "")
        shutil.copytree(release, copy)
        harm(copy)
        yield name, copy


def main():
    full, light, release = (Path(a).resolve() for a in sys.argv[1:4])
    _, help_text, _ = run(light, "--help")
    commands = [line.split()[0] for line in help_text.decode().split("Commands:")[1]
                .split("Options:")[0].splitlines() if line.strip()]
    check(sorted(commands) == ["help", "info", "verify"],
          f"the light binary offers verify and info only (it offers {commands})")
    _, info, _ = run(full, "info", release, "--json")
    pins = ["--expect-version", json.loads(info)["version"],
            "--expect-manifest", json.loads(info)["manifest_sha256"]]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, copy in damaged_copies(release, tmp):
            invocations = [
                ["verify", copy], ["verify", copy, "--json"], ["verify", copy, *pins],
                ["verify", copy, "--format", "github"], ["info", copy], ["info", copy, "--json"],
            ]
            for args in invocations:
                a, b = run(full, *args), run(light, *args)
                shown = " ".join(str(x).replace(str(copy), "RELEASE") for x in args)
                check(a == b, f"{name}: `{shown}` the same from both (exit {a[0]})")
            reports = []
            for binary, out in [(full, tmp / "full.xml"), (light, tmp / "light.xml")]:
                code = run(binary, "verify", copy, "--format", "junit", "--out", out)[0]
                reports.append((code, out.read_bytes() if out.exists() else None))
                out.unlink(missing_ok=True)
            check(reports[0] == reports[1], f"{name}: the same JUnit report from both")
            if name == "intact":
                check(reports[0][0] == 0, "intact: verify passes")
            else:
                check(reports[0][0] == 1, f"{name}: verify fails with exit 1")


if __name__ == "__main__":
    main()
