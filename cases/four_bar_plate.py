"""A four-bar linkage whose coupler is an elastic steel plate with holes (issue 13).

A body only a mesh describes: the coupler is a rounded triangular steel plate
(cases/meshes/make_coupler_plate.py) with pin holes at A and B, three
lightening holes and a coupler point P at its third corner, in plane stress
(E 2e11 Pa, nu 0.3, rho 7850 kg/m^3, thickness 5 mm), floating-frame
coordinates. Crank O2-A and rocker O4-B are rigid steel bars.

Geometry [m]: ground pivots O2 = (0, 0), O4 = (d, 0); crank a = 0.1, coupler
b = |AB| = 0.35 (from the mesh), rocker c = 0.3, ground d = 0.35. Grashof:
shortest + longest = 0.1 + 0.35 = 0.45 < 0.65 = the other two, and the
shortest link is the crank, so it is a crank-rocker: the crank turns fully,
the rocker swings (``grashof``). The crank is driven at constant speed
(default 3000 rpm, 50 Hz) from ``crank_angle0`` (default 0: crank along +X);
the linkage starts in its open assembly (B above the line A-O4).

Coupler frame: the plate is meshed with A at the origin and B on the x axis,
and every mode set is built with the reference conditions A.x, A.y, B.y held
(flexdae.modes.sets): the frame's origin follows pin A and its x axis the
line AB, so the deflection of P in this frame is the plate's elastic
deformation relative to the pins, and the pins' DOFs A.x, A.y, B.y are zero
by construction.

Pins: one coupling per pin hole, on the hole's boundary nodes, with its
point at the hole centre. RBE3 by default (``pin_coupling``): an interpolation
element adds no stiffness, so the rim deforms as the plate does under the
pin's load (spread over the rim) and the plate's frequencies are the holed
plate's; RBE2 would make each rim a rigid ring (a press-fit pin), raising
them (measured +1.4 % on the first frequency of the coarse mesh: 1750 against 1726 Hz).

Coordinate sets (``coords``):

- ``"Nodal"``: every DOF of the mesh (coarse mesh: 1417 coordinates; the
  ``"nodal"`` mesh, 364 nodes: 727). The body layer is dense (m x m), so
  Nodal is slow here: measured 294 s for 1 ms of motion on the coarse mesh
  (rtol 1e-5, BDF order 2), 42 s per ms on the ``"nodal"`` mesh, before the
  structure's Nodal DOFs were put in banded order (``flexdae.modes.sets``);
  after it, 3.6 ms per step on the ``"nodal"`` mesh (half-bandwidth 193; 2934
  steps and 10.6 s for the first 0.2 ms); use short
  ``t_end`` with it (and ``max_order=2``: its stiffest modes otherwise set
  the step);
- ``"kN"``: k normal modes (free B.x, pinned-pinned as the reference holds);
- ``"kN1C(B.x)"``, ``"kN1A(B.x)"``: k normal modes plus the residual
  constraint (attachment) mode of B.x, the only pin DOF left free by the
  reference conditions: a pin force deforms the plate only through its
  component along AB at B (the other components load held DOFs); any set
  string of ``flexdae.mode_set`` works;
- ``"CBk"``: Craig-Bampton, k fixed-interface normal modes (the reference DOFs
  and the interface held) plus one constraint mode per interface DOF,
  interface ``cb_interface`` (default ``"B.x"``: the pins' translations less
  the reference; ``"B.x,A.r,B.r"`` adds the pins' rotations).

Frequencies (coarse mesh, consistent mass, A.x, A.y, B.y held): 1726, 2502,
3745, 5069 Hz; the fine mesh's are within 0.2 %. The first is 35 times the
crank frequency at 3000 rpm: the plate's response is mainly quasi-static
(deflection of P ~ 0.1 mm) with the ringing the start and the crank's
harmonics excite.

Run: ``flexdae run cases/four_bar_plate.py --set coords=CB4 --out out/ --export vtu``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

import flexdae as fd
from flexdae.scene import Parameter

HERE = Path(__file__).resolve().parent
MESHES = {
    "nodal": HERE / "meshes" / "coupler_plate_nodal.msh",
    "coarse": HERE / "meshes" / "coupler_plate_coarse.msh",
    "fine": HERE / "meshes" / "coupler_plate_fine.msh",
}

# -- data ----------------------------------------------------------------------
E_STEEL = 2.0e11  # Pa
NU_STEEL = 0.3
RHO_STEEL = 7850.0  # kg/m^3
THICKNESS = 5e-3  # m, the plate
CRANK_LENGTH = 0.1  # m, a
ROCKER_LENGTH = 0.3  # m, c
GROUND_LENGTH = 0.35  # m, d
BAR_SECTION = (0.02, 0.01)  # m, width x thickness of the rigid steel bars
COUPLER_POINT = (0.2, 0.15)  # m, P in the coupler frame (the mesh's node set P)
REFERENCE = ("A.x", "A.y", "B.y")  # the coupler frame: origin at A, x axis along AB


def bar(length: float) -> tuple[float, float]:
    """Mass [kg] and inertia about the centre [kg m^2] of a steel bar of BAR_SECTION."""
    m = RHO_STEEL * BAR_SECTION[0] * BAR_SECTION[1] * length
    return m, m * (length**2 + BAR_SECTION[0] ** 2) / 12


PARAMETERS = {
    "rpm": Parameter(3000.0, "rpm", "crank speed"),
    "coords": Parameter(
        "CB4", "-", "coupler coordinates: Nodal, 2N, 4N, 2N1C(B.x), 2N1A(B.x), CB2, CB4, ..."
    ),
    "cb_interface": Parameter(
        "B.x", "-", "Craig-Bampton interface DOFs, comma-separated (CBk sets)"
    ),
    "mesh": Parameter("coarse", "-", "coupler mesh: coarse, fine, or a mesh file path"),
    "mass": Parameter("consistent", "-", "plate mass matrix: consistent or lumped (HRZ)"),
    "pin_coupling": Parameter("rbe3", "-", "pin-hole couplings: rbe3 or rbe2"),
    "youngs_modulus": Parameter(E_STEEL, "Pa", "Young's modulus of the plate"),
    "crank_length": Parameter(CRANK_LENGTH, "m", "a, crank O2-A"),
    "rocker_length": Parameter(ROCKER_LENGTH, "m", "c, rocker O4-B"),
    "ground_length": Parameter(GROUND_LENGTH, "m", "d, O2-O4"),
    "crank_angle0": Parameter(0.0, "rad", "initial crank angle (0: crank along +X)"),
    "t_end": Parameter(0.02, "s", "end time (0.02 s = one revolution at 3000 rpm)"),
    "dt_out": Parameter(5e-5, "s", "output interval"),
    "formulation": Parameter("ggl", "-", "DAE form: ggl (stabilized index 2) or index3"),
    "rtol": Parameter(1e-6, "-", "relative tolerance"),
    "max_order": Parameter(5, "-", "highest BDF order of IDA, 1..5"),
    "elastic_atol": Parameter(
        "deflection", "-", "elastic atol scale: length or deflection (the plate's own)"
    ),
    "initial": Parameter("quasi-static", "-", "initial elastic state: undeformed or quasi-static"),
}

# Drawing of the rigid parts (body-frame polylines [m]; the frames are at the centres).
GEOMETRY = {
    "crank": [(-CRANK_LENGTH / 2, 0.0), (CRANK_LENGTH / 2, 0.0)],
    "rocker": [(-ROCKER_LENGTH / 2, 0.0), (ROCKER_LENGTH / 2, 0.0)],
    "ground": [[(0.0, 0.0)], [(GROUND_LENGTH, 0.0)]],
}

PROBES = (
    "P_x_local",
    "P_y_local",
    "A_x_local",
    "A_y_local",
    "B_x_local",
    "B_y_local",
    "crank_torque",
    "P_X",
    "P_Y",
    "coupler_angle",
    "rocker_angle",
)


def grashof(a: float, b: float, c: float, d: float) -> str:
    """Grashof class of a four-bar with crank a, coupler b, rocker c and ground d.

    Returns ``"crank-rocker"`` (s + l < p + q and the crank is the shortest
    link), ``"double-crank"`` (... the ground is the shortest), ``"double-rocker"``
    (... the coupler is), ``"rocker-crank"`` (... the rocker is), ``"change-point"``
    (s + l = p + q) or ``"non-Grashof"`` (s + l > p + q: no link turns fully).
    """
    links = sorted([a, b, c, d])
    s_l, p_q = links[0] + links[3], links[1] + links[2]
    if abs(s_l - p_q) <= 1e-12 * p_q:
        return "change-point"
    if s_l > p_q:
        return "non-Grashof"
    s = links[0]
    return {a: "crank-rocker", d: "double-crank", b: "double-rocker"}.get(s, "rocker-crank")


def position(theta2, a: float, b: float, c: float, d: float):
    """Closed-form position analysis of the open four-bar (loop closure).

    Returns the coupler angle theta3 (direction A -> B) and the rocker angle
    theta4 (direction O4 -> B) [rad] for crank angle(s) theta2 [rad], with B on
    the side of the line A-O4 that the positive rotation from A-O4 reaches.
    """
    th = np.asarray(theta2, dtype=float)
    A = a * np.stack([np.cos(th), np.sin(th)])
    e = np.array([d, 0.0]).reshape(2, *([1] * th.ndim)) - A  # A -> O4
    dist = np.hypot(*e)
    alpha = np.arccos(np.clip((b**2 + dist**2 - c**2) / (2 * b * dist), -1, 1))
    th3 = np.arctan2(e[1], e[0]) + alpha
    B = A + b * np.stack([np.cos(th3), np.sin(th3)])
    th4 = np.arctan2(B[1], B[0] - d)
    return th3, th4


def _plate(p: dict):
    """The coupler's structure (CoupledModel), its |AB| and the mesh node of P."""
    path = MESHES.get(p["mesh"], p["mesh"])
    mesh = fd.read_mesh(path)
    for name in ("A", "B", "P"):
        if name not in mesh.node_sets:
            raise fd.MeshError(
                f"four_bar_plate: mesh {str(path)!r} has no node set {name!r} (node sets: "
                f"{sorted(mesh.node_sets)}); cases/meshes/make_coupler_plate.py writes the "
                "pin-hole boundaries A, B and the coupler point P as gmsh physical groups"
            )
    centre = {}
    for name in ("A", "B"):
        X = mesh.points[mesh.node_sets[name]]
        c = X.mean(axis=0)
        r = np.hypot(*(X - c).T)
        if np.ptp(r) > 1e-6 * r.mean():
            raise fd.MeshError(
                f"four_bar_plate: node set {name!r} of {str(path)!r} is not a circle "
                f"(radii {r.min():.4g}..{r.max():.4g} m about its centroid)"
            )
        centre[name] = c
    tol = 1e-9 * mesh.size_scale
    if np.abs(centre["A"]).max() > tol or abs(centre["B"][1]) > tol or centre["B"][0] <= 0:
        raise fd.MeshError(
            f"four_bar_plate: mesh {str(path)!r} has pin A at {centre['A']} and B at "
            f"{centre['B']}; the coupler frame needs A at the origin and B on the +x axis"
        )
    material = fd.Material(p["youngs_modulus"], RHO_STEEL, poissons_ratio=NU_STEEL)
    fe = fd.PlaneElastic(mesh, material, THICKNESS, mass=p["mass"])
    couplings = [
        fd.Coupling(name, name, kind=p["pin_coupling"], point=np.round(centre[name], 12))
        for name in ("A", "B")
    ]
    (k,) = mesh.node_sets["P"]
    if np.hypot(*(mesh.points[k] - COUPLER_POINT)) > tol:
        raise fd.MeshError(
            f"four_bar_plate: node set 'P' of {str(path)!r} is at {mesh.points[k]}, not at "
            f"the coupler point {COUPLER_POINT} the probes read"
        )
    return fd.CoupledModel(fe, couplings), float(centre["B"][0]), int(k) + 1


def coupler_modes(p: dict):
    """The coupler's ModeSet for ``p["coords"]`` (module docstring), |AB|, P's node."""
    structure, b, p_node = _plate(p)
    coords = str(p["coords"]).strip()
    cb = re.fullmatch(r"CB(\d+)", coords, flags=re.IGNORECASE)
    if cb:
        interface = [s.strip() for s in str(p["cb_interface"]).split(",") if s.strip()]
        modes = fd.craig_bampton(
            structure, interface=interface, n_normal=int(cb.group(1)), reference=list(REFERENCE)
        )
    else:
        modes = fd.mode_set(structure, coords, reference=list(REFERENCE))
    return modes, b, p_node


def build(**params) -> fd.Model:
    """The four-bar model for the given parameters (defaults: PARAMETERS)."""
    p = fd.scene.resolve(PARAMETERS, params, "four_bar_plate")
    _check_run_parameters(p)
    modes, b, _ = coupler_modes(p)
    a, c, d = p["crank_length"], p["rocker_length"], p["ground_length"]
    kind = grashof(a, b, c, d)
    if kind != "crank-rocker":
        raise fd.InputError(
            f"four_bar_plate: crank {a} m, coupler {b:g} m, rocker {c} m, ground {d} m is a "
            f"{kind} linkage, not a crank-rocker: the crank must be the shortest link and "
            "shortest + longest < the sum of the other two (Grashof)"
        )
    th2 = p["crank_angle0"]
    th3, th4 = (float(x) for x in position(th2, a, b, c, d))
    A = a * np.array([np.cos(th2), np.sin(th2)])
    O4 = np.array([d, 0.0])
    u2, u4 = (np.array([np.cos(t), np.sin(t)]) for t in (th2, th4))
    m2, J2 = bar(a)
    m4, J4 = bar(c)
    omega = p["rpm"] * 2 * np.pi / 60
    model = fd.Model("four_bar_plate")
    model.add(
        fd.RigidBody(
            "crank",
            m2,
            J2,
            points={"O": (-a / 2, 0.0), "A": (a / 2, 0.0)},
            position=a / 2 * u2,
            angle=th2,
        ),  # fmt: skip
        fd.FlexibleBody("coupler", modes, position=A, angle=th3),
        fd.RigidBody(
            "rocker",
            m4,
            J4,
            points={"O": (-c / 2, 0.0), "B": (c / 2, 0.0)},
            position=O4 + c / 2 * u4,
            angle=th4,
        ),  # fmt: skip
        fd.Revolute("O2", ("crank", "O"), ground=(0.0, 0.0)),
        fd.Revolute("A", ("crank", "A"), ("coupler", "A")),
        fd.Revolute("B", ("coupler", "B"), ("rocker", "B")),
        fd.Revolute("O4", ("rocker", "O"), ground=(d, 0.0)),
        fd.Driver("drive", "crank", fd.Motion.constant_speed(omega, th2)),
    )
    return model


def _check_run_parameters(p: dict) -> None:
    """Reject non-physical values by name before anything is built or integrated."""
    part = "four_bar_plate"
    for name in (
        "t_end", "dt_out", "rtol", "rpm", "youngs_modulus",
        "crank_length", "rocker_length", "ground_length",
    ):  # fmt: skip
        fd.errors.check_positive(part, name, p[name])
    if p["dt_out"] > p["t_end"]:
        raise fd.InputError(f"{part}: dt_out = {p['dt_out']} is longer than t_end = {p['t_end']}")
    if p["t_end"] / p["dt_out"] > 1e7:
        raise fd.InputError(
            f"{part}: t_end / dt_out = {p['t_end'] / p['dt_out']:.3g} output times is more "
            "than 1e7; raise dt_out"
        )
    if p["mesh"] not in MESHES and not Path(str(p["mesh"])).is_file():
        raise fd.InputError(
            f"{part}: mesh = {p['mesh']!r} is neither one of {sorted(MESHES)} nor a mesh file"
        )
    fd.errors.check_choice(part, "formulation", p["formulation"], ("ggl", "index3"))
    fd.errors.check_choice(part, "initial", p["initial"], ("undeformed", "quasi-static"))
    fd.errors.check_choice(part, "elastic_atol", p["elastic_atol"], ("length", "deflection"))
    fd.errors.check_choice(part, "mass", p["mass"], ("lumped", "consistent"))
    fd.errors.check_choice(part, "pin_coupling", p["pin_coupling"], ("rbe3", "rbe2"))


def probes(results: fd.Results) -> dict:
    """Outputs over time.

    P_x_local, P_y_local  elastic displacement of the coupler point P in the
                          coupler frame (origin A, x along AB) [m]
    A_x_local, A_y_local  force ON the coupler BY the crank at pin A, coupler frame [N]
    B_x_local, B_y_local  force ON the coupler BY the rocker at pin B, coupler frame [N]
    crank_torque          torque of the driver on the crank about +Z [N m]
    P_X, P_Y              global path of P [m]
    coupler_angle         angle of the coupler frame (A -> B) [rad]
    rocker_angle          angle of O4 -> B [rad]
    """
    body = results.bodies["coupler"]
    k = _p_index(body)
    defl = results.deformation("coupler")[:, k]
    pos = results.node_positions("coupler")[:, k]
    ra = results.reaction("A", on="coupler", frame="body")
    rb = results.reaction("B", on="coupler", frame="body")
    return {
        "P_x_local": defl[:, 0],
        "P_y_local": defl[:, 1],
        "A_x_local": ra[:, 0],
        "A_y_local": ra[:, 1],
        "B_x_local": rb[:, 0],
        "B_y_local": rb[:, 1],
        "crank_torque": results.reaction_moment("drive", on="crank"),
        "P_X": pos[:, 0],
        "P_Y": pos[:, 1],
        "coupler_angle": results.coordinates("coupler")["theta"],
        "rocker_angle": results.coordinates("rocker")["theta"],
    }


def _p_index(body) -> int:
    """Index of the node at P = the plate's third corner among the body's nodes."""
    d = np.hypot(body.x0 - COUPLER_POINT[0], body.y0 - COUPLER_POINT[1])
    k = int(np.argmin(d))
    if d[k] > 1e-9:
        raise fd.ModelError(f"four_bar_plate: the coupler has no node at P = {COUPLER_POINT}")
    return k


def run(progress=None, simulate_options=None, **params) -> fd.Results:
    """Build and simulate with the solver parameters taken from ``params``.

    ``simulate_options``: further options of ``fd.simulate`` (``save``, ``on_flush``,
    ``initial`` to resume a run; ``flexdae run --out`` gives them), over the
    parameters'."""
    p = fd.scene.resolve(PARAMETERS, params, "four_bar_plate")
    options = fd.scene.solver_options(p, simulate_options)
    return fd.simulate(build(**p), p["t_end"], progress=progress, **options)


if __name__ == "__main__":
    res = run()
    print(res.summary())
    for name, val in probes(res).items():
        print(f"{name:14s} peak {np.abs(val).max():.4g}")
