#!/usr/bin/env python3
"""Two studies a designer runs from Python with flexbeam (README, "From Python"):

1. the design sweep of a spacecraft's solar panel: a panel clamped to the bus 1 m from its
   centre, spun up in 10 s; how far its tip swings and how hard its root is bent, against the
   panel's length and the final spin rate (the reduced model, 400 runs on two threads);
2. the fit of a damping ratio to a measured decay: the panel's free vibration after an abrupt
   spin-up, "measured" here by a flexbeam run at a damping ratio of 1.5 % with noise added (a
   stand-in for a test's accelerometer record), and the ratio found again by scipy.optimize,
   each trial a flexbeam run.

    pip install ./crates/flexbeam-py matplotlib scipy
    python3 examples/python/panel_design.py [OUT]     # figures into OUT (default results/python)
"""

import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import minimize_scalar  # noqa: E402

import flexbeam  # noqa: E402

PANEL = """
name = "solar_panel"
[material]                # an aluminium honeycomb panel's beam properties
mass_per_length = 2.0     # kg/m
youngs_modulus = 7.0e10   # Pa
area = 4.0e-4             # m^2
second_moment = 4.0e-7    # m^4

[[beam]]
name = "panel"
from = "hub"
root = [1.0, 0.0]         # on the bus, 1 m from its centre
length = 6.0
angle_deg = 0.0
elements = 12

[motion]
profile = "spin-up"
omega_s = 2.0
t_s = 10.0

[simulation]
t_end = 15.0
dt = 1.0e-2
models = ["reduced"]
modes = 3
"""


def design_sweep(out):
    base = flexbeam.Scenario.from_toml(PANEL)
    lengths = np.linspace(3.0, 12.0, 20)
    rates = np.linspace(0.5, 4.0, 20)

    def point(args):
        length, rate = args
        s = base.copy().set("beam[1].length", float(length)).set("motion.omega_s", float(rate))
        r = s.run()["reduced"]
        return np.abs(r["panel_end_v"]).max(), np.abs(r["panel_root_M"]).max()

    grid = [(length, rate) for length in lengths for rate in rates]
    start = time.perf_counter()
    with ThreadPoolExecutor(2) as pool:
        values = np.array(list(pool.map(point, grid)))
    elapsed = time.perf_counter() - start
    tip = values[:, 0].reshape(len(lengths), len(rates))
    moment = values[:, 1].reshape(len(lengths), len(rates))
    print(f"design sweep: {len(grid)} runs in {elapsed:.2f} s on two threads")

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for ax, data, title, unit in (
        (axes[0], tip * 100, "peak tip deflection", "cm"),
        (axes[1], moment, "peak root bending moment", "N m"),
    ):
        c = ax.contourf(rates, lengths, data, levels=14, cmap="viridis")
        ax.contour(rates, lengths, data, levels=c.levels, colors="k", linewidths=0.3)
        fig.colorbar(c, ax=ax, label=f"{title} ({unit})")
        ax.set_xlabel("final spin rate (rad/s), reached in 10 s")
        ax.set_ylabel("panel length (m)")
        ax.set_title(title)
    fig.suptitle("solar panel on a 1 m bus, spun up in 10 s (reduced model, 3 modes)")
    path = os.path.join(out, "panel_design_sweep.png")
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def damping_fit(out):
    decay = flexbeam.Scenario.from_toml(PANEL)
    decay.set("motion.omega_s", 1.0).set("motion.t_s", 0.5).set("simulation.t_end", 20.0)
    decay.set("simulation.dt", 2.0e-3).set("damping", {"ratio": 0.015})
    measured = decay.run()["reduced"]
    rng = np.random.default_rng(7)
    t = measured.t
    noise = 0.02 * np.abs(measured["panel_end_v"]).max()
    record = measured["panel_end_v"] + rng.normal(0.0, noise, len(t))

    def misfit(zeta):
        r = decay.copy().set("damping", {"ratio": float(zeta)}).run()["reduced"]
        return float(np.mean((r["panel_end_v"] - record) ** 2))

    start = time.perf_counter()
    fit = minimize_scalar(misfit, bounds=(0.001, 0.1), method="bounded", options={"xatol": 1e-5})
    elapsed = time.perf_counter() - start
    print(f"damping fit: ratio {fit.x:.5f} (the record's: 0.01500) in {fit.nfev} runs, {elapsed:.2f} s")
    best = decay.copy().set("damping", {"ratio": float(fit.x)}).run()["reduced"]

    fig, ax = plt.subplots(figsize=(9, 3.6), constrained_layout=True)
    ax.plot(t, record * 100, ".", ms=1.5, color="0.6", label="record (1.5 % damping, noise added)")
    ax.plot(t, best["panel_end_v"] * 100, lw=1.0, label=f"flexbeam at the fitted ratio, {100 * fit.x:.2f} %")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tip deflection (cm)")
    ax.set_title("fit of a damping ratio to a decay: spin-up to 1 rad/s in 0.5 s, then free vibration")
    ax.legend(loc="upper right")
    path = os.path.join(out, "panel_damping_fit.png")
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join("results", "python")
    os.makedirs(out, exist_ok=True)
    design_sweep(out)
    damping_fit(out)
