#!/usr/bin/env python3
"""Render datagrace's HTML reports in a real browser (Debian's headless Chromium) and check
what a reader would see.

For each report:
  * `chromium --headless --dump-dom`: every section, and every user (release report) or
    take (raw report), is in the rendered DOM; every <svg> has a <title> and a <desc>;
  * Playwright driving the same Chromium: no console error, no page error, no request
    for anything but the file itself and its data: URIs (the page is self-contained);
  * screenshots (the top of the page, the first user, and each section) that are not
    blank, kept under OUT_DIR for a person to look at;
  * the page is at most 10 MB.

The users expected come from the release's takes.parquet (read with pyarrow) or the raw
study's sessions.csv, not from the report itself.

usage:
  report_browser.py release REPORT.html RELEASE_DIR OUT_DIR
  report_browser.py raw REPORT.html RAW_DIR OUT_DIR
"""
import csv
import re
import struct
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
# As root, with this machine's closed network: no sandbox, no background connections.
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SECTIONS = {"release": ["overview", "users", "cohort", "agreement", "splits"],
            "raw": ["overview", "qc", "agreement"]}


def fail(message):
    sys.exit(f"report_browser: {message}")


def expected_users(kind, source):
    if kind == "release":
        import pyarrow.parquet as pq
        return pq.read_table(source / "takes.parquet", columns=["user_id"])["user_id"].to_pylist()
    with open(source / "sessions.csv", newline="") as f:
        return [f"{r['participant_id']}-{r['condition_id']}" for r in csv.DictReader(f)
                if r["status"] == "ok" and r["take_file"]]


def dump_dom(report):
    with tempfile.TemporaryDirectory() as profile:
        out = subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--dump-dom",
                              report.resolve().as_uri()],
                             capture_output=True, text=True, timeout=300)
    if out.returncode != 0 or "<main>" not in out.stdout:
        fail(f"chromium --dump-dom failed ({out.returncode}): {out.stderr[-2000:]}")
    return out.stdout


def check_dom(dom, kind, users):
    for section in SECTIONS[kind]:
        if f'data-section="{section}"' not in dom:
            fail(f"section `{section}` is not in the rendered DOM")
    shown = set(re.findall(r'data-user="([^"]+)"', dom))
    missing = [u for u in users if u not in shown]
    if missing:
        fail(f"{len(missing)} users are not in the rendered DOM, first {missing[0]}")
    svgs = dom.count("<svg")
    described = len(re.findall(r"<svg[^>]*><title>[^<]+</title><desc>[^<]+</desc>", dom))
    if svgs == 0 or described != svgs:
        fail(f"{svgs - described} of {svgs} figures lack a <title> and <desc>")
    return svgs


def png_is_blank(data):
    """True when the decoded image holds (almost) a single colour."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        fail("a screenshot is not a PNG")
    pos, idat = 8, b""
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        if kind == b"IDAT":
            idat += data[pos + 8:pos + 8 + length]
        pos += 12 + length
    raw = zlib.decompress(idat)
    return len(set(raw[::7])) < 8


def browse(report, kind, users, out_dir):
    from playwright.sync_api import sync_playwright
    problems, shots = [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS[1:])
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.on("console", lambda m: m.type == "error" and problems.append(f"console: {m.text}"))
        page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
        url = report.resolve().as_uri()
        page.on("request", lambda r: r.url == url or r.url.startswith("data:")
                or problems.append(f"request for {r.url}"))
        page.goto(url, wait_until="load")
        targets = [("top", None), ("first-user", f'[data-user="{users[0]}"]')]
        targets += [(s, f"#{s}") for s in SECTIONS[kind] if s not in ("users", "qc")]
        for name, selector in targets:
            path = out_dir / f"{kind}-{name}.png"
            if selector is None:
                data = page.screenshot(path=path)
            else:
                data = page.locator(selector).first.screenshot(path=path)
            if png_is_blank(data):
                problems.append(f"screenshot {path.name} is blank")
            shots.append(path)
        browser.close()
    if problems:
        fail("; ".join(problems[:10]))
    return shots


# docs/report.md: the demo release's page stays attachable to a review.
MAX_BYTES = 10_000_000


def main():
    if len(sys.argv) != 5 or sys.argv[1] not in SECTIONS:
        sys.exit(__doc__)
    kind, report, source, out_dir = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3]), Path(sys.argv[4])
    out_dir.mkdir(parents=True, exist_ok=True)
    if report.stat().st_size > MAX_BYTES:
        fail(f"{report} is {report.stat().st_size} bytes, over {MAX_BYTES}")
    users = expected_users(kind, source)
    figures = check_dom(dump_dom(report), kind, users)
    shots = browse(report, kind, users, out_dir)
    print(f"{report}: {len(users)} users, {figures} figures with a text alternative, no console "
          f"errors, no network requests; screenshots {', '.join(s.name for s in shots)} in {out_dir}")


if __name__ == "__main__":
    main()
