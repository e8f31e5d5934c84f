#!/usr/bin/env python3
"""Regenerates the generated blocks of README.md and docs/*.md (`<!-- begin NAME ... -->` ...
`<!-- end NAME -->`) and the figures they show (docs/images/), in one run, and dates them. The tests (tests/integration/readme.rs and
the study tests) compare every deterministic number of these blocks with a fresh computation;
this script refreshes the timings beside them.

    cargo build --release && python3 bench/readme.py      # from anywhere; about a minute

Blocks: run-example (`flexbeam run scenarios/right_angle.toml`), table2 (`compare
full-vs-reduced`), accuracy (`compare accuracy scenarios/straight_10m.toml`), accuracy-damped
(`compare accuracy scenarios/abrupt_start_damped.toml`), auto-table
(bench/auto_table.py). The commands write into a temporary folder, never into results/.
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


PAGES = ["README.md"] + sorted(os.path.join("docs", f) for f in os.listdir(os.path.join(ROOT, "docs")) if f.endswith(".md"))

# The figures the docs show: (what a command wrote, relative to its --out) -> docs/images/NAME.
FIGURES = {
    "table2.png": "table2.png",
    "right_angle/stiffening.png": "right_angle_stiffening.png",
    "right_angle/campbell.png": "right_angle_campbell.png",
    "right_angle/report.png": "right_angle_report.png",
    "straight_10m/elements_convergence.png": "straight_10m_elements_convergence.png",
    "tree_T/response.png": "tree_T_response.png",
    "tree_T/shape.png": "tree_T_shape.png",
    "robot_arm_slew/response.png": "robot_arm_slew_response.png",
}


def replace_block(name, body, source):
    """Rewrites the block `name` in whichever page holds it."""
    pattern = re.compile(r"<!-- begin " + re.escape(name) + r"\b.*?-->\n.*?<!-- end " + re.escape(name) + r" -->", re.S)
    for page in PAGES:
        path = os.path.join(ROOT, page)
        with open(path) as f:
            text = f.read()
        if pattern.search(text):
            stamp = datetime.date.today().isoformat()
            header = f"<!-- begin {name} (bench/readme.py, {stamp}: {source}) -->"
            with open(path, "w") as f:
                f.write(pattern.sub(lambda _: f"{header}\n{body.strip()}\n<!-- end {name} -->", text))
            return
    sys.exit(f"no page of README.md and docs/ has the block {name}")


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
    with tempfile.TemporaryDirectory() as results:
        generate(results)


def generate(results):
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
    # The report last: it embeds the studies above found in <results>/right_angle/.
    flexbeam("report", "scenarios/right_angle.toml", "--out", results, "-q")
    screenshot(os.path.join(results, "right_angle", "report.html"), os.path.join(results, "right_angle", "report.png"))
    auto = subprocess.run([sys.executable, os.path.join(ROOT, "bench", "auto_table.py")], check=True, capture_output=True, text=True).stdout

    replace_block("run-example", f"```\n{run}\n```", "flexbeam run scenarios/right_angle.toml")
    with open(os.path.join(results, "table2.md")) as f:
        replace_block("table2", f.read(), "flexbeam compare full-vs-reduced")
    with open(os.path.join(results, "straight_10m", "accuracy.md")) as f:
        replace_block("accuracy", f.read(), "flexbeam compare accuracy scenarios/straight_10m.toml")
    with open(os.path.join(results, "abrupt_start_damped", "accuracy.md")) as f:
        replace_block("accuracy-damped", f.read(), "flexbeam compare accuracy scenarios/abrupt_start_damped.toml")
    replace_block("auto-table", auto, "bench/auto_table.py")
    images = os.path.join(ROOT, "docs", "images")
    os.makedirs(images, exist_ok=True)
    for written, name in FIGURES.items():
        shutil.copyfile(os.path.join(results, written), os.path.join(images, name))
    print("blocks regenerated; check `git diff README.md docs/` and look at the figures in docs/images/")


if __name__ == "__main__":
    main()
