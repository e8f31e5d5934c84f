#!/usr/bin/env python3
"""flexbeam side by side with the tools a user would otherwise reach for, in one run.

Run by hand (not in CI), from the repository root, after `cargo build --release`:

    pip install numpy scipy exudyn
    python3 bench/peers.py            # prints a Markdown table (paste into BENCHMARKS.md)
    python3 bench/peers.py --equal-error   # each Exudyn element and mesh against the cheapest
                                           # flexbeam nonlinear run at least as accurate

Peers: a NumPy/SciPy Newmark loop on flexbeam's exported linear equations, Exudyn's cubic ANCF
cable element (ObjectANCFCable2D; joints at multiples of 90 degrees) and its geometrically exact 2D beam.

Scenes: the 10 m beam of the paper's Table 1, and the 10 m + 1 m right-angle case, spun up to
6 rad/s in 15 s (eq. 30), 0-30 s. Error: the largest |v - v_ref| over the run at the end of beam 1
against the converged geometrically exact references in tests/data/ (Exudyn, 128 elements per
10 m, dt = 5e-4), relative to its peak. Time: median wall-clock of 3 runs for flexbeam (the
whole process, files included), one run for the peers.
"""
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLEXBEAM = os.path.join(ROOT, "target", "release", "flexbeam")
RHO, EI, EA, TS, OS, T_END = 1.2, 14000.0, 2.8e7, 15.0, 6.0, 30.0
# name: (beams as (length m, angle deg, elements per 10 m), reference file, its column for the end of beam 1)
SCENES = {
    "10 m beam": ([(10.0, 0.0)], "spinup_10m_omega6.csv", "tip_v"),
    "10 m + 1 m right angle": ([(10.0, 0.0), (1.0, -90.0)], "right_angle_10_1_omega6.csv", "joint_v"),
}


def reference(scene):
    with open(os.path.join(ROOT, "tests", "data", SCENES[scene][1])) as f:
        return np.array([float(r[SCENES[scene][2]]) for r in csv.DictReader(f)])


def mesh(scene, per_10m):
    """The scene's beams with elements at per_10m elements per 10 m (at least 1 per beam)."""
    return [(length, angle, max(1, round(per_10m * length / 10.0))) for length, angle in SCENES[scene][0]]


def error(v, ref):
    n = min(len(v), len(ref))
    return float(np.max(np.abs(np.asarray(v[:n]) - ref[:n])) / np.max(np.abs(ref)))


def median_time(fn, runs=3):
    times, out = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times)


def scenario(beams, dt, models, extra=""):
    text = 'name = "peer"\n'
    for length, angle, elements in beams:
        text += f"[[beam]]\nlength = {length}\nangle_deg = {angle}\nelements = {elements}\n\n"
    return text + (
        f'[motion]\nprofile = "spin-up"\nomega_s = {OS}\nt_s = {TS}\n\n'
        f"[simulation]\nt_end = {T_END}\ndt = {dt}\nmodels = {json.dumps(models)}\n{extra}\n"
    )


def scenario_file(beams, dt, models, extra=""):
    """A fresh folder holding the scenario as peer.toml: (the folder, the file's path)."""
    d = tempfile.mkdtemp()
    path = os.path.join(d, "peer.toml")
    with open(path, "w") as f:
        f.write(scenario(beams, dt, models, extra))
    return d, path


def flexbeam(beams, dt, model, extra=""):
    d, path = scenario_file(beams, dt, [model], extra)

    def once():
        subprocess.run([FLEXBEAM, "run", path, "--out", d, "-q"], check=True)
        with open(os.path.join(d, "peer", f"{model}.csv")) as f:
            return [float(r["beam1_end_v"]) for r in csv.DictReader(f)]

    return median_time(once)


def theta_motion(t):
    """omega, omega', omega^2 of the spin-up (paper eq. 30)."""
    if t < TS:
        w = OS / TS * (t - TS / (2 * math.pi) * math.sin(2 * math.pi * t / TS))
        wd = OS / TS * (1 - math.cos(2 * math.pi * t / TS))
    else:
        w, wd = OS, 0.0
    return w, wd


def numpy_newmark(beams, dt):
    """The same linear stiffened equations, exported by `flexbeam export`, integrated by a plain
    NumPy/SciPy Newmark loop as a user might write it (dense LU, refactored while omega changes)."""
    import scipy.linalg as sl

    d, path = scenario_file(beams, dt, ["full"])
    subprocess.run([FLEXBEAM, "export", path, "--out", d, "-q"], check=True)
    with open(os.path.join(d, "peer", "matrices.json")) as f:
        m = json.load(f)
    def dense(a):  # matrices.json holds sparse (i, j, v) triplets
        d = np.zeros((a["rows"], a["cols"]))
        np.add.at(d, (np.array(a["i"], dtype=int), np.array(a["j"], dtype=int)), np.array(a["v"]))
        return d

    M, G, K = (dense(m[k]) for k in ("mass", "gyroscopic", "stiffness"))
    KG = [dense(x) for x in m["geometric"]]
    F = [np.array(x) for x in m["loads"]]
    tip_v = 3 * beams[0][2] - 2  # v DOF of the end node of beam 1 (along a1)

    def run():
        n = M.shape[0]
        q, v, a = np.zeros(n), np.zeros(n), np.zeros(n)
        beta, gamma = 0.25, 0.5
        steps, every = int(round(T_END / dt)), int(round(0.01 / dt))
        out, last = [0.0], None
        for s in range(1, steps + 1):
            t = s * dt
            w, wd = theta_motion(t)
            Kt = K + wd * (KG[2] + G) + w * w * (KG[3] - M)
            C = 2 * w * G
            if last != (w, wd):
                lu = sl.lu_factor(M + gamma * dt * C + beta * dt * dt * Kt)
                last = (w, wd)
            qs = q + dt * v + dt * dt * (0.5 - beta) * a
            vs = v + dt * (1 - gamma) * a
            f = wd * F[2] + w * w * F[3]
            a = sl.lu_solve(lu, f - C @ vs - Kt @ qs)
            q, v = qs + beta * dt * dt * a, vs + gamma * dt * a
            if s % every == 0:
                out.append(q[tip_v])
        return out

    return median_time(run, runs=1)


def theta(t):
    """The hub angle of the spin-up (the integral of eq. 30), rad."""
    if t < TS:
        k = TS / (2 * math.pi)
        return OS / TS * (0.5 * t * t + k * k * (math.cos(t / k) - 1))
    return OS * (0.5 * TS + (t - TS))


def exudyn_solve(mbs, sensor, dt):
    """Assembles and integrates an Exudyn system as both Exudyn peers are run (generalized-alpha
    without numerical damping, modified Newton to a relative 1e-6 or an absolute 1e-6 N, the
    sparse solver) and returns the sensed inertial position of the end of beam 1 turned into the
    hub frame's lateral component, one value per 0.01 s."""
    import exudyn as exu

    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps = int(round(T_END / dt))
    ss.timeIntegration.endTime = T_END
    ss.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    ss.timeIntegration.newton.relativeTolerance = 1e-6
    # Exudyn's default absolute tolerance (1e-10, on the residual's root mean square) cannot be
    # met from rest, where the residual is tiny: with it the cable's Newton failed in 1400 steps
    # of the first 0.2 s and the step adapted down to 8e-6 s (49 000 steps, 3.7 times the time,
    # 0.038 % against 0.017 % here); the geometrically exact beam's time and error barely change.
    ss.timeIntegration.newton.absoluteTolerance = 1e-6
    ss.timeIntegration.newton.useModifiedNewton = True
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    ss.timeIntegration.verboseMode = 0
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = 0.01
    exu.SolveDynamic(mbs, ss)
    data = mbs.GetSensorStoredData(sensor)
    th = np.array([theta(t) for t in data[:, 0]])
    return list(-np.sin(th) * data[:, 1] + np.cos(th) * data[:, 2])


def exudyn_beam(beams, dt):
    """Exudyn's geometrically exact 2D beam (ObjectBeamGeometricallyExact2D), root rotation
    prescribed through a coordinate constraint whose offset a pre-step hook sets; beams welded
    at an angle share the joint's displacements and rotation through three coordinate
    constraints between the end node of one and the first node of the next.

    Newton's relative tolerance is 1e-6, the loosest that reaches the mesh's accuracy in both
    scenes: for the 10 m beam 1e-4, 1e-5 and 1e-6 give the same error (0.037-0.042 %) in
    2.0-2.6 s, but for the right angle 1e-4 leaves 0.9 % (1e-6: 0.057 %); at 1e-7 the 10 m run
    takes 7 s and at 1e-8 more than 200 s, modified Newton then iterating to its limit in many
    steps."""
    import exudyn as exu
    from exudyn.itemInterface import CoordinateConstraint, MarkerNodeCoordinate, NodePointGround, NodeRigidBody2D
    from exudyn.itemInterface import ObjectBeamGeometricallyExact2D, SensorNode

    def run():
        sc = exu.SystemContainer()
        mbs = sc.AddSystem()
        chains, start = [], np.zeros(2)
        for length, angle, elements in beams:
            phi = math.radians(angle)
            axis = np.array([math.cos(phi), math.sin(phi)])
            nodes = [mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[*(start + i * length / elements * axis), phi])) for i in range(elements + 1)]
            for i in range(elements):
                mbs.AddObject(ObjectBeamGeometricallyExact2D(
                    nodeNumbers=[nodes[i], nodes[i + 1]], length=length / elements, massPerLength=RHO,
                    crossSectionInertia=RHO * 2e-7 / 4e-4, bendingStiffness=EI, axialStiffness=EA, shearStiffness=10 * EA))
            chains.append(nodes)
            start = start + length * axis
        for a, b in zip(chains, chains[1:]):
            for c in range(3):
                ma = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=a[-1], coordinate=c))
                mb = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=b[0], coordinate=c))
                mbs.AddObject(CoordinateConstraint(markerNumbers=[ma, mb]))
        nodes = chains[0]
        ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=mbs.AddNode(NodePointGround()), coordinate=0))
        rotation = None
        for c in range(3):
            marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=c))
            obj = mbs.AddObject(CoordinateConstraint(markerNumbers=[ground, marker]))
            rotation = obj if c == 2 else rotation

        def pre_step(mbs, t):
            mbs.SetObjectParameter(rotation, "offset", theta(t))
            return True

        mbs.SetPreStepUserFunction(pre_step)
        sensor = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True, outputVariableType=exu.OutputVariableType.Position))
        return exudyn_solve(mbs, sensor, dt)

    return median_time(run, runs=1)


def exudyn_cable(beams, dt):
    """Exudyn's cubic ANCF cable element (ObjectANCFCable2D, nodes with position and slope), the
    root clamped by prescribing its slope (cos theta, sin theta) through coordinate constraints
    whose offsets a pre-step hook sets. Beams welded at a multiple of 90 degrees share the joint's
    position, and the next beam's slope is the last one's turned by that angle (for -90 degrees
    `s_b = (s_a,y, -s_a,x)`), one coordinate constraint per component; other angles would need a
    constraint between combinations of coordinates, which this runner does not build. Newton and
    integrator settings as for the geometrically exact beam."""
    turns = [round((b[1] - a[1]) / 90.0) for a, b in zip(beams, beams[1:])]
    if any(abs((b[1] - a[1]) - 90.0 * k) > 1e-9 for a, b, k in zip(beams, beams[1:], turns)):
        raise ValueError("the ANCF cable runner welds beams at multiples of 90 degrees only")
    import exudyn as exu
    from exudyn.itemInterface import CoordinateConstraint, MarkerNodeCoordinate, NodePointGround, NodePoint2DSlope1
    from exudyn.itemInterface import ObjectANCFCable2D, SensorNode

    def run():
        sc = exu.SystemContainer()
        mbs = sc.AddSystem()
        chains, start = [], np.zeros(2)
        for length, angle, elements in beams:
            phi = math.radians(angle)
            axis = np.array([math.cos(phi), math.sin(phi)])
            h = length / elements
            nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[*(start + i * h * axis), *axis])) for i in range(elements + 1)]
            for i in range(elements):
                mbs.AddObject(ObjectANCFCable2D(nodeNumbers=[nodes[i], nodes[i + 1]], length=h, massPerLength=RHO, bendingStiffness=EI, axialStiffness=EA))
            chains.append(nodes)
            start = start + length * axis

        def tie(a, ca, b, cb, factor):
            """0 = factor q_b - q_a: coordinate cb of node b follows coordinate ca of node a."""
            ma = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=a, coordinate=ca))
            mb = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=b, coordinate=cb))
            mbs.AddObject(CoordinateConstraint(markerNumbers=[ma, mb], factor1=factor))

        for a, b, k in zip(chains, chains[1:], turns):
            tie(a[-1], 0, b[0], 0, 1.0)
            tie(a[-1], 1, b[0], 1, 1.0)
            # The slope displacements turn with the slope: by k quarter turns, (x, y) -> R^k (x, y).
            (cx, sx), (cy, sy) = {0: ((2, 1), (3, 1)), 1: ((3, -1), (2, 1)), 2: ((2, -1), (3, -1)), 3: ((3, 1), (2, -1))}[k % 4]
            tie(a[-1], cx, b[0], 2, float(sx))
            tie(a[-1], cy, b[0], 3, float(sy))
        nodes = chains[0]
        ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=mbs.AddNode(NodePointGround()), coordinate=0))
        slope = []
        for c in range(4):
            marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=c))
            obj = mbs.AddObject(CoordinateConstraint(markerNumbers=[ground, marker]))
            if c >= 2:
                slope.append(obj)
        phi0 = math.radians(beams[0][1])

        def pre_step(mbs, t):
            th = theta(t) + phi0
            # Coordinates are displacements from the reference slope (cos phi0, sin phi0).
            mbs.SetObjectParameter(slope[0], "offset", math.cos(th) - math.cos(phi0))
            mbs.SetObjectParameter(slope[1], "offset", math.sin(th) - math.sin(phi0))
            return True

        mbs.SetPreStepUserFunction(pre_step)
        sensor = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True, outputVariableType=exu.OutputVariableType.Position))
        return exudyn_solve(mbs, sensor, dt)

    return median_time(run, runs=1)


def ratio(x):
    """A time ratio as BENCHMARKS.md writes it: 1/N (N a whole number) below 0.2, else two
    decimals; "not run" where the peer does not model the scene."""
    if math.isnan(x):
        return "not run"
    return f"1/{1 / x:.0f}" if x < 0.2 else f"{x:.2f}"


# The headline table: (label, flexbeam row, peer row); its ratios are computed, not typed.
HEADLINE = [
    ("flexbeam reduced (3 modes + corrections, dt 1e-2) / Exudyn", "flexbeam reduced, 3 modes + corrections, dt 1e-2", "Exudyn"),
    ("flexbeam full (dt 1e-3) / Exudyn", "flexbeam full, 20 el, dt 1e-3", "Exudyn"),
    ("flexbeam full (dt 1e-2, as accurate here) / Exudyn", "flexbeam full, 20 el, dt 1e-2", "Exudyn"),
    ("flexbeam reduced / NumPy loop on the same equations", "flexbeam reduced, 3 modes + corrections, dt 1e-2", "NumPy"),
    ("flexbeam nonlinear (5 el, more accurate) / Exudyn (16 el)", "flexbeam nonlinear, 5 el, dt 1e-3", "Exudyn"),
    ("flexbeam nonlinear (20 el) / Exudyn (16 el)", "flexbeam nonlinear, 20 el, dt 1e-3", "Exudyn"),
    ("flexbeam nonlinear (5 el) / Exudyn ANCF cable (8 el), both dt 1e-3", "flexbeam nonlinear, 5 el, dt 1e-3", "Exudyn ANCF cable 2D, 8 el, dt 1e-3"),
    ("flexbeam nonlinear (5 el, dt 2.5e-3, more accurate) / Exudyn (16 el)", "flexbeam nonlinear, 5 el, dt 2.5e-3", "Exudyn"),
    ("flexbeam nonlinear (5 el) / Exudyn ANCF cable (8 el), both dt 2.5e-3", "flexbeam nonlinear, 5 el, dt 2.5e-3", "Exudyn ANCF cable 2D, 8 el, dt 2.5e-3"),
]


def main():
    if not os.path.exists(FLEXBEAM):
        sys.exit("build first: cargo build --release")
    import datetime
    print(f"Measured {datetime.date.today().isoformat()} by `python3 bench/peers.py`.")
    times = {}
    for scene in SCENES:
        ref = reference(scene)
        rows = []
        for label, fn in [
            ("flexbeam reduced, 3 modes, 20 el, dt 1e-3", lambda: flexbeam(mesh(scene, 20), 1e-3, "reduced")),
            ("flexbeam reduced, 3 modes + corrections, dt 1e-2", lambda: flexbeam(mesh(scene, 20), 1e-2, "reduced", "correction_modes = true")),
            ("flexbeam full, 20 el, dt 1e-3", lambda: flexbeam(mesh(scene, 20), 1e-3, "full")),
            ("flexbeam full, 20 el, dt 1e-2", lambda: flexbeam(mesh(scene, 20), 1e-2, "full")),
            ("flexbeam nonlinear, 5 el, dt 1e-3", lambda: flexbeam(mesh(scene, 5), 1e-3, "nonlinear")),
            ("flexbeam nonlinear, 5 el, dt 2.5e-3", lambda: flexbeam(mesh(scene, 5), 2.5e-3, "nonlinear")),
            ("flexbeam nonlinear, 20 el, dt 1e-3", lambda: flexbeam(mesh(scene, 20), 1e-3, "nonlinear")),
            ("NumPy/SciPy Newmark loop, same linear equations, 20 el, dt 1e-3", lambda: numpy_newmark(mesh(scene, 20), 1e-3)),
            ("Exudyn ANCF cable 2D, 8 el, dt 1e-3", lambda: exudyn_cable(mesh(scene, 8), 1e-3)),
            ("Exudyn ANCF cable 2D, 8 el, dt 2.5e-3", lambda: exudyn_cable(mesh(scene, 8), 2.5e-3)),
            ("Exudyn geometrically exact 2D beam, 16 el, dt 1e-3", lambda: exudyn_beam(mesh(scene, 16), 1e-3)),
        ]:
            try:
                v, t = fn()
                rows.append((label, t, error(v, ref)))
            except Exception as e:  # a peer that is not installed is reported, not fatal
                rows.append((label, float("nan"), float("nan")))
                print(f"{label}: {e}", file=sys.stderr)
            print(f"{scene}, {label}: {rows[-1][1]:.3f} s, error {100 * rows[-1][2]:.3f} %", file=sys.stderr)
        # Ratios flexbeam / peer. (Elements per 10 m.)
        by_label = {label: t for label, t, _ in rows}
        numpy_t = by_label["NumPy/SciPy Newmark loop, same linear equations, 20 el, dt 1e-3"]
        exudyn_t = by_label["Exudyn geometrically exact 2D beam, 16 el, dt 1e-3"]
        print(f"\n**{scene}**\n")
        print("| model | wall-clock (s) | max error / peak | time / NumPy loop | time / Exudyn |")
        print("| --- | --- | --- | --- | --- |")
        for label, t, e in rows:
            if math.isnan(t):
                print(f"| {label} | not run | | | |")
            else:
                print(f"| {label} | {t:.3f} | {100 * e:.3f} % | {t / numpy_t:.2g} | {t / exudyn_t:.2g} |")
        times[scene] = by_label | {"NumPy": numpy_t, "Exudyn": exudyn_t}
    print("\nHeadline ratios (flexbeam / peer, computed from the rows above):\n")
    print("| | " + " | ".join(SCENES) + " |")
    print("| --- |" + " --- |" * len(SCENES))
    for label, ours, peer in HEADLINE:
        print(f"| {label} | " + " | ".join(ratio(times[s][ours] / times[s][peer]) for s in SCENES) + " |")

def flexbeam_integration(beams, dt, runs=3):
    """flexbeam's nonlinear model: its beam-1 end deflection and the median of its integration
    times from summary.json (the time loop alone, as a peer's solve is its time loop)."""
    d, path = scenario_file(beams, dt, ["nonlinear"])
    times = []
    for _ in range(runs):
        subprocess.run([FLEXBEAM, "run", path, "--out", d, "-q"], check=True)
        with open(os.path.join(d, "peer", "summary.json")) as f:
            times.append(json.load(f)["models"]["nonlinear"]["integration_s"])
    with open(os.path.join(d, "peer", "nonlinear.csv")) as f:
        v = [float(r["beam1_end_v"]) for r in csv.DictReader(f)]
    return v, statistics.median(times)


# The peers at equal error (issue 39): each Exudyn element and mesh at dt 1e-3, against the
# cheapest flexbeam nonlinear run at least as accurate among these meshes (elements per 10 m) and
# steps.
PEERS = [
    ("Exudyn geometrically exact beam, 16 el", lambda beams: exudyn_beam(beams, 1e-3), 16),
    ("Exudyn ANCF cable, 8 el", lambda beams: exudyn_cable(beams, 1e-3), 8),
    ("Exudyn ANCF cable, 4 el", lambda beams: exudyn_cable(beams, 1e-3), 4),
]
FLEXBEAM_MESHES = [2, 3, 4, 5, 6, 8, 10]
FLEXBEAM_STEPS = [1e-2, 5e-3, 2.5e-3, 2e-3, 1e-3]


def equal_error():
    """The table of the peers at equal error, one row per scene and peer."""
    print("\n| scene | peer | its error | its solve (s) | flexbeam at least as accurate | its error | "
          "flexbeam's integration (s) | ratio |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for scene in SCENES:
        ref = reference(scene)
        ours = []
        for per_10m in FLEXBEAM_MESHES:
            for dt in FLEXBEAM_STEPS:
                v, t = flexbeam_integration(mesh(scene, per_10m), dt)
                ours.append((t, error(v, ref), per_10m, dt))
        for label, run, per_10m in PEERS:
            try:
                v, t = run(mesh(scene, per_10m))
            except Exception as e:  # the cable runner models one straight beam only
                print(f"| {scene} | {label} | not run ({e}) | | | | | |")
                continue
            e = error(v, ref)
            fits = [o for o in ours if o[1] <= e]
            if not fits:
                print(f"| {scene} | {label} | {100 * e:.3f} % | {t:.2f} | none of the runs tried | | | |")
                continue
            best = min(fits)
            print(f"| {scene} | {label} | {100 * e:.3f} % | {t:.2f} | {best[2]} el per 10 m, dt {best[3]:g} | "
                  f"{100 * best[1]:.4f} % | {best[0]:.3f} | {t / best[0]:.1f}x |")


if __name__ == "__main__":
    if sys.argv[1:] == ["--equal-error"]:
        equal_error()
    else:
        main()
