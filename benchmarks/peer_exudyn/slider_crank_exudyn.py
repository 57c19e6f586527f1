"""Peer-code side of the slider-crank benchmark: Shin & Yoo's mechanism in Exudyn.

The connecting rod is modelled with Exudyn's geometrically exact planar ANCF
cable element (``ObjectANCFCable2D``: Bernoulli-Euler, axial strain
|r'| - 1, material curvature), so that flexdae's geometrically exact beams
can be compared against an independent code. flexdae's own definition of the
scene is ``cases/slider_crank.py`` (authoritative); this script rebuilds it:

- crank: rigid body (``RigidBody2D``), length 0.1524 m, mass 3.781e-2 kg,
  inertia 7.328e-5 kg m^2 about its centre, pinned to the ground at the
  origin, angular velocity held at omega = 2400 rpm by a velocity-level
  coordinate constraint on its rotation coordinate (angle = omega t, initial
  angle 0: crank along +X);
- rod: ``elements`` equal ANCF cable elements, length 0.3048 m, solid circle
  d = 6.35e-3 m, E = 2.0e11 Pa, mass 7.562e-2 kg, no damping, straight and
  unstrained on the X axis from x = 0.1524 to x = 0.4572; initial velocity
  the rigid rotation about its slider end (v_y = omega Lc (1 - s/L), slope
  rate (0, -omega Lc / L)), i.e. the consistent velocity of the rigid
  mechanism at crank angle 0;
- slider: point mass 3.781e-2 kg (``MassPoint2D``), y held at 0 by a
  coordinate constraint;
- revolute joints (``RevoluteJoint2D``) crank tip - rod node 1 and rod last
  node - slider;
- load (0, -3 m_rod g) N, g = 9.81 m/s^2, at the rod node at L/4 from the
  crank end; no gravity otherwise.

Time integration: Exudyn's generalized-alpha solver (index 3, the default
``DynamicSolverType.GeneralizedAlpha``), fixed step ``--step``, spectral
radius ``--rho-inf`` (default 0.9, Exudyn's default), Exudyn's modified
Newton with its default relative tolerance (``--newton-rtol`` 1e-8) and an
absolute tolerance ``--newton-atol`` of 1e-6 on the L2 norm of the residual
(Exudyn's default 1e-10 lies below the residual's round-off floor, ~1.5e-7
with 32 elements, and Newton then stalls at steps of ~3e-7 s), sparse
(Eigen, default) or dense linear solver, one thread.

Output (``--out``, a .npz): time ``t`` every ``--dt-out`` (default 1e-5 s)
and the probes

    mid_y_local       transverse deflection of the rod's mid-span node in the
                      chord frame (x axis from rod node 1 to the last node):
                      (r_mid - r_1) rotated by minus the chord angle, y part [m]
    slider_x          global X of the slider [m]
    reaction_x_local  force ON the rod BY the slider, chord frame x [N]
                      (>0: tension)
    reaction_y_local  the same, chord frame y [N]
    crank_angle       crank rotation [rad] (check of the drive)

plus the run's settings and wall times: ``solve_wall_s`` (around
``SolveDynamic`` only) and ``script_wall_s`` (from the top of this script,
imports included, to just before writing the file; the interpreter's own start
is not included, measure the whole process with /usr/bin/time).

The slider reaction is not a joint output in Exudyn (``RevoluteJoint2D`` has
no force output), so it is recovered from the slider's equation of motion:
m_s a = F_rod_on_slider + (0, -lambda), with lambda the Lagrange multiplier
of the slider's y constraint (Exudyn's convention: the constraint adds
-C_q^T lambda to the right-hand side); the force on the rod is minus
F_rod_on_slider.

Run (in the separate venv, see README.md):
    python slider_crank_exudyn.py --elements 8 --step 1e-5 --out out/ancf8_h1e-5.npz
"""

import time

_T_SCRIPT0 = time.perf_counter()

import os  # noqa: E402

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import ast  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import exudyn as exu  # noqa: E402
import numpy as np  # noqa: E402
from exudyn.itemInterface import (  # noqa: E402
    CoordinateConstraint,
    Force,
    MarkerBodyPosition,
    MarkerNodeCoordinate,
    MarkerNodePosition,
    NodePoint2D,
    NodePoint2DSlope1,
    NodePointGround,
    NodeRigidBody2D,
    ObjectANCFCable2D,
    ObjectGround,
    ObjectMassPoint2D,
    ObjectRigidBody2D,
    RevoluteJoint2D,
    SensorNode,
    SensorObject,
)

_T_IMPORTED = time.perf_counter()

# -- the paper's data: read from cases/slider_crank.py, its one source ------------
CASE = Path(__file__).resolve().parents[2] / "cases" / "slider_crank.py"
DATA = (
    "CRANK_LENGTH",  # m
    "CRANK_MASS",  # kg
    "CRANK_INERTIA",  # kg m^2 about its centre of mass
    "SLIDER_MASS",  # kg
    "ROD_LENGTH",  # m
    "ROD_DIAMETER",  # m
    "ROD_MASS",  # kg
    "GRAVITY",  # m/s^2, for the load only
    "YOUNGS_MODULUS",  # Pa, Young's modulus of the rod
)


def case_constants(path: Path = CASE, names=DATA) -> dict:
    """The module-level numeric constants ``names`` of the flexdae case file, read
    without importing it (this venv has no flexdae)."""
    found = {}
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target = node.targets[0]
            if isinstance(target, ast.Name) and target.id in names:
                found[target.id] = float(ast.literal_eval(node.value))
    missing = sorted(set(names) - set(found))
    if missing:
        raise SystemExit(f"{path} defines no {', '.join(missing)}: the scene changed")
    return found


_C = case_constants()
CRANK_LENGTH, CRANK_MASS, CRANK_INERTIA = _C["CRANK_LENGTH"], _C["CRANK_MASS"], _C["CRANK_INERTIA"]
SLIDER_MASS, ROD_LENGTH, ROD_DIAMETER = _C["SLIDER_MASS"], _C["ROD_LENGTH"], _C["ROD_DIAMETER"]
ROD_MASS, GRAVITY, YOUNGS_MODULUS = _C["ROD_MASS"], _C["GRAVITY"], _C["YOUNGS_MODULUS"]
RPM = 2400.0  # the benchmark's speed and span (the case's defaults)
T_END = 0.1  # s, 4 revolutions


def build(mbs, elements: int) -> dict:
    """Add the slider-crank to ``mbs``; return the item numbers the probes need."""
    if elements < 4 or elements % 4:
        raise ValueError(f"elements must be a positive multiple of 4, got {elements}")
    omega = RPM * 2 * math.pi / 60
    lc, lr = CRANK_LENGTH, ROD_LENGTH
    area = math.pi * ROD_DIAMETER**2 / 4
    inertia = math.pi * ROD_DIAMETER**4 / 64
    rho_a = ROD_MASS / lr  # mass per length = density * area

    ground = mbs.AddObject(ObjectGround(referencePosition=[0, 0, 0]))
    m_origin = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ground, localPosition=[0, 0, 0]))
    n_ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0, 0, 0]))
    m_ground_coord = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n_ground, coordinate=0))

    # crank: node at its centre, rotating at omega about the origin
    n_crank = mbs.AddNode(
        NodeRigidBody2D(
            referenceCoordinates=[lc / 2, 0, 0], initialVelocities=[0, omega * lc / 2, omega]
        )
    )
    b_crank = mbs.AddObject(
        ObjectRigidBody2D(mass=CRANK_MASS, inertia=CRANK_INERTIA, nodeNumber=n_crank)
    )
    m_crank_o = mbs.AddMarker(MarkerBodyPosition(bodyNumber=b_crank, localPosition=[-lc / 2, 0, 0]))
    m_crank_a = mbs.AddMarker(MarkerBodyPosition(bodyNumber=b_crank, localPosition=[lc / 2, 0, 0]))
    mbs.AddObject(RevoluteJoint2D(markerNumbers=[m_origin, m_crank_o]))
    m_crank_phi = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n_crank, coordinate=2))
    mbs.AddObject(
        CoordinateConstraint(
            markerNumbers=[m_ground_coord, m_crank_phi], offset=omega, velocityLevel=True
        )
    )

    # rod: straight ANCF cable on the X axis, rigid rotation about the slider end
    le = lr / elements
    slope_rate = -omega * lc / lr
    rod_nodes = []
    for k in range(elements + 1):
        s = k * le
        rod_nodes.append(
            mbs.AddNode(
                NodePoint2DSlope1(
                    referenceCoordinates=[lc + s, 0, 1, 0],
                    initialVelocities=[0, omega * lc * (1 - s / lr), 0, slope_rate],
                )
            )
        )
    for k in range(elements):
        mbs.AddObject(
            ObjectANCFCable2D(
                length=le,
                massPerLength=rho_a,
                bendingStiffness=YOUNGS_MODULUS * inertia,
                axialStiffness=YOUNGS_MODULUS * area,
                nodeNumbers=[rod_nodes[k], rod_nodes[k + 1]],
                useReducedOrderIntegration=0,
            )
        )
    m_rod_first = mbs.AddMarker(MarkerNodePosition(nodeNumber=rod_nodes[0]))
    m_rod_last = mbs.AddMarker(MarkerNodePosition(nodeNumber=rod_nodes[-1]))
    mbs.AddObject(RevoluteJoint2D(markerNumbers=[m_crank_a, m_rod_first]))
    m_load = mbs.AddMarker(MarkerNodePosition(nodeNumber=rod_nodes[elements // 4]))
    mbs.AddLoad(Force(markerNumber=m_load, loadVector=[0, -3 * ROD_MASS * GRAVITY, 0]))

    # slider: point mass on the X axis, pinned to the rod's last node
    n_slider = mbs.AddNode(NodePoint2D(referenceCoordinates=[lc + lr, 0]))
    mbs.AddObject(ObjectMassPoint2D(mass=SLIDER_MASS, nodeNumber=n_slider))
    m_slider = mbs.AddMarker(MarkerNodePosition(nodeNumber=n_slider))
    mbs.AddObject(RevoluteJoint2D(markerNumbers=[m_rod_last, m_slider]))
    m_slider_y = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n_slider, coordinate=1))
    c_slider_y = mbs.AddObject(CoordinateConstraint(markerNumbers=[m_ground_coord, m_slider_y]))

    return {
        "crank": n_crank,
        "rod_first": rod_nodes[0],
        "rod_mid": rod_nodes[elements // 2],
        "rod_last": rod_nodes[-1],
        "slider": n_slider,
        "slider_y_constraint": c_slider_y,
    }


def add_sensors(mbs, items: dict) -> dict:
    """Internally stored sensors of everything the probes are computed from."""
    pos = exu.OutputVariableType.Position

    def node(n, var):
        return mbs.AddSensor(SensorNode(nodeNumber=n, outputVariableType=var, storeInternal=True))

    return {
        "r_first": node(items["rod_first"], pos),
        "r_mid": node(items["rod_mid"], pos),
        "r_last": node(items["rod_last"], pos),
        "slider_pos": node(items["slider"], pos),
        "slider_acc": node(items["slider"], exu.OutputVariableType.Acceleration),
        "crank_coords": node(items["crank"], exu.OutputVariableType.Coordinates),
        "slider_lambda": mbs.AddSensor(
            SensorObject(
                objectNumber=items["slider_y_constraint"],
                outputVariableType=exu.OutputVariableType.Force,
                storeInternal=True,
            )
        ),
    }


def settings(
    step: float,
    dt_out: float,
    rho_inf: float,
    linear_solver: str,
    newton_rtol: float,
    newton_atol: float,
):
    """Fixed-step generalized-alpha settings; sensors stored every ``dt_out``."""
    sim = exu.SimulationSettings()
    ti = sim.timeIntegration
    ti.solverType = exu.DynamicSolverType.GeneralizedAlpha
    ti.endTime = T_END
    ti.numberOfSteps = round(T_END / step)
    ti.adaptiveStep = False  # fixed step: fail rather than reduce the step
    ti.automaticStepSize = False
    ti.generalizedAlpha.spectralRadius = rho_inf
    ti.newton.relativeTolerance = newton_rtol
    ti.newton.absoluteTolerance = newton_atol
    ti.verboseMode = 0
    sim.solution.file.write = False
    sim.solution.sensors.writePeriod = dt_out
    sim.linearSolver.solverType = {
        "dense": exu.LinearSolverType.EXUdense,
        "sparse": exu.LinearSolverType.EigenSparse,
    }[linear_solver]
    sim.parallel.numberOfThreads = 1
    return sim


def probes(mbs, sensors: dict) -> dict:
    """The benchmark's output signals from the stored sensor data."""

    def data(name):
        return np.asarray(mbs.GetSensorStoredData(sensors[name]))

    r1 = data("r_first")
    t = r1[:, 0]
    r1 = r1[:, 1:3]
    rm = data("r_mid")[:, 1:3]
    rn = data("r_last")[:, 1:3]
    chord = rn - r1
    ex = chord / np.linalg.norm(chord, axis=1)[:, None]  # chord frame x axis; y = (-ex_y, ex_x)
    d = rm - r1
    mid_y_local = ex[:, 0] * d[:, 1] - ex[:, 1] * d[:, 0]
    acc = data("slider_acc")[:, 1:3]
    lam = data("slider_lambda")[:, 1]
    f_rod_on_slider = np.column_stack([SLIDER_MASS * acc[:, 0], SLIDER_MASS * acc[:, 1] + lam])
    f_slider_on_rod = -f_rod_on_slider
    return {
        "t": t,
        "mid_y_local": mid_y_local,
        "slider_x": data("slider_pos")[:, 1],
        "reaction_x_local": ex[:, 0] * f_slider_on_rod[:, 0] + ex[:, 1] * f_slider_on_rod[:, 1],
        "reaction_y_local": -ex[:, 1] * f_slider_on_rod[:, 0] + ex[:, 0] * f_slider_on_rod[:, 1],
        "crank_angle": data("crank_coords")[:, 3],
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--elements", type=int, default=4, help="rod elements (multiple of 4)")
    parser.add_argument("--step", type=float, default=1e-5, help="fixed time step [s]")
    parser.add_argument("--out", required=True, help="output .npz file")
    parser.add_argument("--dt-out", type=float, default=1e-5, help="output interval [s]")
    parser.add_argument(
        "--rho-inf", type=float, default=0.9, help="generalized-alpha spectral radius"
    )
    parser.add_argument(
        "--linear-solver",
        choices=("dense", "sparse"),
        default="sparse",
        help="Exudyn linear solver",
    )
    parser.add_argument(
        "--newton-rtol", type=float, default=1e-8, help="Newton relative tolerance (Exudyn default)"
    )
    parser.add_argument(
        "--newton-atol",
        type=float,
        default=1e-6,
        help="Newton absolute tolerance on the residual's L2 norm (Exudyn default 1e-10)",
    )
    args = parser.parse_args(argv)
    ratio = args.dt_out / args.step
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        parser.error(f"--dt-out {args.dt_out} is not a whole number of steps {args.step}")

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    items = build(mbs, args.elements)
    sensors = add_sensors(mbs, items)
    mbs.Assemble()
    sim = settings(
        args.step, args.dt_out, args.rho_inf, args.linear_solver, args.newton_rtol, args.newton_atol
    )

    t0 = time.perf_counter()
    ok = mbs.SolveDynamic(sim)
    solve_wall = time.perf_counter() - t0
    if not ok:
        print("SolveDynamic failed", file=sys.stderr)
        return 1

    out = probes(mbs, sensors)
    n_expected = round(T_END / args.dt_out) + 1
    if len(out["t"]) != n_expected:
        print(f"expected {n_expected} output times, got {len(out['t'])}", file=sys.stderr)
        return 1
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    meta = {
        "elements": args.elements,
        "step": args.step,
        "dt_out": args.dt_out,
        "rho_inf": args.rho_inf,
        "linear_solver": args.linear_solver,
        "newton_rtol": args.newton_rtol,
        "newton_atol": args.newton_atol,
        "solver": "GeneralizedAlpha (index 3)",
        "exudyn_version": exu.config.Version(),
        "solve_wall_s": solve_wall,
        "import_wall_s": _T_IMPORTED - _T_SCRIPT0,
        "script_wall_s": time.perf_counter() - _T_SCRIPT0,  # all but writing the file
    }
    np.savez(args.out, **out, **meta)
    omega = RPM * 2 * math.pi / 60
    print(
        f"elements {args.elements} step {args.step:g}: solve {solve_wall:.3f} s, "
        f"script {meta['script_wall_s']:.3f} s (imports {meta['import_wall_s']:.3f} s); "
        f"max|mid_y_local| {np.abs(out['mid_y_local']).max():.6e} m; "
        f"crank angle error {abs(out['crank_angle'][-1] - omega * T_END):.2e} rad; "
        f"-> {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
