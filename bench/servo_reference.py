#!/usr/bin/env python3
"""The servo reference of tests/data/servo_slew_5m.csv, from an independent multibody code.

Run by hand (not in CI), from the repository root: `pip install numpy exudyn`, then
`python3 bench/servo_reference.py [elements] [dt]` (default 32 elements, dt 2.5e-4; it prints the
CSV to stdout).

The scene is scenarios/robot_arm_servo.toml undamped: a 5 m link (the paper's Table 1 section)
clamped to a hub of 5 kg m^2 pinned at its centre, a 2 kg payload (0.02 kg m^2) at its end, in a
horizontal plane. A PD servo, `tau = kp (theta_r - theta) + kd (omega_r - omega)` clipped to
+-120 N m, kp = 2000 N m/rad and kd = 600 N m s/rad, tracks a rest-to-rest slew through 90 deg in
3 s, `theta_r = A (t/T - sin(2 pi t/T) / (2 pi))`. 0 to 8 s.

Exudyn 1.13.6's geometrically exact 2D beam (ObjectBeamGeometricallyExact2D: shear stiffness 10 EA,
the section's rotary inertia rho I / A), whose first node is the hub: a rigid body of J = 5 kg m^2
on it, its translation held by coordinate constraints, the servo's torque a LoadTorqueVector whose
user function reads the node's angle and rate. The payload is a rigid body on the last node.
Generalized-alpha without numerical damping, Newton to a relative (and an absolute) 1e-6, as
bench/peers.py runs Exudyn.
"""
import math
import sys

import numpy as np

RHO, EI, EA, L = 1.2, 14000.0, 2.8e7, 5.0
J_HUB, MASS, MASS_INERTIA = 5.0, 2.0, 0.02
KP, KD, LIMIT = 2000.0, 600.0, 120.0
ANGLE, T_S = math.pi / 2, 3.0
T_END = float(__import__("os").environ.get("T_END", 8.0))


def reference(t):
    """The slew's angle and rate at t."""
    if t >= T_S:
        return ANGLE, 0.0
    k = 2 * math.pi / T_S
    return ANGLE * (t / T_S - math.sin(k * t) / (2 * math.pi)), ANGLE / T_S * (1 - math.cos(k * t))


def servo(t, theta, omega):
    theta_r, omega_r = reference(t)
    tau = KP * (theta_r - theta) + KD * (omega_r - omega)
    return max(-LIMIT, min(LIMIT, tau))


def main(elements=32, dt=2.5e-4):
    import exudyn as exu
    from exudyn.itemInterface import (
        CoordinateConstraint,
        LoadTorqueVector,
        MarkerNodeCoordinate,
        MarkerNodeRigid,
        NodePointGround,
        NodeRigidBody2D,
        ObjectBeamGeometricallyExact2D,
        ObjectRigidBody2D,
        SensorNode,
    )

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    h = L / elements
    nodes = [mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[i * h, 0.0, 0.0])) for i in range(elements + 1)]
    for i in range(elements):
        mbs.AddObject(ObjectBeamGeometricallyExact2D(
            nodeNumbers=[nodes[i], nodes[i + 1]], length=h, massPerLength=RHO,
            crossSectionInertia=RHO * 2e-7 / 4e-4, bendingStiffness=EI, axialStiffness=EA, shearStiffness=10 * EA))
    mbs.AddObject(ObjectRigidBody2D(nodeNumber=nodes[0], physicsMass=0.0, physicsInertia=J_HUB))
    mbs.AddObject(ObjectRigidBody2D(nodeNumber=nodes[-1], physicsMass=MASS, physicsInertia=MASS_INERTIA))
    ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=mbs.AddNode(NodePointGround()), coordinate=0))
    for c in range(2):
        marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=c))
        mbs.AddObject(CoordinateConstraint(markerNumbers=[ground, marker]))
    hub = nodes[0]

    def torque(mbs, t, load):
        theta = mbs.GetNodeOutput(hub, exu.OutputVariableType.Rotation)[2]
        omega = mbs.GetNodeOutput(hub, exu.OutputVariableType.AngularVelocity)[2]
        return [0.0, 0.0, servo(t, theta, omega)]

    mbs.AddLoad(LoadTorqueVector(markerNumber=mbs.AddMarker(MarkerNodeRigid(nodeNumber=hub)),
                                 loadVector=[0, 0, 0], loadVectorUserFunction=torque))
    s_hub = [mbs.AddSensor(SensorNode(nodeNumber=hub, storeInternal=True, outputVariableType=v))
             for v in (exu.OutputVariableType.Rotation, exu.OutputVariableType.AngularVelocity)]
    s_tip = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True, outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps = int(round(T_END / dt))
    ss.timeIntegration.endTime = T_END
    ss.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    ss.timeIntegration.newton.relativeTolerance = 1e-6
    ss.timeIntegration.newton.absoluteTolerance = 1e-6
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    ss.timeIntegration.verboseMode = int(__import__("os").environ.get("VERBOSE", 0))
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = 0.01
    exu.SolveDynamic(mbs, ss)
    rotation, rate = (mbs.GetSensorStoredData(s)[:, 3] for s in s_hub)
    data = mbs.GetSensorStoredData(s_tip)
    print("t,theta,omega,torque,tip_v,tip_u")
    for t, th, w, x, y in zip(data[:, 0], rotation, rate, data[:, 1], data[:, 2]):
        # The end's elastic displacement in the hub frame: its position turned by -theta, less L.
        u, v = math.cos(th) * x + math.sin(th) * y - L, -math.sin(th) * x + math.cos(th) * y
        print(f"{t:.9e},{th:.9e},{w:.9e},{servo(t, th, w):.9e},{v:.9e},{u:.9e}")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(int(args[0]) if args else 32, float(args[1]) if len(args) > 1 else 2.5e-4)
