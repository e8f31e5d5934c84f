#!/usr/bin/env python3
"""What calling flexbeam from Python costs, measured side by side in one run (BENCHMARKS.md):

1. a reduced-model run of the right angle (scenarios/right_angle.toml): what each Python call
   costs beyond the library's run inside it (`Result.run_s`), the median of 200 calls;
2. 1000 runs from two Python threads (ThreadPoolExecutor) against `flexbeam sweep --jobs 2` on
   the same grid (the pytest sweep's scenario and grid), the best of three each.

    cargo build --release && pip install ./crates/flexbeam-py && python3 bench/python.py
"""
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

import flexbeam

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLEXBEAM = os.path.join(ROOT, "target", "release", "flexbeam")
sys.path.insert(0, os.path.join(ROOT, "crates", "flexbeam-py", "tests"))
from test_flexbeam import SWEEP_BASE  # noqa: E402


def call_overhead():
    s = flexbeam.Scenario.from_toml(os.path.join(ROOT, "scenarios", "right_angle.toml"))
    s.set("simulation.models", ["reduced"])
    totals, inside = [], []
    for _ in range(200):
        start = time.perf_counter()
        r = s.run()
        totals.append(time.perf_counter() - start)
        inside.append(r.run_s)
    run = statistics.median(inside)
    extra = statistics.median(t - r for t, r in zip(totals, inside))
    print(f"right angle, reduced: the library's run {run * 1e3:.3f} ms (median), the Python call's own "
          f"cost {extra * 1e3:.3f} ms (median of each call's total less its run): {100 * extra / run:.2f} %")


def sweep_from_threads():
    with tempfile.TemporaryDirectory() as tmp:
        base_file = os.path.join(tmp, "panel_sweep.toml")
        open(base_file, "w").write(SWEEP_BASE)
        omegas = [0.25 * k for k in range(1, 41)]
        lengths = [4.0 + 0.5 * k for k in range(25)]
        cli = []
        for _ in range(3):
            start = time.perf_counter()
            subprocess.run([FLEXBEAM, "sweep", base_file, "--set", "motion.omega_s=0.25:10:0.25", "--set",
                            "beam[1].length=4:16:0.5", "--jobs", "2", "--out", tmp, "-q"], check=True)
            cli.append(time.perf_counter() - start)
        base = flexbeam.Scenario.from_toml(base_file)

        def point(args):
            w, length = args
            r = base.run(set={"motion.omega_s": w, "beam[1].length": length})["reduced"]
            return r["beam1_end_v"].min()

        grid = [(w, length) for w in omegas for length in lengths]
        py = []
        for _ in range(3):
            start = time.perf_counter()
            with ThreadPoolExecutor(2) as pool:
                list(pool.map(point, grid))
            py.append(time.perf_counter() - start)
    print(f"{len(grid)} runs: flexbeam sweep --jobs 2 {min(cli):.3f} s (the whole process), two Python threads "
          f"{min(py):.3f} s: {min(py) / min(cli):.2f} times")


if __name__ == "__main__":
    call_overhead()
    sweep_from_threads()
