#!/usr/bin/env python3
"""The README's `model = "auto"` table: each shipped auto scenario at three tolerances, its plan's
estimated error, its true error against the converged linear model, and what it costs.

Run by hand (not in CI; bench/readme.py runs it for README), from the repository root, after
`cargo build --release`:

    python3 bench/auto_table.py

Converged linear model: the full model with 0.125 m elements and dt = 3.125e-4. True error: the
largest |v - v_ref| over every beam end and the run, relative to the largest peak (the
tolerance's definition). Times are `integration_s` and `auto.planning_s` of summary.json.
"""
import csv
import json
import os
import subprocess
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLEXBEAM = os.path.join(ROOT, "target", "release", "flexbeam")
# scenario: the converged mesh as (length m, angle deg, elements)
SCENES = {
    "straight_10m_auto": [(10.0, 0.0, 80)],
    "right_angle_auto": [(10.0, 0.0, 80), (1.0, -90.0, 8)],
}


def run(work, name, toml):
    path = os.path.join(work, f"{name}.toml")
    with open(path, "w") as f:
        f.write(toml)
    # Exit 4: the tolerance is not met (the linear theory's limit), the files are written.
    code = subprocess.run([FLEXBEAM, "run", path, "--out", os.path.join(work, "out"), "-q"]).returncode
    if code not in (0, 4):
        raise SystemExit(f"flexbeam run {path} exited {code}")
    with open(os.path.join(work, "out", name, "summary.json")) as f:
        return json.load(f)


def lateral(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    columns = [c for c in rows[0] if c.endswith("_v")]
    return {round(float(r["t"]), 6): [float(r[c]) for c in columns] for r in rows}


def rust_e(x, digits):
    """x in Rust's `{:.Ne}` format (1.7e-4, not Python's 1.7e-04), as the tests print it."""
    mantissa, exponent = f"{x:.{digits}e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def main():
    print("| scenario | tolerance | choice | estimated error | true error | meets it (linear theory) | integration of the chosen run | planning | converged full model |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as work:
        for name, mesh in SCENES.items():
            with open(os.path.join(ROOT, "scenarios", "auto", f"{name}.toml")) as f:
                text = f.read()
            beams = "".join(f"[[beam]]\nlength = {l}\nangle_deg = {a}\nelements = {n}\n\n" for l, a, n in mesh)
            converged = run(work, f"{name}_converged", beams + '[motion]\nprofile = "spin-up"\nomega_s = 6.0\nt_s = 15.0\n\n'
                            '[simulation]\nmodels = ["full"]\ndt = 3.125e-4\n')
            reference = lateral(os.path.join(work, "out", f"{name}_converged", "full.csv"))
            peak = max(abs(x) for row in reference.values() for x in row)
            for tolerance in ["1e-2", "1e-3", "1e-4"]:
                label = f"{name}_{tolerance}"
                # The linear candidates only: the table shows the linear plan and where the
                # linear theory ends (at 1e-4 auto would take the nonlinear model).
                summary = run(work, label, text.replace("tolerance = 1e-3", f"tolerance = {tolerance}")
                              .replace('model = "auto"', 'model = "auto"\nmodels = ["full", "reduced"]'))
                model = next(iter(summary["models"]))
                ours = lateral(os.path.join(work, "out", label, f"{model}.csv"))
                error = max(abs(a - b) for t, row in ours.items() if t in reference for a, b in zip(row, reference[t])) / peak
                auto = summary["auto"]
                choices = "; ".join(f"{c['what']} {c['value']}" for c in auto["choices"])
                if auto["meets_tolerance"]:
                    meets = "yes"
                elif auto["linearization_error"] is not None:
                    meets = f"no: linear vs nonlinear {rust_e(auto['linearization_error'], 0)}"
                else:
                    meets = "no"
                print(f"| {name} | {tolerance} | {choices} | {rust_e(auto['linear_estimate'], 1)} | {rust_e(error, 1)} | {meets} | "
                      f"{1e3 * summary['models'][model]['integration_s']:.1f} ms | {auto['planning_s']:.2f} s | "
                      f"{1e3 * converged['models']['full']['integration_s']:.0f} ms |")


if __name__ == "__main__":
    main()
