"""The paper's slider-crank with an elastic connecting rod (Shin & Yoo).

Crank (rigid) pinned to the ground at the origin and driven at constant
speed; connecting rod (elastic, 4 equal Euler-Bernoulli elements, nodes 1..5,
node 1 at the crank, node 5 at the slider) in floating-frame coordinates;
slider (rigid) on the global X axis. A load of three times the rod's weight
acts at node 2 in -Y. Gravity on the bodies is not part of the scene.

Initial configuration: crank angle ``crank_angle0`` (default 0: crank along
+X, all three bodies on the X axis, the rod undeformed), the paper's Fig. 2
not being in the text.

Refined meshes (``elements`` a multiple of 4) keep the scene: the load acts
at the node at L/4 (node 2 of the paper's mesh) and the probe is the node at
L/2. DOF names in ``attach_dof``/``constraint_dof`` use the mesh's own node
numbers.

Default DOF of the attachment and constraint modes: ``"load"``, the
transverse DOF of the loaded node (``2y`` on the paper's mesh). With the rod's simply
supported reference conditions and a single static mode, the attachment mode
of a DOF (unit force, interior unloaded) and its constraint mode (unit
displacement, interior unloaded) are the same shape scaled, so 1A and 1C span
the same space for any DOF and F1 holds exactly whatever DOF is chosen. The
choice matters for F3: the static shape under the load point differs from
the first bending mode (it has a kink at node 2), so 1C alone misses the
inertial (first-mode-like) response that 1N1C carries; ``3y`` (mid-span)
would be closer to the first mode and blur F3. ``2y`` is also the classical
choice of attachment modes at load points (Craig 1981, sec. 19.3).

Beside it: ``slider_crank_mesh.py`` (the rod from a mesh file, ``--set
rod_mesh=PATH``), ``slider_crank_sweeps.py`` (the work-precision grid and the
stress sweeps) and ``slider_crank_study.py`` (the paper's study).

Run: ``flexdae run slider-crank --set coords=Nodal --out out/`` (or the file,
``flexdae run cases/slider_crank.py ...``).
"""

from __future__ import annotations

import numpy as np

import flexdae as fd
from flexdae.scene import Parameter

# -- the paper's data ---------------------------------------------------------
CRANK_LENGTH = 1.524e-1  # m
CRANK_MASS = 3.781e-2  # kg
CRANK_INERTIA = 7.328e-5  # kg m^2 about its centre of mass
SLIDER_MASS = 3.781e-2  # kg
ROD_LENGTH = 3.048e-1  # m
ROD_DIAMETER = 6.350e-3  # m
ROD_MASS = 7.562e-2  # kg
YOUNGS_MODULUS = 2.0e11  # Pa, steel (the paper's rod)
GRAVITY = 9.81  # m/s^2, for the load only
SLIDER_INERTIA = 1e-6  # kg m^2; the slider does not rotate (locked), any value works

PARAMETERS = {
    "rpm": Parameter(2400.0, "rpm", "crank speed"),
    "coords": Parameter(
        "1N1C",
        "-",
        "coordinate set of the rod: 1A, 1C, 1N, 1N1A, 1N1C, Nodal, 2N, ..., or CB (every "
        "fixed-interface mode with the slider pin's axial DOF as interface: the span of Nodal)",
    ),
    "elements": Parameter(4, "-", "number of rod elements"),
    "mass": Parameter("lumped", "-", "rod mass matrix: lumped (paper) or consistent"),
    "attach_dof": Parameter(
        "load", "-", "DOF of the attachment modes ('load': y of the loaded node)"
    ),
    "constraint_dof": Parameter("load", "-", "DOF of the constraint modes ('load': as attach_dof)"),
    "youngs_modulus": Parameter(YOUNGS_MODULUS, "Pa", "Young's modulus of the rod"),
    "crank_angle0": Parameter(0.0, "rad", "initial crank angle (0: crank along +X)"),
    "crank_length": Parameter(
        CRANK_LENGTH, "m", "crank length (= rod length: the mechanism passes a singular position)"
    ),
    "t_end": Parameter(0.1, "s", "end time (0.1 s = 4 revolutions at 2400 rpm)"),
    "dt_out": Parameter(1e-5, "s", "output interval"),
    "formulation": Parameter("ggl", "-", "DAE form: ggl (stabilized index 2) or index3"),
    "rtol": Parameter(1e-6, "-", "relative tolerance (atol scaled from it per variable type)"),
    "max_order": Parameter(
        5, "-", "highest BDF order of IDA, 1..5 (2: A-stable, for nodal rods at loose rtol)"
    ),
    "elastic_atol": Parameter(
        "length", "-", "elastic atol scale: length (every body) or deflection (each body's own)"
    ),
    "initial": Parameter("undeformed", "-", "initial elastic state: undeformed or quasi-static"),
    "quasi_static_hz": Parameter(
        0.0, "Hz", "rod modes above this frequency follow their static equation (0: none; CB)"
    ),
    "beam_theory": Parameter(
        "linear", "-", "elastic energy of the rod: linear (the paper), von-karman or exact"
    ),
    "geometric_stiffening": Parameter(
        False, "-", "synonym of beam_theory=von-karman (true), kept for older scripts"
    ),
    "rod_mesh": Parameter(
        "", "-", "2D mesh file of the rod's side view (x 0..L, y across, centred): a plane body"
    ),
    "rod_thickness": Parameter(
        0.0, "m", "mesh rod thickness (0: the circular rod's area / the mesh's height)"
    ),
    "rod_poisson": Parameter(0.3, "-", "Poisson's ratio of the mesh rod"),
}

# Drawing of the rigid parts for export and animation (body-frame polylines [m]).
GEOMETRY = {
    "crank": [(-CRANK_LENGTH / 2, 0.0), (CRANK_LENGTH / 2, 0.0)],
    "slider": [(-0.02, -0.01), (0.02, -0.01), (0.02, 0.01), (-0.02, 0.01), (-0.02, -0.01)],
    "ground": [[(0.0, 0.0)], [(0.10, -0.012), (0.50, -0.012)]],
}

PROBES = ("mid_y_local", "reaction_x_local", "reaction_y_local", "slider_x", "crank_torque")

# scenes whose equations ``flexdae compile`` prepares: between them every part this
# case can have (linear, von Karman, exact, exact with the lumped rotations massless)
COMPILE = (
    {},
    {"beam_theory": "von-karman", "coords": "Nodal"},
    {"beam_theory": "exact", "coords": "Nodal", "mass": "consistent"},
    {"beam_theory": "exact", "coords": "Nodal"},
)


def build(**params) -> fd.Model:
    """The slider-crank model for the given parameters (defaults: PARAMETERS)."""
    p = fd.scene.resolve(PARAMETERS, params, "slider_crank")
    _check_run_parameters(p)
    omega = p["rpm"] * 2 * np.pi / 60
    if p["rod_mesh"]:  # the rod as a plane body from a mesh file (a variant)
        from flexdae.cases.slider_crank_mesh import mesh_rod

        modes, A, B, load = mesh_rod(p)
        return _assemble(p, omega, modes, beam_theory(p, "slider_crank"), A, B, load)
    sec = fd.Section.circle(ROD_DIAMETER)
    rho = ROD_MASS / (ROD_LENGTH * sec.area)
    beam = fd.Beam(
        ROD_LENGTH, p["elements"], sec, fd.Material(p["youngs_modulus"], rho), mass=p["mass"]
    )
    n = beam.n_nodes
    if p["elements"] % 4:
        raise fd.InputError(
            f"slider_crank: elements must be a multiple of 4 (the load acts at the node "
            f"at L/4, the probe at L/2), got {p['elements']}"
        )
    load_node = p["elements"] // 4 + 1  # x = L/4: node 2 of the paper's 4-element mesh
    dof = {"load": f"{load_node}y"}
    theory = beam_theory(p, "slider_crank")
    if p["coords"] == "CB":  # the pins: node 1 held by the frame, node n's y too
        modes = fd.craig_bampton(beam, [f"{n}x"])
    else:
        modes = fd.mode_set(
            beam,
            p["coords"],
            attach_dofs=[dof.get(p["attach_dof"], p["attach_dof"])],
            constraint_dofs=[dof.get(p["constraint_dof"], p["constraint_dof"])],
            rotations="coordinates" if theory == "exact" else "condensed",
        )
    return _assemble(p, omega, modes, theory, 1, n, load_node)


def _assemble(p: dict, omega: float, modes, theory: str, A, B, load) -> fd.Model:
    """The crank, the rod of ``modes`` pinned at its points ``A`` and ``B``, the slider,
    the drive and the load at the rod's point ``load``."""
    # initial geometry: crank at crank_angle0, rod tip on the X axis
    a0, Lc = p["crank_angle0"], p["crank_length"]
    crank_tip = Lc * np.array([np.cos(a0), np.sin(a0)])
    if abs(crank_tip[1]) > ROD_LENGTH:
        raise fd.InputError(
            f"slider_crank: crank_angle0 = {a0} puts the crank tip farther from the axis "
            "than the rod length"
        )
    slider_x = crank_tip[0] + np.sqrt(ROD_LENGTH**2 - crank_tip[1] ** 2)
    rod_angle = np.arctan2(-crank_tip[1], slider_x - crank_tip[0])
    model = fd.Model("slider_crank")
    model.add(
        fd.RigidBody(
            "crank",
            CRANK_MASS,
            CRANK_INERTIA,
            points={"O": (-Lc / 2, 0.0), "A": (Lc / 2, 0.0)},
            position=crank_tip / 2,
            angle=a0,
        ),
        fd.FlexibleBody(
            "rod",
            modes,
            beam_theory=theory,
            quasi_static_above=p["quasi_static_hz"] or None,
            position=crank_tip,
            angle=rod_angle,
        ),
        fd.RigidBody("slider", SLIDER_MASS, SLIDER_INERTIA, position=(slider_x, 0.0)),
        fd.Revolute("O", ("crank", "O"), ground=(0.0, 0.0)),
        fd.Revolute("A", ("crank", "A"), ("rod", A)),
        fd.Revolute("B", ("rod", B), ("slider", "cm")),
        fd.Prismatic("slide", ("slider", "cm"), direction=(1.0, 0.0)),
        fd.Driver("drive", "crank", fd.Motion.constant_speed(omega, a0)),
        fd.PointForce("load", ("rod", load), (0.0, -3 * ROD_MASS * GRAVITY)),
    )
    return model


def beam_theory(p: dict, part: str) -> str:
    """The rod's beam theory from ``beam_theory`` and its synonym ``geometric_stiffening``."""
    theory = fd.errors.check_choice(part, "beam_theory", p["beam_theory"], fd.BEAM_THEORIES)
    if p["geometric_stiffening"] and theory == "linear":
        return "von-karman"
    if p["geometric_stiffening"] and theory != "von-karman":
        raise fd.InputError(
            f"{part}: geometric_stiffening=true means beam_theory=von-karman, but "
            f"beam_theory={theory} was set; set one of them"
        )
    return theory


def _check_run_parameters(p: dict) -> None:
    """Reject non-physical values by name before anything is built or integrated."""
    part = "slider_crank"
    for name in ("t_end", "dt_out", "rtol", "crank_length"):
        fd.errors.check_positive(part, name, p[name])
    if p["dt_out"] > p["t_end"]:
        raise fd.InputError(f"{part}: dt_out = {p['dt_out']} is longer than t_end = {p['t_end']}")
    if p["t_end"] / p["dt_out"] > 1e7:
        raise fd.InputError(
            f"{part}: t_end / dt_out = {p['t_end'] / p['dt_out']:.3g} output times is more "
            "than 1e7; raise dt_out"
        )
    if p["crank_length"] > ROD_LENGTH:
        raise fd.InputError(
            f"{part}: crank_length = {p['crank_length']} m is longer than the rod "
            f"({ROD_LENGTH} m): the crank cannot turn a full revolution"
        )
    fd.errors.check_choice(part, "formulation", p["formulation"], ("ggl", "index3"))
    fd.errors.check_choice(part, "initial", p["initial"], ("undeformed", "quasi-static"))
    fd.errors.check_choice(part, "elastic_atol", p["elastic_atol"], ("length", "deflection"))
    fd.errors.check_choice(part, "mass", p["mass"], ("lumped", "consistent"))
    fd.errors.check_nonnegative(part, "quasi_static_hz", p["quasi_static_hz"])


def probes(results: fd.Results) -> dict:
    """The paper's outputs over time (names and signs as in the module docstring).

    mid_y_local       local y deformation of the mid-span node [m] (a mesh rod: the
                      mean over its nodes across x = L/2)
    reaction_x_local  force ON the rod BY the slider, rod frame x [N] (>0: tension)
    reaction_y_local  the same, rod frame y [N]
    slider_x          global X of the slider [m]
    crank_torque      torque of the driver on the crank about +Z [N m]
    """
    defl = results.deformation("rod")
    rod = results.bodies["rod"]
    mid = np.abs(rod.x0 - ROD_LENGTH / 2) <= 1e-9 * ROD_LENGTH  # the nodes across x = L/2
    reac = results.reaction("B", on="rod", frame="body")
    return {
        "mid_y_local": defl[:, mid, 1].mean(axis=1),
        "reaction_x_local": reac[:, 0],
        "reaction_y_local": reac[:, 1],
        "slider_x": results.coordinates("slider")["x"],
        "crank_torque": results.reaction_moment("drive", on="crank"),
    }


def run(progress=None, simulate_options=None, **params) -> fd.Results:
    """Build and simulate with the solver parameters taken from ``params``.

    ``simulate_options``: further options of ``fd.simulate`` (``save``, ``on_flush``,
    ``initial`` to resume a run; ``flexdae run --out`` gives them), over the
    parameters'."""
    p = fd.scene.resolve(PARAMETERS, params, "slider_crank")
    options = fd.scene.solver_options(p, simulate_options)
    return fd.simulate(build(**p), p["t_end"], progress=progress, **options)


if __name__ == "__main__":
    res = run()
    print(res.summary())
    for name, val in probes(res).items():
        print(f"{name:18s} peak {np.abs(val).max():.4g}")
