#!/usr/bin/env python3
"""Regenerates README.md's generated blocks (`<!-- begin NAME ... -->` ... `<!-- end NAME -->`)
and the figures it shows, in one run, and dates them. The tests (tests/integration/readme.rs and
the study tests) compare every deterministic number of these blocks with a fresh computation;
this script refreshes the timings beside them.

    cargo build --release && python3 bench/readme.py      # from anywhere; about a minute

Blocks: run-example (`flexbeam run scenarios/right_angle.toml`), table2 (`compare
full-vs-reduced`), accuracy (`compare accuracy scenarios/straight_10m.toml`), accuracy-damped
(`compare accuracy scenarios/abrupt_start_damped.toml`), auto-table
(bench/auto_table.py). It also rewrites results/ with the commands of README's "Results".
"""
import datetime
import os
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLEXBEAM = os.path.join(ROOT, "target", "release", "flexbeam")


def flexbeam(*args):
    out = subprocess.run([FLEXBEAM, *args], cwd=ROOT, check=True, capture_output=True, text=True)
    return out.stdout


def replace_block(text, name, body, source):
    pattern = re.compile(r"<!-- begin " + re.escape(name) + r"\b.*?-->\n.*?<!-- end " + re.escape(name) + r" -->", re.S)
    if not pattern.search(text):
        sys.exit(f"README.md has no block {name}")
    stamp = datetime.date.today().isoformat()
    header = f"<!-- begin {name} (bench/readme.py, {stamp}: {source}) -->"
    return pattern.sub(lambda _: f"{header}\n{body.strip()}\n<!-- end {name} -->", text)


def screenshot(page, png):
    """The top of `page` as headless Chromium draws it after 2.5 s of (virtual) time."""
    browser = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
    if browser is None:
        sys.exit("the report's screenshot needs Chromium (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--no-first-run",
                        f"--user-data-dir={profile}", "--window-size=1200,1900", "--virtual-time-budget=2500",
                        f"--screenshot={png}", "file://" + page], check=True, capture_output=True)


def main():
    results = os.path.join(ROOT, "results")
    run = flexbeam("run", "scenarios/right_angle.toml", "--out", results)
    run = "\n".join(l for l in run.splitlines() if not l.startswith("wrote "))
    flexbeam("compare", "full-vs-reduced", "--out", results, "-q")
    flexbeam("compare", "stiffening", "scenarios/right_angle.toml", "--out", results, "-q")
    flexbeam("modes", "scenarios/right_angle.toml", "--sweep", "0:10:0.25", "--count", "3", "--out", results, "-q")
    flexbeam("compare", "elements", "scenarios/straight_10m.toml", "--out", results, "-q")
    flexbeam("compare", "accuracy", "scenarios/straight_10m.toml", "--out", results, "-q")
    flexbeam("compare", "accuracy", "scenarios/abrupt_start_damped.toml", "--out", results, "-q")
    flexbeam("run", "scenarios/tree_T.toml", "--plot", "--out", results, "-q")
    flexbeam("run", "scenarios/robot_arm_slew.toml", "--plot", "--out", results, "-q")
    # The report last: it embeds the studies above found in results/right_angle/.
    flexbeam("report", "scenarios/right_angle.toml", "--out", results, "-q")
    screenshot(os.path.join(results, "right_angle", "report.html"), os.path.join(results, "right_angle", "report.png"))
    auto = subprocess.run([sys.executable, os.path.join(ROOT, "bench", "auto_table.py")], check=True, capture_output=True, text=True).stdout

    path = os.path.join(ROOT, "README.md")
    with open(path) as f:
        text = f.read()
    text = replace_block(text, "run-example", f"```\n{run}\n```", "flexbeam run scenarios/right_angle.toml")
    with open(os.path.join(results, "table2.md")) as f:
        text = replace_block(text, "table2", f.read(), "results/table2.md")
    with open(os.path.join(results, "straight_10m", "accuracy.md")) as f:
        text = replace_block(text, "accuracy", f.read(), "results/straight_10m/accuracy.md")
    with open(os.path.join(results, "abrupt_start_damped", "accuracy.md")) as f:
        text = replace_block(text, "accuracy-damped", f.read(), "results/abrupt_start_damped/accuracy.md")
    text = replace_block(text, "auto-table", auto, "bench/auto_table.py")
    with open(path, "w") as f:
        f.write(text)
    print("README.md blocks regenerated; check `git diff README.md` and look at the figures in results/")


if __name__ == "__main__":
    main()
