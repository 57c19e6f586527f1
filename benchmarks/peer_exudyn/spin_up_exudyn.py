"""Peer-code side of the spin-up benchmark: Kane's spin-up beam in Exudyn (ANCF cable).

flexdae's definition of the scene is ``cases/spin_up_beam.py`` (authoritative;
its data are read from that file without importing it): a uniform cantilever
of length L clamped at the origin to a hub whose angle follows the spin-up law

    theta(t) = (Os/Ts) (t^2/2 + (Ts/(2 pi))^2 (cos(2 pi t/Ts) - 1))   t < Ts,
    theta(t) = Os (t - Ts/2)                                           after,

in a horizontal plane. Here the beam is ``elements`` ANCF cable elements
(``ObjectANCFCable2D``, geometrically exact); the clamp holds node 1 at the
origin and its slope vector at (cos theta, sin theta) (four coordinate
constraints, the two on the slope with offset user functions): this also holds
the root's axial strain at zero, a stiffer clamp than flexdae's by the root's
centrifugal strain (~2e-6 at Os = 10), far below what the comparison resolves.

Time integration: generalized-alpha, fixed step ``--step``, spectral radius
``--rho-inf`` (0.9), Newton as in slider_crank_exudyn.py.

Output (``--out``, .npz): ``t`` every ``--dt-out`` (0.01 s) and
``tip_transverse``, the tip's displacement across the hub frame's x axis [m]
(what flexdae's probe of that name is), ``tip_axial``, and the wall times
``solve_wall_s`` and ``script_wall_s``, as slider_crank_exudyn.py.

    python spin_up_exudyn.py --spin-rate 10 --elements 10 --step 1e-3 --out out/spin10.npz
"""

import time

_T_SCRIPT0 = time.perf_counter()

import os  # noqa: E402

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import exudyn as exu  # noqa: E402
import numpy as np  # noqa: E402
from exudyn.itemInterface import (  # noqa: E402
    CoordinateConstraint,
    MarkerNodeCoordinate,
    NodePoint2DSlope1,
    NodePointGround,
    ObjectANCFCable2D,
    SensorNode,
)
from slider_crank_exudyn import case_constants  # noqa: E402

_T_IMPORTED = time.perf_counter()

CASE = Path(__file__).resolve().parents[2] / "cases" / "spin_up_beam.py"
_C = case_constants(CASE, ("LENGTH", "AREA", "SECOND_MOMENT", "DENSITY", "YOUNGS_MODULUS"))
LENGTH, AREA, SECOND_MOMENT = _C["LENGTH"], _C["AREA"], _C["SECOND_MOMENT"]
DENSITY, YOUNGS_MODULUS = _C["DENSITY"], _C["YOUNGS_MODULUS"]
SPIN_UP_TIME = 15.0  # s, the case's default Ts
T_END = 20.0  # s, the case's default end time


def hub_angle(t: float, spin_rate: float) -> float:
    ts = SPIN_UP_TIME
    if t < ts:
        return (
            spin_rate
            / ts
            * (t**2 / 2 + (ts / (2 * math.pi)) ** 2 * (math.cos(2 * math.pi * t / ts) - 1))
        )
    return spin_rate * (t - ts / 2)


def build(mbs, elements: int, spin_rate: float) -> dict:
    n_ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0, 0, 0]))
    m_ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n_ground, coordinate=0))
    le = LENGTH / elements
    nodes = [
        mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[k * le, 0, 1, 0]))
        for k in range(elements + 1)
    ]
    for k in range(elements):
        mbs.AddObject(
            ObjectANCFCable2D(
                length=le,
                massPerLength=DENSITY * AREA,
                bendingStiffness=YOUNGS_MODULUS * SECOND_MOMENT,
                axialStiffness=YOUNGS_MODULUS * AREA,
                nodeNumbers=[nodes[k], nodes[k + 1]],
                useReducedOrderIntegration=0,
            )
        )

    def slope_x(mbs, t, item, offset):
        return math.cos(hub_angle(t, spin_rate)) - 1.0  # coordinates are displacements

    def slope_y(mbs, t, item, offset):
        return math.sin(hub_angle(t, spin_rate))

    for coordinate, fn in ((0, None), (1, None), (2, slope_x), (3, slope_y)):
        m = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=coordinate))
        kwargs = {} if fn is None else {"offsetUserFunction": fn}
        mbs.AddObject(CoordinateConstraint(markerNumbers=[m_ground, m], **kwargs))
    return {"tip": nodes[-1]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--spin-rate", type=float, default=10.0, help="Os [rad/s]")
    parser.add_argument("--elements", type=int, default=10)
    parser.add_argument("--step", type=float, default=1e-3, help="fixed time step [s]")
    parser.add_argument("--dt-out", type=float, default=0.01, help="output interval [s]")
    parser.add_argument("--rho-inf", type=float, default=0.9)
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    items = build(mbs, args.elements, args.spin_rate)
    sensor = mbs.AddSensor(
        SensorNode(
            nodeNumber=items["tip"],
            outputVariableType=exu.OutputVariableType.Position,
            storeInternal=True,
        )
    )
    mbs.Assemble()
    sim = exu.SimulationSettings()
    ti = sim.timeIntegration
    ti.solverType = exu.DynamicSolverType.GeneralizedAlpha
    ti.endTime = T_END
    ti.numberOfSteps = round(T_END / args.step)
    ti.adaptiveStep = False
    ti.automaticStepSize = False
    ti.generalizedAlpha.spectralRadius = args.rho_inf
    ti.newton.relativeTolerance = 1e-8
    ti.newton.absoluteTolerance = 1e-6
    ti.verboseMode = 0
    sim.solution.file.write = False
    sim.solution.sensors.writePeriod = args.dt_out
    sim.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    sim.parallel.numberOfThreads = 1
    t0 = time.perf_counter()
    ok = mbs.SolveDynamic(sim)
    solve_wall = time.perf_counter() - t0
    if not ok:
        print("SolveDynamic failed", file=sys.stderr)
        return 1
    d = np.asarray(mbs.GetSensorStoredData(sensor))
    t, r = d[:, 0], d[:, 1:3]
    th = np.array([hub_angle(tk, args.spin_rate) for tk in t])
    c, s = np.cos(th), np.sin(th)
    out = {
        "t": t,
        "tip_axial": c * r[:, 0] + s * r[:, 1] - LENGTH,
        "tip_transverse": -s * r[:, 0] + c * r[:, 1],
        "solve_wall_s": solve_wall,
        "script_wall_s": time.perf_counter() - _T_SCRIPT0,
        "import_wall_s": _T_IMPORTED - _T_SCRIPT0,
        "elements": args.elements,
        "step": args.step,
        "spin_rate": args.spin_rate,
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    np.savez(args.out, **out)
    print(
        f"spin-up Os {args.spin_rate:g}, elements {args.elements}, step {args.step:g}: solve "
        f"{solve_wall:.3f} s; min tip_transverse {out['tip_transverse'].min():.5f} m -> {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
