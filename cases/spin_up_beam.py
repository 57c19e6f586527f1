"""The spin-up beam (Kane, Ryan & Banerjee 1987): why rotating beams need geometric stiffening.

A uniform cantilever of length L is clamped at the origin to a hub of radius
0 whose angle follows the prescribed spin-up law (``fd.Motion.spin_up``)

    omega(t) = (Os/Ts) (t - Ts/(2 pi) sin(2 pi t/Ts))  for t < Ts,  Os after,

in a horizontal plane (no gravity). Data of the paper: L = 10 m,
A = 7.2968e-5 m^2, I = 8.2189e-9 m^4, rho = 2766.67 kg/m^3, E = 6.8952e10 Pa,
Ts = 15 s; Os = 4 and 10 rad/s are the classic cases.

Model: one flexible body with the ``cantilever`` reference conditions (node 1
x, y and rotation held: the body frame is the clamped root's tangent, i.e. the
hub frame), pinned to the ground at node 1 (``Revolute``) and its frame angle
driven (``Driver``). The clamp is then exact and the body angle is the hub
angle, so the probes are the tip deflection seen from the hub.

Why stiffening is on by default: in the linear floating-frame model (Kane's
"conventional" theory, the paper of Shin & Yoo) the centrifugal term
omega^2 M_ff q_f softens the beam in bending, and nothing stiffens it: its
bending stiffness vanishes at the first clamped bending frequency,
1.875^2 sqrt(EI/(rho A L^4)) = 1.863 rad/s for these data
(``first_bending_frequency()``), and is negative above, so for both classic
cases the deflection blows up as the spin rate approaches it.
``geometric_stiffening=True`` adds the von Karman axial strain u' + v'^2/2
(``flexdae.modes.stiffening``), through which the centrifugal tension stiffens
bending. Set it to false to see flexdae stop with a SolverError (deflection
beyond ``divergence_bound`` x L) instead of running on.

``beam_theory=exact`` (geometrically exact co-rotational elements,
``flexdae.modes.stiffening.ExactBeam``) is the converged physics.

Membrane locking, and what the bases need. ``flexdae.modes.stiffening`` takes
each element's membrane strain as its mean, so the Nodal mesh relaxes a bent
beam exactly. Modal coordinates (``coords=3N``, the default: the three lowest
clamped bending modes) need axial shapes for stiffening to act: bending modes
alone have no axial strain. And one axial shape is not enough: a bent beam
whose tip is free axially shortens by u(x) = -int_0^x v'^2/2, and a basis
that cannot follow that field keeps a spurious membrane strain that hardens
bending (membrane locking); for this thin beam (EA L^2/EI = 8.9e5) the
hardening is large. So ``axial_modes=all`` (default) appends the constraint
modes of the axial DOFs of nodes 2..n: the modal basis keeps the
finite-element axial field and reduces only bending (13 coordinates on 10
elements instead of the 20 of ``Nodal``). ``axial_modes=foreshortening``
appends the tip stretch and the foreshortening shapes ``F`` of the pairs of
bending modes (``3N1C(11x)6F``, 10 coordinates); it is as accurate but, on
the classic runs, slower (IDA follows the stiff axial content of the F
shapes). ``axial_modes=tip`` (one uniform stretch) and ``none`` are there to
show the difference.

rtol defaults to 1e-5. What the bases, the meshes, the tolerance and the
theories were measured to give: ``docs/validation/spin_up_beam.md``.

Probes (hub = body frame):

    tip_transverse  tip displacement along body y [m], > 0 ahead of the rotation
                    (the beam lags, < 0, while it spins up)
    tip_axial       tip displacement along body x [m], > 0 for elongation
    axial_stretch   elongation of the beam axis in the body's theory [m]:
                    int_0^L eps dx = sum_e N_e Le / EA, eps the membrane strain
                    the elastic energy uses (``axial_stretch``): linear u(L);
                    von Karman u(L) + int v'^2/2 (tip_axial less the
                    foreshortening by bending); exact the change of the arc
                    length of the deformed axis (each element's chord
                    stretch plus its shallow-arch bow, the co-rotational
                    measure; with beam_theory=exact the section angles are
                    not slopes, so the von Karman formula would be wrong there)
    hub_torque      torque of the driver on the beam about +Z [N m]

Run: ``flexdae run cases/spin_up_beam.py --set spin_rate=10 --out out/spin10``.
"""

from __future__ import annotations

import numpy as np

import flexdae as fd
from flexdae.modes.sets import parse_set
from flexdae.modes.stiffening import beam_energy
from flexdae.post.export import element_forces
from flexdae.scene import Parameter

# -- Kane, Ryan & Banerjee (1987) ---------------------------------------------
LENGTH = 10.0  # m
AREA = 7.2968e-5  # m^2
SECOND_MOMENT = 8.2189e-9  # m^4
DENSITY = 2766.67  # kg/m^3
YOUNGS_MODULUS = 6.8952e10  # Pa
HUB_RADIUS = 0.0  # m (the beam is clamped at the rotation axis)

PARAMETERS = {
    "spin_rate": Parameter(4.0, "rad/s", "final spin rate Os (4 and 10: the classic cases)"),
    "spin_up_time": Parameter(15.0, "s", "spin-up time Ts"),
    "coords": Parameter("3N", "-", "coordinate set of the beam: 3N, 5N, Nodal, ..."),
    "axial_modes": Parameter(
        "all",
        "-",
        "axial shapes added to a modal set: all (every node), foreshortening, tip, none",
    ),
    "elements": Parameter(10, "-", "number of beam elements"),
    "mass": Parameter("lumped", "-", "beam mass matrix: lumped or consistent"),
    "attach_dof": Parameter(
        "tip_x", "-", "DOF of the attachment modes ('tip_x': the tip's axial DOF)"
    ),
    "constraint_dof": Parameter("tip_x", "-", "DOF of the constraint modes ('tip_x': as above)"),
    "beam_theory": Parameter(
        "von-karman", "-", "elastic energy: von-karman (default), exact or linear"
    ),
    "geometric_stiffening": Parameter(
        True, "-", "false: the linear model (unstable for Os > 1.86), as beam_theory=linear"
    ),
    "t_end": Parameter(20.0, "s", "end time"),
    "dt_out": Parameter(0.01, "s", "output interval"),
    "formulation": Parameter("ggl", "-", "DAE form: ggl (stabilized index 2) or index3"),
    "rtol": Parameter(1e-5, "-", "relative tolerance (atol scaled from it per variable type)"),
    "max_order": Parameter(
        5, "-", "highest BDF order of IDA, 1..5 (2: A-stable, for nodal beams at loose rtol)"
    ),
    "divergence_bound": Parameter(
        0.5, "-", "stop when a deflection exceeds this fraction of the length"
    ),
    "quasi_static_hz": Parameter(
        0.0, "Hz", "beam normal modes above this frequency follow their static equation (0: none)"
    ),
}

# The hub (radius 0) drawn as a small cross at the origin, global coordinates [m].
GEOMETRY = {
    "ground": [[(-0.3, 0.0), (0.3, 0.0)], [(0.0, -0.3), (0.0, 0.3)]],
}

PROBES = ("tip_transverse", "tip_axial", "axial_stretch", "hub_torque")


def section() -> fd.Section:
    """The paper's cross-section (A and I given; depth from the equivalent rectangle)."""
    return fd.Section(area=AREA, second_moment=SECOND_MOMENT)


def first_bending_frequency() -> float:
    """First clamped-free bending frequency of the non-rotating beam [rad/s].

    Euler-Bernoulli: (beta_1 L)^2 sqrt(EI / (rho A L^4)), beta_1 L = 1.87510
    (the first root of cos x cosh x = -1).
    """
    return 1.8751040687**2 * np.sqrt(YOUNGS_MODULUS * SECOND_MOMENT / (DENSITY * AREA * LENGTH**4))


def steady_tip_elongation(spin_rate: float) -> float:
    """Tip elongation of a bar spinning at constant speed about its root [m].

    Linear axial theory: EA u'' = -rho A omega^2 x, u(0) = 0, u'(L) = 0 gives
    u(x) = rho omega^2 (L^2 x / 2 - x^3 / 6) / E, so u(L) = rho omega^2 L^3 / (3E).
    """
    return DENSITY * spin_rate**2 * LENGTH**3 / (3 * YOUNGS_MODULUS)


def quasi_static_tip_deflection(angular_acceleration):
    """Static tip deflection under the inertia load of an angular acceleration [m].

    The tangential inertia load of a beam clamped at the axis is the triangle
    q(x) = -rho A alpha x; integrating EI v'''' = q with v(0) = v'(0) = 0 and
    v''(L) = v'''(L) = 0 gives the tip deflection 11 q(L) L^4 / (120 EI).
    Centrifugal effects and dynamics ignored: valid for slow spin-up at low
    speed (``rotating_quasi_static_tip_deflection`` keeps the centrifugal ones).
    """
    q_tip = DENSITY * AREA * LENGTH * np.asarray(angular_acceleration)
    return -11 * q_tip * LENGTH**4 / (120 * YOUNGS_MODULUS * SECOND_MOMENT)


def rotating_quasi_static_tip_deflection(angular_acceleration, spin_rate, elements: int = 40):
    """Quasi-static tip deflection of the spinning beam, centrifugal effects kept [m].

    An independent reference (plain numpy, no flexdae dynamics): the small
    in-plane deflection v of the cantilever spinning at omega under the
    tangential inertia load of alpha, in the rotating frame, without
    inertia of the deflection itself,

        (EI v'')'' - (N v')' - rho A omega^2 v = -rho A alpha x,
        N(x) = rho A omega^2 (L^2 - x^2) / 2,

    N the centrifugal tension of linear axial theory (it stiffens; the in-plane
    centrifugal term -rho A omega^2 v softens: the first in-plane mode's
    Southwell coefficient is 1.19 - 1), solved with ``elements`` cubic Hermite
    elements, consistent geometric stiffness, mass and load (6 Gauss points).
    For omega = 0 it is ``quasi_static_tip_deflection`` up to discretisation.

    Parameters
    ----------
    angular_acceleration, spin_rate : float or array_like (broadcastable)
        alpha [rad/s^2] and omega [rad/s].

    Returns
    -------
    ndarray
        Tip deflection along the rotating y axis [m] (< 0: lagging).
    """
    rho_a, EI = DENSITY * AREA, YOUNGS_MODULUS * SECOND_MOMENT
    h = LENGTH / elements
    gx, gw = np.polynomial.legendre.leggauss(6)
    xi, w = 0.5 * (gx + 1.0), 0.5 * gw * h
    # cubic Hermite functions of (v1, r1, v2, r2) and their x-derivatives, (4, g)
    H = np.array(
        [
            1 - 3 * xi**2 + 2 * xi**3,
            h * (xi - 2 * xi**2 + xi**3),
            3 * xi**2 - 2 * xi**3,
            h * (xi**3 - xi**2),
        ]
    )
    dH = np.array(
        [6 * (xi**2 - xi) / h, 1 - 4 * xi + 3 * xi**2, 6 * (xi - xi**2) / h, 3 * xi**2 - 2 * xi]
    )
    ddH = np.array([(12 * xi - 6) / h**2, (6 * xi - 4) / h, (6 - 12 * xi) / h**2, (6 * xi - 2) / h])
    n = 2 * (elements + 1)
    K, KG, M, f = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
    for e in range(elements):
        d = slice(2 * e, 2 * e + 4)
        x = (e + xi) * h
        K[d, d] += (ddH * (EI * w)) @ ddH.T
        KG[d, d] += (dH * (w * rho_a * (LENGTH**2 - x**2) / 2)) @ dH.T
        M[d, d] += (H * (w * rho_a)) @ H.T
        f[d] += H @ (-w * rho_a * x)
    alpha, omega = np.broadcast_arrays(
        np.asarray(angular_acceleration, float), np.asarray(spin_rate, float)
    )
    out = np.empty(alpha.shape)
    for i, (a, om) in enumerate(zip(alpha.ravel(), omega.ravel())):
        Keff = (K + om**2 * (KG - M))[2:, 2:]  # node 1 clamped
        out.flat[i] = np.linalg.solve(Keff, a * f[2:])[-2]
    return out


def spin_up_law(t, spin_rate: float, spin_up_time: float):
    """omega(t) [rad/s] and alpha(t) [rad/s^2] of the spin-up (``fd.Motion.spin_up``)."""
    t = np.asarray(t, float)
    k = 2 * np.pi / spin_up_time
    during = t < spin_up_time
    omega = np.where(during, spin_rate / spin_up_time * (t - np.sin(k * t) / k), spin_rate)
    alpha = np.where(during, spin_rate / spin_up_time * (1 - np.cos(k * t)), 0.0)
    return omega, alpha


AXIAL_MODES = ("all", "foreshortening", "tip", "none")


def coordinate_set(coords: str, axial_modes: str, n_nodes: int) -> str:
    """The mode-set string of the beam: ``coords`` plus its axial shapes.

    ``axial_modes="all"`` appends the (residual) constraint modes of the axial
    DOFs of nodes 2..n, so the modal basis keeps the finite-element axial
    field: "3N" on 10 elements becomes "3N10C(2x,...,11x)"; ``"tip"`` appends
    the one of the tip's axial DOF (a uniform stretch); ``"foreshortening"``
    appends that stretch and the foreshortening shapes ``F`` of all pairs of
    the shapes of ``coords`` (``flexdae.modes.sets``): "3N" on 10 elements becomes
    "3N1C(11x)6F" (``mode_set`` rejects it where the pairs are not
    independent, e.g. on 4 elements, which have only 4 axial DOFs);
    ``"none"`` keeps ``coords`` as given. ``"Nodal"`` is returned unchanged.
    """
    if axial_modes not in AXIAL_MODES:
        raise fd.InputError(
            f"spin_up_beam: axial_modes must be one of {AXIAL_MODES}, got {axial_modes!r}"
        )
    if coords.strip().lower() == "nodal" or axial_modes == "none":
        return coords
    if any(kind in ("C", "RC") for kind, _, _ in parse_set(coords)):
        raise fd.InputError(
            f"spin_up_beam: coords={coords!r} has constraint modes of its own and "
            f"axial_modes={axial_modes!r} would add more; set axial_modes=none"
        )
    if axial_modes == "foreshortening":
        k = sum(count for _, count, _ in parse_set(coords))
        return f"{coords}1C({n_nodes}x){k * (k + 1) // 2}F"
    nodes = range(2, n_nodes + 1) if axial_modes == "all" else [n_nodes]
    dofs = [f"{k}x" for k in nodes]
    return f"{coords}{len(dofs)}C({','.join(dofs)})"


def build(**params) -> fd.Model:
    """The spin-up beam for the given parameters (defaults: PARAMETERS)."""
    p = fd.scene.resolve(PARAMETERS, params, "spin_up_beam")
    if not p["spin_up_time"] > 0:
        raise fd.InputError(
            f"spin_up_beam: spin_up_time must be positive, got {p['spin_up_time']!r}"
        )
    beam = fd.Beam(
        LENGTH,
        p["elements"],
        section(),
        fd.Material(YOUNGS_MODULUS, DENSITY),
        mass=p["mass"],
    )
    tip = beam.n_nodes
    dof = {"tip_x": f"{tip}x"}
    theory = fd.errors.check_choice(
        "spin_up_beam", "beam_theory", p["beam_theory"], fd.BEAM_THEORIES
    )
    if not p["geometric_stiffening"] and theory == "von-karman":
        theory = "linear"  # the older switch: geometric_stiffening=false
    modes = fd.mode_set(
        beam,
        coordinate_set(p["coords"], p["axial_modes"], tip),
        reference="cantilever",
        attach_dofs=[dof.get(p["attach_dof"], p["attach_dof"])],
        constraint_dofs=[dof.get(p["constraint_dof"], p["constraint_dof"])],
        rotations="coordinates" if theory == "exact" else "condensed",
    )
    model = fd.Model("spin_up_beam")
    model.add(
        fd.FlexibleBody(
            "beam",
            modes,
            beam_theory=theory,
            quasi_static_above=fd.errors.check_nonnegative(
                "spin_up_beam", "quasi_static_hz", p["quasi_static_hz"]
            )
            or None,
            position=(HUB_RADIUS, 0.0),
        ),
        fd.Revolute("hub", ("beam", 1), ground=(HUB_RADIUS, 0.0)),
        fd.Driver("spin", "beam", fd.Motion.spin_up(p["spin_rate"], p["spin_up_time"])),
    )
    return model


def probes(results: fd.Results) -> dict:
    """Tip deflection in the hub frame, axial stretch and hub torque (module docstring).

    The axial stretch needs the beam's theory: ``results.bodies["beam"].beam_theory``,
    which ``run`` records.

    Raises
    ------
    InputError
        If the results do not record the beam's theory (results of
        ``fd.simulate`` called directly: ``results.with_beam_theories({"beam": ...})``).
    """
    theory = results.bodies["beam"].beam_theory
    if theory is None:
        raise fd.InputError(
            "spin_up_beam.probes: the results do not record the beam's theory, which the "
            "axial stretch needs; run the case with spin_up_beam.run(), or give it with "
            "results.with_beam_theories({'beam': 'von-karman'}) (or 'exact', 'linear')"
        )
    tip = results.deformation("beam")[:, -1, :]
    return {
        "tip_transverse": tip[:, 1],
        "tip_axial": tip[:, 0],
        "axial_stretch": axial_stretch(results.nodal_displacements("beam"), theory),
        "hub_torque": results.reaction_moment("spin", on="beam"),
    }


def axial_stretch(u: np.ndarray, beam_theory: str) -> np.ndarray:
    """Elongation of the beam axis in the beam's theory, int_0^L eps dx [m].

    eps is the membrane strain of the elastic energy of ``beam_theory``, taken
    from the element axial forces the export reports (``element_forces``: the
    gradient of the element energy, N_e = EA eps_e), so the stretch is
    sum_e N_e Le / EA:

    - ``"linear"``: u(L) (strain u');
    - ``"von-karman"``: u(L) + int_0^L v'^2/2 dx (strain u' + v'^2/2 as its
      element mean, exact for the Hermite slopes): tip_axial less the
      foreshortening by bending;
    - ``"exact"``: sum_e (l_e - Le) + Le (2 t1^2 - t1 t2 + 2 t2^2) / 30, each
      element's chord stretch plus the bow of its local cubic over the chord
      (t1, t2 the section angles relative to the chord): the change of the
      arc length of the deformed axis relative to the body frame, to O(t^4)
      per element (``equations.cr_element``).

    The meaning of the nodal DOFs differs between theories at large
    deflection (a rotation DOF is the slope v' for von Karman, the section
    angle for the exact theory), so one formula cannot serve both: the von
    Karman one reads -6.9 mm on the exact beam at Os = 10, the exact one
    +25 mm on the von Karman beam (whose u misses the u'^2/2 of the true
    length), where each theory's own measure reads at most 1.36 mm.

    Parameters
    ----------
    u : ndarray, shape (..., 3 n)
        Full nodal DOF vectors of the beam in the body frame [m, rad].
    beam_theory : {"linear", "von-karman", "exact"}

    Returns
    -------
    ndarray, shape (...,) [m]
    """
    u = np.asarray(u, dtype=float)
    beam = fd.Beam(LENGTH, u.shape[-1] // 3 - 1, section(), fd.Material(YOUNGS_MODULUS, DENSITY))
    theory = fd.errors.check_choice("spin_up_beam", "beam_theory", beam_theory, fd.BEAM_THEORIES)
    nodal = fd.mode_set(beam, "Nodal", reference="cantilever", rotations="coordinates")
    energy = beam_energy(nodal, theory)
    N = element_forces(beam if energy is None else energy, u)["axial_force"]
    return N.sum(axis=-1) * beam.element_length / (YOUNGS_MODULUS * AREA)


def run(progress=None, simulate_options=None, **params) -> fd.Results:
    """Build and simulate with the solver parameters taken from ``params``.

    The results (also the partial ones of a ``SolverError``) record the beam's
    theory (``Results.with_beam_theories``), which ``probes`` needs.
    ``simulate_options``: further options of ``fd.simulate`` (``save``, ``on_flush``,
    ``initial`` to resume a run; ``flexdae run --out`` gives them), over the
    parameters'.
    """
    p = fd.scene.resolve(PARAMETERS, params, "spin_up_beam")
    model = build(**p)
    theory = {b.name: b.beam_theory for b in model.bodies if isinstance(b, fd.FlexibleBody)}
    options = fd.scene.solver_options(p, simulate_options)
    try:
        res = fd.simulate(model, p["t_end"], progress=progress, **options)
    except fd.SolverError as err:
        if err.results is not None:
            err.results = err.results.with_beam_theories(theory)
        raise
    return res.with_beam_theories(theory)


if __name__ == "__main__":
    res = run()
    print(res.summary())
    for name, val in probes(res).items():
        print(f"{name:16s} peak {np.abs(val).max():.4g}")
