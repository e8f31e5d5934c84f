#!/usr/bin/env python3
"""What calling flexbeam from Python costs, measured side by side in one run (BENCHMARKS.md):

1. a reduced-model run of the right angle (scenarios/right_angle.toml): what each Python call
   costs beyond the library's run inside it (`Result.run_s`), the median of 200 calls;
2. 1000 runs from two Python threads (ThreadPoolExecutor, `base.run(set=point)`) against
   `flexbeam sweep --jobs 2` on the same grid: the pytest sweep's (0.2 ms a run, the best of
   three) and the right angle's reduced model over its spin rate and second beam's length (7 ms
   a run, one each).

    cargo build --release && pip install ./crates/flexbeam-py && python3 bench/python.py
"""
import itertools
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


def sweep_from_threads(label, text, keys, column, repeats):
    """`flexbeam sweep --jobs 2` on the grid of `keys` ({key: (start, stop, step)}) against two
    Python threads running the same points, the best of `repeats` each."""
    with tempfile.TemporaryDirectory() as tmp:
        base_file = os.path.join(tmp, "sweep_base.toml")
        open(base_file, "w").write(text)
        sets = []
        for key, (a, b, step) in keys.items():
            sets += ["--set", f"{key}={a}:{b}:{step}"]
        cli = []
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run([FLEXBEAM, "sweep", base_file, *sets, "--jobs", "2", "--out", tmp, "-q"], check=True)
            cli.append(time.perf_counter() - start)
        base = flexbeam.Scenario.from_toml(base_file)
        axes = [[a + k * step for k in range(int(round((b - a) / step)) + 1)] for a, b, step in keys.values()]
        grid = [dict(zip(keys, values)) for values in itertools.product(*axes)]

        def point(values):
            return base.run(set=values)["reduced"][column].min()

        py = []
        for _ in range(repeats):
            start = time.perf_counter()
            with ThreadPoolExecutor(2) as pool:
                list(pool.map(point, grid))
            py.append(time.perf_counter() - start)
    print(f"{label}, {len(grid)} runs: flexbeam sweep --jobs 2 {min(cli):.3f} s (the whole process), two Python "
          f"threads {min(py):.3f} s: {min(py) / min(cli):.2f} times")


RIGHT_ANGLE = open(os.path.join(ROOT, "scenarios", "right_angle.toml")).read().replace(
    'models = ["full", "reduced"]', 'models = ["reduced"]')

if __name__ == "__main__":
    call_overhead()
    sweep_from_threads("the pytest sweep (0.2 ms a run)", SWEEP_BASE,
                       {"motion.omega_s": (0.25, 10, 0.25), "beam[1].length": (4, 16, 0.5)}, "beam1_end_v", 3)
    sweep_from_threads("the right angle, reduced (7 ms a run)", RIGHT_ANGLE,
                       {"motion.omega_s": (1, 10.75, 0.25), "beam[2].length": (0.5, 2.9, 0.1)}, "beam1_end_v", 1)
