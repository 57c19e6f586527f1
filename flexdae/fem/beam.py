"""Planar Euler-Bernoulli beam finite elements.

The first stage of the pipeline: a straight beam (length, elements, section,
material) becomes nodal stiffness and mass matrices, and a set of *mass points*
that later stages use to build the floating-frame inertia invariants.

Nodes are numbered 1..n along the undeformed beam axis (body x), as in the
paper. Each node has three degrees of freedom, addressed by name:
``"3y"`` is the transverse displacement of node 3, ``"5x"`` the axial
displacement of node 5 and ``"2r"`` the rotation of node 2. Global DOF index
of node k, component c (x=0, y=1, r=2) is ``3*(k-1) + c``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from flexdae.errors import (
    InputError,
    MeshError,
    check_choice,
    check_int,
    check_number,
    check_positive,
)

COMPONENTS = {"x": 0, "u": 0, "y": 1, "v": 1, "r": 2, "rz": 2, "theta": 2}
COMPONENT_NAMES = ("x", "y", "r")
MAX_ELEMENTS = 2000  # dense (3n x 3n) matrices: 6003 DOFs, 288 MB each
_DOF_RE = re.compile(r"^\s*(\d+)\s*(x|u|y|v|rz|r|theta)\s*$", re.IGNORECASE)

# 4-point Gauss-Legendre rule on [0, 1]: exact for polynomials of degree 7, so
# the products of cubic Hermite shape functions (degree 6) integrate exactly.
_GX, _GW = np.polynomial.legendre.leggauss(4)
GAUSS_XI = 0.5 * (_GX + 1.0)
GAUSS_W = 0.5 * _GW


@dataclass(frozen=True)
class Material:
    """Linear elastic material.

    Parameters
    ----------
    youngs_modulus : float
        E [Pa].
    density : float
        rho [kg/m^3].
    poissons_ratio : float, optional
        nu [-], -1 < nu < 0.5; beams do not use it, plane continua
        (``flexdae.fem.plane.PlaneElastic``) need it.
    """

    youngs_modulus: float
    density: float
    poissons_ratio: float | None = None

    def __post_init__(self):
        object.__setattr__(
            self,
            "youngs_modulus",
            check_positive("Material", "youngs_modulus", self.youngs_modulus),
        )
        object.__setattr__(self, "density", check_positive("Material", "density", self.density))
        if self.poissons_ratio is not None:
            nu = check_number("Material", "poissons_ratio", self.poissons_ratio)
            if not -1.0 < nu < 0.5:
                raise InputError(
                    f"Material: poissons_ratio must be in (-1, 0.5), got {self.poissons_ratio!r} "
                    "(0.5 is incompressible, which plane strain cannot represent; steel is 0.3)"
                )
            object.__setattr__(self, "poissons_ratio", nu)


@dataclass(frozen=True)
class Section:
    """Beam cross-section.

    Parameters
    ----------
    area : float
        A [m^2].
    second_moment : float
        I about the bending axis [m^4].
    depth : float
        Distance from the neutral axis to the outermost fibre [m], used for
        the maximum bending stress. Defaults to sqrt(12 I / A) / 2 (rectangle
        of the same A and I) when not given.
    """

    area: float
    second_moment: float
    depth: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "area", check_positive("Section", "area", self.area))
        object.__setattr__(
            self,
            "second_moment",
            check_positive("Section", "second_moment", self.second_moment),
        )
        if self.depth is None:
            object.__setattr__(self, "depth", 0.5 * np.sqrt(12.0 * self.second_moment / self.area))
        else:
            object.__setattr__(self, "depth", check_positive("Section", "depth", self.depth))

    @classmethod
    def circle(cls, diameter: float) -> Section:
        """Solid circular section of the given diameter [m]."""
        d = check_positive("Section.circle", "diameter", diameter)
        return cls(area=np.pi * d**2 / 4.0, second_moment=np.pi * d**4 / 64.0, depth=d / 2)


def parse_dof(name, n_nodes: int) -> int:
    """Index of a named DOF (``"3y"``, ``(3, "y")`` or an int index).

    Raises
    ------
    MeshError
        If the string does not parse or the node does not exist.
    """
    if isinstance(name, (int, np.integer)) and not isinstance(name, bool):
        if not 0 <= int(name) < 3 * n_nodes:
            raise MeshError(f"DOF index {name} does not exist (0..{3 * n_nodes - 1})")
        return int(name)
    if isinstance(name, tuple) and len(name) == 2:
        name = f"{name[0]}{name[1]}"
    if not isinstance(name, str):
        raise MeshError(f"DOF {name!r} must be a string like '3y', '5x' or '2r'")
    m = _DOF_RE.match(name)
    if not m:
        raise MeshError(
            f"DOF {name!r} does not parse: use node number and component, "
            "e.g. '3y' (transverse), '5x' (axial), '2r' (rotation)"
        )
    node, comp = int(m.group(1)), COMPONENTS[m.group(2).lower()]
    if not 1 <= node <= n_nodes:
        raise MeshError(f"DOF {name!r}: node {node} does not exist (nodes 1..{n_nodes})")
    return 3 * (node - 1) + comp


def dof_name(index: int) -> str:
    """Name of a global DOF index, e.g. 13 -> '5y'."""
    return f"{index // 3 + 1}{COMPONENT_NAMES[index % 3]}"


def element_stiffness(E: float, A: float, I: float, L: float) -> np.ndarray:
    """Stiffness of a planar Euler-Bernoulli frame element, DOFs (u1 v1 r1 u2 v2 r2).

    Standard axial + cubic Hermite bending element (Przemieniecki 1968,
    eq. 5.24 restricted to the plane).
    """
    a = E * A / L
    b = E * I / L**3
    k = np.zeros((6, 6))
    k[np.ix_([0, 3], [0, 3])] = a * np.array([[1.0, -1.0], [-1.0, 1.0]])
    kb = b * np.array(
        [
            [12.0, 6 * L, -12.0, 6 * L],
            [6 * L, 4 * L**2, -6 * L, 2 * L**2],
            [-12.0, -6 * L, 12.0, -6 * L],
            [6 * L, 2 * L**2, -6 * L, 4 * L**2],
        ]
    )
    k[np.ix_([1, 2, 4, 5], [1, 2, 4, 5])] = kb
    return k


def shape_functions(xi: np.ndarray, L: float) -> np.ndarray:
    """Translation shape matrix S(xi), shape (len(xi), 2, 6), of one element.

    Row 0 is the axial displacement (linear), row 1 the transverse one (cubic
    Hermite), both in the element's local frame at xi = x/L in [0, 1].
    """
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    S = np.zeros((xi.size, 2, 6))
    S[:, 0, 0] = 1.0 - xi
    S[:, 0, 3] = xi
    S[:, 1, 1] = 1.0 - 3 * xi**2 + 2 * xi**3
    S[:, 1, 2] = L * (xi - 2 * xi**2 + xi**3)
    S[:, 1, 4] = 3 * xi**2 - 2 * xi**3
    S[:, 1, 5] = L * (-(xi**2) + xi**3)
    return S


@dataclass(frozen=True)
class MassPoints:
    """Point representation of a body's mass distribution.

    The kinetic energy of the body equals that of these points, each moving as
    ``r_k = R + A (s0_k + S_k q)``. Lumped mass: one point per node. Consistent
    mass: 4 Gauss points per element (exact for cubic shape functions). Point
    masses at nodes are extra points.

    Attributes
    ----------
    weight : ndarray, shape (p,)
        Mass of each point [kg].
    s0 : ndarray, shape (p, 2)
        Undeformed position in the body frame [m].
    S : ndarray, shape (p, 2, ndof)
        Maps the full nodal DOF vector to the point's displacement.
    """

    weight: np.ndarray
    s0: np.ndarray
    S: np.ndarray


@dataclass(frozen=True)
class Beam:
    """A straight planar beam meshed with equal Euler-Bernoulli elements.

    Parameters
    ----------
    length : float
        Undeformed length [m]; the beam runs along body x from (0, 0).
    elements : int
        Number of equal elements (nodes = elements + 1).
    section : Section
    material : Material
    mass : {"lumped", "consistent"}
        Lumped: half of each element's mass on the translations of its two
        nodes, rotations massless (as the paper). Consistent: the cubic
        Hermite consistent mass (no rotary inertia).
    point_masses : dict[int, float]
        Extra concentrated masses at nodes (node number 1..n -> mass [kg]).
    """

    length: float
    elements: int
    section: Section
    material: Material
    mass: str = "lumped"
    point_masses: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "length", check_positive("Beam", "length", self.length))
        elements = check_int("Beam", "elements", self.elements, minimum=1)
        if elements > MAX_ELEMENTS:
            raise InputError(
                f"Beam: elements = {elements} is more than flexdae's dense FE matrices "
                f"handle (at most {MAX_ELEMENTS}: {3 * (MAX_ELEMENTS + 1)} DOFs, "
                f"{8 * (3 * (MAX_ELEMENTS + 1)) ** 2 / 1e6:.0f} MB per matrix); use fewer "
                "elements (modal coordinates converge with a few tens)"
            )
        object.__setattr__(self, "elements", elements)
        check_choice("Beam", "mass", self.mass, ("lumped", "consistent"))
        if not isinstance(self.section, Section):
            raise InputError(f"Beam: section must be a Section, got {self.section!r}")
        if not isinstance(self.material, Material):
            raise InputError(f"Beam: material must be a Material, got {self.material!r}")
        if not isinstance(self.point_masses, Mapping):
            raise InputError(
                "Beam: point_masses must be a dict {node number: mass [kg]}, "
                f"got {self.point_masses!r}"
            )
        pm = {}
        for node, m in self.point_masses.items():
            ok = isinstance(node, int | np.integer) and not isinstance(node, bool | np.bool_)
            if not (ok and 1 <= node <= self.n_nodes):
                raise MeshError(f"Beam: point mass at node {node!r}: nodes are 1..{self.n_nodes}")
            pm[int(node)] = check_positive("Beam", f"point_masses[{node}]", m)
        object.__setattr__(self, "point_masses", pm)

    # -- mesh ---------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return self.elements + 1

    @property
    def ndof(self) -> int:
        return 3 * self.n_nodes

    @property
    def element_length(self) -> float:
        return self.length / self.elements

    @property
    def x(self) -> np.ndarray:
        """Undeformed node positions along body x [m], shape (n_nodes,)."""
        return np.linspace(0.0, self.length, self.n_nodes)

    @property
    def total_mass(self) -> float:
        """Beam mass plus point masses [kg]."""
        rho_a = self.material.density * self.section.area
        return rho_a * self.length + sum(self.point_masses.values())

    def dof(self, name) -> int:
        """Global index of a named DOF such as ``"3y"``."""
        return parse_dof(name, self.n_nodes)

    def element_dofs(self) -> np.ndarray:
        """Global DOF indices of each element, shape (elements, 6)."""
        e = np.arange(self.elements)[:, None]
        return 3 * e + np.arange(6)[None, :]

    # -- matrices -----------------------------------------------------------
    def stiffness(self) -> np.ndarray:
        """Assembled stiffness matrix, shape (ndof, ndof) [N/m, N, N m]."""
        ke = element_stiffness(
            self.material.youngs_modulus,
            self.section.area,
            self.section.second_moment,
            self.element_length,
        )
        return self._assemble(ke)

    def element_stiffness(self) -> np.ndarray:
        """Stiffness of one element (all elements are equal), shape (6, 6)."""
        return element_stiffness(
            self.material.youngs_modulus,
            self.section.area,
            self.section.second_moment,
            self.element_length,
        )

    def mass_matrix(self) -> np.ndarray:
        """Assembled mass matrix, shape (ndof, ndof) [kg].

        Built from the mass points, so it is the very matrix the floating-frame
        invariants use: M = sum_k w_k S_k^T S_k.
        """
        mp = self.mass_points()
        return np.einsum("k,kai,kaj->ij", mp.weight, mp.S, mp.S)

    def _assemble(self, ke: np.ndarray) -> np.ndarray:
        K = np.zeros((self.ndof, self.ndof))
        for dofs in self.element_dofs():
            K[np.ix_(dofs, dofs)] += ke
        return K

    def mass_points(self) -> MassPoints:
        """The mass distribution as weighted points (see MassPoints)."""
        rho_a = self.material.density * self.section.area
        Le, n = self.element_length, self.n_nodes
        weights, s0, S = [], [], []
        if self.mass == "lumped":
            w = np.full(n, rho_a * Le)
            w[[0, -1]] *= 0.5
            Sn = np.zeros((n, 2, self.ndof))
            Sn[np.arange(n), 0, 3 * np.arange(n)] = 1.0
            Sn[np.arange(n), 1, 3 * np.arange(n) + 1] = 1.0
            weights.append(w)
            s0.append(np.column_stack([self.x, np.zeros(n)]))
            S.append(Sn)
        else:
            Se = shape_functions(GAUSS_XI, Le)  # (4, 2, 6)
            for e, dofs in enumerate(self.element_dofs()):
                Sk = np.zeros((GAUSS_XI.size, 2, self.ndof))
                Sk[:, :, dofs] = Se
                weights.append(rho_a * Le * GAUSS_W)
                s0.append(np.column_stack([(e + GAUSS_XI) * Le, np.zeros(GAUSS_XI.size)]))
                S.append(Sk)
        for node, m in sorted(self.point_masses.items()):
            Sk = np.zeros((1, 2, self.ndof))
            Sk[0, 0, 3 * (node - 1)] = 1.0
            Sk[0, 1, 3 * (node - 1) + 1] = 1.0
            weights.append(np.array([m]))
            s0.append(np.array([[self.x[node - 1], 0.0]]))
            S.append(Sk)
        return MassPoints(np.concatenate(weights), np.vstack(s0), np.concatenate(S))

    def node_selection(self, node: int) -> np.ndarray:
        """Matrix (2, ndof) picking node ``node``'s two translations."""
        if not 1 <= node <= self.n_nodes:
            raise MeshError(f"node {node} does not exist (nodes 1..{self.n_nodes})")
        S = np.zeros((2, self.ndof))
        S[0, 3 * (node - 1)] = 1.0
        S[1, 3 * (node - 1) + 1] = 1.0
        return S


def condensation_basis(K: np.ndarray, M: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Exact static condensation of the massless DOFs.

    Splits the DOFs into those with mass (t) and the massless ones (m: rows
    and columns of M that are zero, e.g. nodal rotations under lumped mass)
    and returns T, shape (n, n_t), with ``q = T q_t``::

        T = [I ; -K_mm^-1 K_mt]   (rows re-ordered to the original DOFs)

    This is exact, not an approximation (Guyan reduction is only exact here):
    a massless DOF carries no inertia, so its equation of motion is the static
    K_mt q_t + K_mm q_m = f_m at every instant. With no load applied to the
    massless DOFs (f_m = 0; flexdae applies no nodal moments) q_m follows q_t
    through T exactly, and the reduced matrices T^T K T, T^T M T give the full
    model's frequencies and static deflections.

    Parameters
    ----------
    K, M : ndarray, shape (n, n)
        Stiffness and mass on the retained (free) DOFs.
    """
    n = K.shape[0]
    massless = np.all(np.abs(M) <= tol, axis=1) & np.all(np.abs(M) <= tol, axis=0)
    t = np.flatnonzero(~massless)
    m = np.flatnonzero(massless)
    T = np.zeros((n, t.size))
    T[t, np.arange(t.size)] = 1.0
    if m.size:
        T[np.ix_(m, np.arange(t.size))] = -np.linalg.solve(K[np.ix_(m, m)], K[np.ix_(m, t)])
    return T
