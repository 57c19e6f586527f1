"""Planar bodies in floating-frame-of-reference (FFRF) coordinates.

Every body, rigid or flexible, has the coordinates ``x = [R_x, R_y, theta,
q_f...]``: the position and angle of its frame and m elastic coordinates (m = 0
for a rigid body). The mass matrix and quadratic velocity vector come from the
body's ``Invariants`` (see ``modes.Invariants``) with a handful of small
products per call (Shabana 2005, eqs. 5.96-5.130; the paper's eq. 12):

    M_RR = m I           M_Rt = B (c0 + C q)          M_Rf = A C
    M_tt = J0 + 2 c_sq.q + q.M_ff q                    M_tf^T = b0 + G q
    M_ff = M_ff

    Q_R = A (c0 + C q) w^2 - 2 w B C q'
    Q_t = -2 w (c_sq + M_ff q) . q'
    Q_f = w^2 (c_sq + M_ff q) - 2 w G q' - K q - D q'

A rigid body is the special case m = 0 with its frame at the centre of mass.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from flexdae.errors import (
    InputError,
    MeshError,
    ModelError,
    check_choice,
    check_finite,
    check_name,
    check_number,
    check_positive,
    check_vector,
)
from flexdae.modes.basis import ModeSet
from flexdae.modes.invariants import Invariants


def rot(theta: float) -> np.ndarray:
    """A(theta) = [[cos, -sin], [sin, cos]]."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class PointOp:
    """A material point of a body: s = s0 + E q_f in the body frame.

    Attributes
    ----------
    s0 : ndarray, shape (2,)  [m]
    E : ndarray, shape (2, m)
    """

    s0: np.ndarray
    E: np.ndarray


class Body:
    """Common interface of rigid and flexible bodies (use the subclasses).

    Attributes
    ----------
    name : str
    inv : Invariants
    K, D : ndarray, shape (m, m)
        Reduced stiffness and damping.
    position, angle : initial frame pose [m], [rad]
    velocity, angular_velocity : initial frame velocity [m/s], [rad/s]
    """

    name: str
    inv: Invariants
    K: np.ndarray
    D: np.ndarray
    stiffening = None  # nonlinear elastic force beyond K q_f (FlexibleBody option)

    @property
    def n_elastic(self) -> int:
        return self.K.shape[0]

    @property
    def n_coords(self) -> int:
        return 3 + self.n_elastic

    def point(self, where) -> PointOp:
        raise NotImplementedError

    def _init_pose(self, position, angle, velocity, angular_velocity):
        part = f"body {self.name!r}"
        self.position = check_vector(part, "position", position)
        self.angle = check_number(part, "angle", angle)
        self.velocity = check_vector(part, "velocity", velocity)
        self.angular_velocity = check_number(part, "angular_velocity", angular_velocity)

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, m={self.n_elastic})"


class RigidBody(Body):
    """Planar rigid body.

    Its frame may sit anywhere on the body (a joint, a corner of a drawing):
    the centre of mass is ``center_of_mass`` in that frame, the origin by
    default. Points, positions and the body's coordinates in ``Results`` are
    those of the frame.

    Parameters
    ----------
    name : str
    mass : float [kg]
    inertia : float
        Moment of inertia about the centre of mass [kg m^2].
    points : dict[str, (x, y)]
        Named points in the body frame [m] (e.g. joint locations). Two names are
        always there: ``"cm"`` (the centre of mass) and ``"origin"`` (the frame's).
    position, angle, velocity, angular_velocity
        Initial pose and velocity of the frame (projected onto the constraints).
    center_of_mass : (x, y)
        The centre of mass in the body frame [m].
    """

    def __init__(
        self,
        name: str,
        mass: float,
        inertia: float,
        *,
        points: dict | None = None,
        position=(0.0, 0.0),
        angle: float = 0.0,
        velocity=(0.0, 0.0),
        angular_velocity: float = 0.0,
        center_of_mass=(0.0, 0.0),
    ):
        self.name = check_name("RigidBody", name)
        m = check_positive(f"RigidBody {name!r}", "mass", mass)
        J = check_positive(f"RigidBody {name!r}", "inertia", inertia)
        self.center_of_mass = check_vector(f"RigidBody {name!r}", "center_of_mass", center_of_mass)
        self.inv = Invariants.rigid(m, J, self.center_of_mass)
        self.K = np.zeros((0, 0))
        self.D = np.zeros((0, 0))
        if points is not None and not isinstance(points, dict):
            raise InputError(
                f"RigidBody {name!r}: points must be a dict name -> (x, y), got {points!r}"
            )
        self.points = {
            str(k): check_vector(f"RigidBody {name!r}", f"points[{k!r}]", v)
            for k, v in (points or {}).items()
        }
        for reserved in ("cm", "origin"):
            if reserved in self.points:
                raise InputError(
                    f"RigidBody {name!r}: points[{reserved!r}] is reserved (the "
                    f"{'centre of mass' if reserved == 'cm' else 'frame origin'}); name it "
                    "otherwise, or give center_of_mass"
                )
        self._init_pose(position, angle, velocity, angular_velocity)

    def point(self, where) -> PointOp:
        """A named point, ``"cm"`` (the centre of mass), ``"origin"`` (the frame's) or
        explicit (x, y) in the body frame [m]."""
        if isinstance(where, str):
            if where == "cm":
                s0 = self.center_of_mass.copy()
            elif where == "origin":
                s0 = np.zeros(2)
            elif where in self.points:
                s0 = self.points[where]
            else:
                raise ModelError(
                    f"body {self.name!r} has no point {where!r}; it has "
                    f"{sorted(self.points) + ['cm', 'origin']}"
                )
        else:
            s0 = check_finite(f"body {self.name!r}", "point", where).reshape(2)
        return PointOp(s0, np.zeros((2, 0)))


@dataclass(frozen=True)
class Damping:
    """Elastic damping of a flexible body.

    ``Damping.stiffness(beta)``: D = beta K (beta [s]).
    ``Damping.modal(zeta)``: ratio zeta of critical in every mode of the
    reduced model, D = M V diag(2 zeta w) V^T M with V the M-normalised
    eigenvectors of (K, M).
    """

    kind: str
    value: float = field(default=0.0)

    def __post_init__(self):
        check_choice("Damping", "kind", self.kind, ("stiffness", "modal"))

    @classmethod
    def stiffness(cls, beta: float) -> Damping:
        return cls("stiffness", check_positive("Damping.stiffness", "beta", beta))

    @classmethod
    def modal(cls, zeta: float) -> Damping:
        return cls("modal", check_positive("Damping.modal", "zeta", zeta))

    def matrix(self, K: np.ndarray, M: np.ndarray) -> np.ndarray:
        if self.kind == "stiffness":
            return self.value * K
        import scipy.linalg as sla

        lam, V = sla.eigh(K, M)
        w = np.sqrt(np.clip(lam, 0, None))
        MV = M @ V
        return MV @ np.diag(2 * self.value * w) @ MV.T


class FlexibleBody(Body):
    """An elastic beam or plane continuum in floating-frame coordinates (nodal or modal).

    Parameters
    ----------
    name : str
    modes : ModeSet
        The reduced basis (``mode_set(beam, "1N1C")``, ``"Nodal"``, ...), of a
        Beam or of a mesh body (``flexdae.fem.coupling.CoupledModel``, whose
        points are its couplings' names and its nodes). Its reference conditions
        define the body frame: for the simply supported set the frame's x axis
        runs from node 1 to node n (a mesh body: through the points whose x, y
        and y are held, the second on the mesh's x axis through the first:
        ``flexdae.modes.structure.check_frame``). A free-free set
        (``reference="free"``) gives mean axes: the centre of mass sits at a
        fixed point of the frame (C = 0) and the deformation has no mean
        rotation (b0 = 0).
    damping : Damping or None
        Default none, as the paper.
    beam_theory : {"linear", "von-karman", "exact"}
        The elastic energy (``flexdae.modes.stiffening``): ``"linear"`` (default,
        the paper's 1/2 q_f.K q_f), ``"von-karman"`` (the second-order axial
        strain u' + v'^2/2, moderate rotations; ``VonKarman``) or ``"exact"``
        (geometrically exact co-rotational elements, rotations of any size with
        small strains; ``ExactBeam``). Nonlinear energies are evaluated on the
        full mesh at d = Psi q_f and projected on the basis. Mesh bodies are
        linear (small strains and rotations within the floating frame).
    geometric_stiffening : bool
        Synonym of ``beam_theory="von-karman"`` (True) kept for older scripts.
    quasi_static_above : float or None
        Frequency [Hz] above which the set's normal modes are quasi-static
        (default None: every coordinate dynamic). A quasi-static mode keeps
        its stiffness, its applied loads and the inertia loads of the other
        coordinates' accelerations (its row of M) but not its own acceleration
        (its column of M): it follows its static equation with those loads
        instead of vibrating, so the step no longer has to follow it. It is
        the classical static correction of modal truncation (Craig 1981, ch.
        19), kept for every mode of the set, in the nonlinear beam theories
        too. Only the set's normal modes (labels ``N1``, ``N2``, ...) are
        candidates, judged by their own frequency sqrt(K_jj / M_jj); static
        modes stay dynamic. No joint may act on a quasi-static mode: use a
        Craig-Bampton set whose interface holds the joints' DOFs
        (``craig_bampton(beam, ["9x"])``, every fixed-interface mode: the
        span of "Nodal"); formulation "ggl" only. What it costs in accuracy
        and buys in steps is in docs/theory/step_size.md.
    position, angle, velocity, angular_velocity
        Initial frame pose and velocity.
    """

    def __init__(
        self,
        name: str,
        modes: ModeSet,
        *,
        damping: Damping | None = None,
        beam_theory: str | None = None,
        geometric_stiffening: bool = False,
        quasi_static_above: float | None = None,
        position=(0.0, 0.0),
        angle: float = 0.0,
        velocity=(0.0, 0.0),
        angular_velocity: float = 0.0,
    ):
        self.name = check_name("FlexibleBody", name)
        if not isinstance(modes, ModeSet):
            raise InputError(f"FlexibleBody {name!r}: modes must be a ModeSet, got {modes!r}")
        if damping is not None and not isinstance(damping, Damping):
            raise InputError(
                f"FlexibleBody {name!r}: damping must be Damping.modal(zeta) or "
                f"Damping.stiffness(beta), got {damping!r}"
            )
        self.modes = modes
        self.inv = modes.invariants
        self.K = modes.K
        massless = modes.massless
        if damping is not None and massless.any():
            raise InputError(
                f"FlexibleBody {name!r}: damping of a mode set with coordinates without "
                f"inertia ({modes.name!r}: {int(massless.sum())} lumped-mass rotations kept "
                "as coordinates) is not supported; use mass='consistent'"
            )
        self.damping = damping
        if sp.issparse(modes.K):  # a large "Nodal" mesh set (``modes.sets.SPARSE_NODAL``)
            if damping is not None and damping.kind != "stiffness":
                raise InputError(
                    f"FlexibleBody {name!r}: damping {damping!r} of a sparse 'Nodal' set "
                    f"({modes.size} coordinates) needs its dense modes; use "
                    "Damping.stiffness(beta)"
                )
            self.D = damping.matrix(modes.K, modes.M) if damping else sp.csr_array(modes.K.shape)
        else:
            self.D = damping.matrix(modes.K, modes.M) if damping else np.zeros_like(modes.K)
        self.beam_theory = _beam_theory(name, beam_theory, geometric_stiffening)
        if not modes.is_beam and self.beam_theory != "linear":
            raise InputError(
                f"FlexibleBody {name!r}: beam_theory={self.beam_theory!r} needs a beam; "
                f"a mesh body ({type(modes.structure).__name__}) is linear: leave "
                "beam_theory out"
            )
        from flexdae.modes.stiffening import beam_energy

        self.stiffening = beam_energy(modes, self.beam_theory)
        self.quasi_static_above = quasi_static_above
        self.quasi_static = _quasi_static_modes(name, modes, quasi_static_above)
        if self.quasi_static.any() and massless.any():
            raise InputError(
                f"FlexibleBody {name!r}: quasi_static_above with coordinates without inertia "
                f"({modes.name!r}: lumped-mass rotations kept as coordinates) is not "
                "supported; use mass='consistent'"
            )
        self._init_pose(position, angle, velocity, angular_velocity)

    @property
    def beam(self):
        return self.modes.beam

    @property
    def dynamic_frequencies(self) -> np.ndarray:
        """The natural frequencies [rad/s] of the body on its reference conditions, its
        quasi-static modes following the others (``quasi_static_above``): with d the
        dynamic coordinates and j the quasi-static ones, the eigenvalues of
        (K_dd - K_dj K_jj^-1 K_jd) x = w^2 (M_dd - K_dj K_jj^-1 M_jd) x; without
        quasi-static modes, the mode set's frequencies."""
        j = np.flatnonzero(self.quasi_static)
        if j.size == 0:
            return self.modes.frequencies
        import scipy.linalg as sla

        d = np.flatnonzero(~self.quasi_static)
        K, M = self.modes.K, self.modes.M
        G = K[np.ix_(d, j)] @ np.linalg.inv(K[np.ix_(j, j)])
        lam = sla.eigvals(
            K[np.ix_(d, d)] - G @ K[np.ix_(j, d)], M[np.ix_(d, d)] - G @ M[np.ix_(j, d)]
        )
        return np.sort(np.sqrt(np.clip(lam.real, 0.0, None)))

    def point(self, where) -> PointOp:
        """Node ``where`` (1..n, or ``"node3"``) as a body point; on a mesh body also
        a coupling's point by its name (``"A"``)."""
        if not self.modes.is_beam:
            try:
                s0, E = self.modes.point_matrix(where)
            except (InputError, ModelError) as e:
                raise ModelError(f"flexible body {self.name!r}: point {where!r}: {e}") from None
            return PointOp(s0, E)
        node = where
        if isinstance(where, str) and where.startswith("node"):
            node = where[4:]
        try:
            node = int(node)
        except (TypeError, ValueError):
            raise ModelError(
                f"flexible body {self.name!r}: point {where!r} must be a node number "
                f"1..{self.beam.n_nodes} or 'node<k>'"
            ) from None
        if not 1 <= node <= self.beam.n_nodes:
            raise MeshError(
                f"flexible body {self.name!r}: node {node} does not exist "
                f"(nodes 1..{self.beam.n_nodes})"
            )
        return PointOp(np.array([self.beam.x[node - 1], 0.0]), self.modes.node_matrix(node))


def _quasi_static_modes(name, modes, above) -> np.ndarray:
    """Which coordinates of ``modes`` are quasi-static for ``quasi_static_above`` =
    ``above`` [Hz]: the normal modes (labels N1, N2, ...) whose own frequency
    sqrt(K_jj / M_jj) exceeds it; (m,) bool."""
    out = np.zeros(modes.size, dtype=bool)
    if above is None:
        return out
    above = check_positive(f"FlexibleBody {name!r}", "quasi_static_above", above)
    normal = np.array([str(lab).startswith("N") and lab[1:].isdigit() for lab in modes.labels])
    k, m = np.diag(modes.K), np.diag(modes.M)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.sqrt(np.where(m > 0, k / m, np.inf)) / (2 * np.pi)
    return normal & (f > above)


def _beam_theory(name, beam_theory, geometric_stiffening) -> str:
    """The body's beam theory from ``beam_theory`` and its synonym ``geometric_stiffening``."""
    from flexdae.modes.stiffening import THEORIES

    if not isinstance(geometric_stiffening, (bool, np.bool_)):
        raise InputError(
            f"FlexibleBody {name!r}: geometric_stiffening must be True or False, "
            f"got {geometric_stiffening!r}"
        )
    if beam_theory is None:
        return "von-karman" if geometric_stiffening else "linear"
    check_choice(f"FlexibleBody {name!r}", "beam_theory", beam_theory, THEORIES)
    if geometric_stiffening and beam_theory != "von-karman":
        raise InputError(
            f"FlexibleBody {name!r}: geometric_stiffening=True means beam_theory="
            f"'von-karman', but beam_theory={beam_theory!r} was given; give one of them"
        )
    return beam_theory


# ---------------------------------------------------------------------------
# Kinematic primitives used by constraints and forces (data; the equations are
# in flexdae.dae.equations)
# ---------------------------------------------------------------------------
class PointKinematics:
    """A material point of a body as a primitive: r = R + A (s0 + E q_f).

    Attributes
    ----------
    s0 : ndarray, shape (2,) [m]
    E : ndarray, shape (2, m)
    n : int
        The body's coordinate count 3 + m.
    """

    dim = 2

    def __init__(self, op: PointOp):
        self.s0, self.E = op.s0, op.E
        self.n = 3 + op.E.shape[1]

    def value(self, x) -> np.ndarray:
        """r at the body coordinates x (set-up only: the initial pose of a weld)."""
        return x[:2] + rot(x[2]) @ (self.s0 + self.E @ x[3:])


class CoordinateKinematics:
    """One body coordinate as a primitive (0: R_x, 1: R_y, 2: theta, 3+: elastic)."""

    dim = 1

    def __init__(self, index: int, n: int):
        self.k, self.n = index, n
