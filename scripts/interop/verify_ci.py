#!/usr/bin/env python3
"""`datagrace verify` as a CI job runs it (docs/ci.md), on a release and a tampered copy:

  * pinned to the release's own version and manifest SHA-256 (from `info --json`) it
    passes; pinned to another version or manifest it fails with exit 1;
  * `--format github` prints one `::error file=…` annotation per problem of the tampered
    copy and nothing but a notice for the intact release;
  * `--format junit --out FILE` writes JUnit XML that Python's XML parser reads: a
    testsuite whose tests/failures counts match its testcases, one testcase per file the
    manifest lists, the tampered file's testcase failing with its problem;
  * without Rust: `sha256sum -c SHA256SUMS` passes on the release, fails on the copy.
Exits 1 on the first disagreement.

usage: verify_ci.py DATAGRACE_BIN RELEASE_DIR
"""
import json
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        sys.exit(1)


def run(*args, cwd=None):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, cwd=cwd)


def junit(binary, release, out):
    result = run(binary, "verify", release, "--format", "junit", "--out", out)
    suite = ET.parse(out).getroot().find("testsuite")
    cases = suite.findall("testcase")
    failed = [c for c in cases if c.find("failure") is not None]
    check(int(suite.get("tests")) == len(cases) and int(suite.get("failures")) == len(failed),
          f"JUnit counts match its {len(cases)} testcases ({len(failed)} failing)")
    check(all(c.get("name") and c.get("classname") for c in cases),
          "every testcase has a name and a classname")
    return result, cases, failed


def main():
    binary, release = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
    info = json.loads(run(binary, "info", release, "--json").stdout)
    pinned = run(binary, "verify", release, "--expect-version", info["version"],
                 "--expect-manifest", info["manifest_sha256"])
    check(pinned.returncode == 0, "verify pinned to the release's version and manifest passes")
    wrong = run(binary, "verify", release, "--expect-version", "9.9.9")
    check(wrong.returncode == 1 and "9.9.9 was expected" in wrong.stdout + wrong.stderr,
          "verify --expect-version 9.9.9 fails with exit 1 and says so")
    other = run(binary, "verify", release, "--expect-manifest", "0" * 64)
    check(other.returncode == 1, "verify --expect-manifest of another release fails with exit 1")

    listed = {f["path"] for f in json.loads((release / "manifest.json").read_text())["files"]}
    with tempfile.TemporaryDirectory() as tmp:
        tampered = Path(tmp) / "tampered"
        shutil.copytree(release, tampered)
        data = bytearray((tampered / "grid.parquet").read_bytes())
        data[len(data) // 2] ^= 0xFF
        (tampered / "grid.parquet").write_bytes(data)

        clean = run(binary, "verify", release, "--format", "github")
        check(clean.returncode == 0 and "::error" not in clean.stdout
              and "::notice" in clean.stdout, "github format: only a notice for the intact release")
        bad = run(binary, "verify", tampered, "--format", "github")
        errors = [l for l in bad.stdout.splitlines() if l.startswith("::error file=")]
        check(bad.returncode == 1 and errors and all("grid.parquet" in l for l in errors),
              f"github format: {len(errors)} ::error annotation(s) on grid.parquet, exit 1")

        result, cases, failed = junit(binary, release, Path(tmp) / "clean.xml")
        check(result.returncode == 0 and not failed
              and {c.get("name") for c in cases} == listed | {"manifest.json", "SHA256SUMS"},
              "junit: one passing testcase per file of the intact release")
        result, cases, failed = junit(binary, tampered, Path(tmp) / "bad.xml")
        check(result.returncode == 1 and [c.get("name") for c in failed] == ["grid.parquet"],
              "junit: the tampered file's testcase fails, exit 1")

        check(run("sha256sum", "--quiet", "-c", "SHA256SUMS", cwd=release).returncode == 0,
              "sha256sum -c SHA256SUMS passes on the release")
        check(run("sha256sum", "--quiet", "-c", "SHA256SUMS", cwd=tampered).returncode != 0,
              "sha256sum -c SHA256SUMS fails on the tampered copy")


if __name__ == "__main__":
    main()
