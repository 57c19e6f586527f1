"""Mode sets of structures other than a Beam: the structure protocol of
flexdae.modes.sets (issue 13, flexible bodies from any planar mesh).

Three independent structures written here, none using the library's mesh code:

- ``BeamAdapter``: a flexdae Beam behind the protocol (its mass points as a
  diagonal "mesh"). Every mode kind through the protocol must equal the Beam
  path to 1e-10, which shows that the protocol path is the same computation;
  with sparse matrices on 170 elements it checks the sparse path (SuperLU,
  shift-invert eigsh, massless lumped rotations) against the dense one.
- ``Lattice``: a planar truss of point masses on a rectangular grid, every cell
  braced by both diagonals (axial springs EA / l), with named corner points
  "A" (0, 0), "B" (right, bottom), "C" (right, top), "D" (left, top) like the
  interpolation points of a continuum model; the other nodes' DOFs are "17x",
  "17y". With sparse K, M and more than 500 DOFs it takes the sparse path,
  compared with the same lattice handed over dense.
- ``Lattice(..., springs="zero-length")`` with one row: a fixed-fixed chain of
  equal masses m joined by zero-length springs of stiffness kx (x) and ky (y).
  Each direction is a chain with K = k tridiag(-1, 2, -1) on its n moving
  masses, whose eigenvectors are sin(j l pi / (n + 1)), l = 1..n, with
  eigenvalues k (2 - 2 cos(j pi / (n + 1))): w_j = 2 sqrt(k / m)
  sin(j pi / (2 (n + 1))) (Lagrange's loaded string); its static modes are
  piecewise linear.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.sparse as sp

from flexdae.errors import MeshError, ModeSetError
from flexdae.fem.beam import Beam, Material, Section, dof_name
from flexdae.modes.sets import Invariants, craig_bampton, mode_set

# the paper's connecting rod (tests/test_modes.py)
L = 0.3048  # [m]
SECTION = Section.circle(6.35e-3)
MATERIAL = Material(2.0e11, 7.562e-2 / (L * SECTION.area))
MASSES = ["lumped", "consistent"]
INVARIANTS = ("mass", "c0", "J0", "C", "c_sq", "b0", "G", "M_ff")


# ---------------------------------------------------------------------------
# The structures
# ---------------------------------------------------------------------------
class BeamAdapter:
    """A Beam behind the structure protocol; its mass points are the "mesh"
    (diagonal mesh mass, T = the points' rows S), so the invariants of
    ``Invariants.from_mass_matrix`` are the Beam's point sums."""

    def __init__(self, beam: Beam, sparse: bool = False):
        self.beam, self.sparse = beam, sparse
        self.ndof, self.mass = beam.ndof, beam.mass
        self._points = beam.mass_points()
        self._K, self._M = beam.stiffness(), beam.mass_matrix()  # once: M is an einsum

    def dof(self, name) -> int:
        try:
            return self.beam.dof(name)
        except MeshError as e:
            raise ModeSetError(str(e)) from None

    def dof_name(self, i: int) -> str:
        return dof_name(i)

    def _as(self, A):
        return sp.csr_array(A) if self.sparse else A

    def stiffness(self):
        return self._as(self._K)

    def mass_matrix(self):
        return self._as(self._M)

    def rigid_modes(self) -> np.ndarray:
        R = np.zeros((self.ndof, 3))
        R[0::3, 0] = 1.0
        R[1::3, 1] = 1.0
        R[1::3, 2] = self.beam.x  # u_y = x theta (y = 0 on the axis), r = theta
        R[2::3, 2] = 1.0
        return R

    def mesh_mass(self):
        return sp.diags_array(np.repeat(self._points.weight, 2))

    def mesh_positions(self) -> np.ndarray:
        return self._points.s0.ravel()

    @property
    def T(self):
        return sp.csr_array(self._points.S.reshape(-1, self.ndof))

    def point_rows(self, node: int):
        return np.array([self.beam.x[node - 1], 0.0]), self.beam.node_selection(node)


class Lattice:
    """Point masses on an nx x ny grid (spacing a, b [m]), DOFs interleaved
    [u_1x, u_1y, u_2x, ...] (nodes numbered row by row from (0, 0)).

    springs="truss": axial springs EA / l [N/m] along every horizontal and
    vertical edge and both diagonals of every cell (rigid, no mechanism).
    springs="grid": the same without diagonals, which has shear mechanisms.
    springs="zero-length": zero-length springs diag(kx, ky) [N/m] between
    horizontal neighbours only (the chains of the module docstring).
    Masses: ``masses`` [kg], one per node or a scalar (lumped, diagonal M).
    """

    def __init__(
        self,
        nx: int,
        ny: int,
        a: float = 0.1,
        b: float = 0.13,
        *,
        springs: str = "truss",
        EA: float = 1.0e6,
        kx: float = 1.0e4,
        ky: float = 3.7e3,
        masses=None,
        sparse: bool = True,
    ):
        self.nx, self.ny, self.sparse = nx, ny, sparse
        n = nx * ny
        self.ndof, self.mass = 2 * n, "lumped"
        i, j = np.meshgrid(np.arange(nx), np.arange(ny))
        self.xy = np.column_stack([i.ravel() * a, j.ravel() * b])  # node k = j nx + i
        node = np.arange(n).reshape(ny, nx)
        self.corners = {"A": 0, "B": nx - 1, "C": n - 1, "D": n - nx}
        self._corner_of = {k: c for c, k in self.corners.items()}
        if masses is None:  # unequal masses: no symmetry, no repeated frequencies
            masses = 0.02 * (1.0 + 0.3 * np.sin(1.7 * np.arange(n)))
        self.m = np.broadcast_to(np.asarray(masses, float), (n,)).copy()
        rows, cols, vals = [], [], []
        pairs = [(node[:, :-1], node[:, 1:])]
        if springs in ("truss", "grid"):
            pairs.append((node[:-1, :], node[1:, :]))
        if springs == "truss":
            pairs += [(node[:-1, :-1], node[1:, 1:]), (node[:-1, 1:], node[1:, :-1])]
        for p, q in pairs:
            for e1, e2 in zip(p.ravel(), q.ravel(), strict=True):
                d = self.xy[e2] - self.xy[e1]
                if springs == "zero-length":
                    k = np.diag([kx, ky])
                else:
                    length = np.hypot(*d)
                    k = EA / length * np.outer(d, d) / length**2
                ke = np.block([[k, -k], [-k, k]])
                dofs = [2 * e1, 2 * e1 + 1, 2 * e2, 2 * e2 + 1]
                rows += np.repeat(dofs, 4).tolist()
                cols += np.tile(dofs, 4).tolist()
                vals += ke.ravel().tolist()
        self._K = sp.csr_array(sp.coo_array((vals, (rows, cols)), shape=(self.ndof,) * 2))
        self._M = sp.diags_array(np.repeat(self.m, 2)).tocsr()

    def dof(self, name) -> int:
        m = re.fullmatch(r"([A-D])\.([xy])|(\d+)([xy])", str(name))
        if not m:
            raise ModeSetError(f"Lattice: DOF {name!r} does not exist (corners A..D: 'A.x')")
        if m.group(1):
            k, c = self.corners[m.group(1)], m.group(2)
        else:
            k, c = int(m.group(3)) - 1, m.group(4)
            if not 0 <= k < self.nx * self.ny or k in self._corner_of:
                raise ModeSetError(f"Lattice: DOF {name!r} does not exist")
        return 2 * k + (c == "y")

    def dof_name(self, i: int) -> str:
        k, c = divmod(i, 2)
        c = "xy"[c]
        return f"{self._corner_of[k]}.{c}" if k in self._corner_of else f"{k + 1}{c}"

    def stiffness(self):
        return self._K if self.sparse else self._K.toarray()

    def mass_matrix(self):
        return self._M if self.sparse else self._M.toarray()

    def rigid_modes(self) -> np.ndarray:
        R = np.zeros((self.ndof, 3))
        R[0::2, 0] = 1.0
        R[1::2, 1] = 1.0
        R[0::2, 2], R[1::2, 2] = -self.xy[:, 1], self.xy[:, 0]
        return R

    def mesh_mass(self):
        return self._M

    def mesh_positions(self) -> np.ndarray:
        return self.xy.ravel()

    @property
    def T(self):
        return sp.eye_array(self.ndof, format="csr")

    def point_rows(self, where):
        k = self.corners[where] if where in self.corners else int(where) - 1
        S = sp.csr_array(([1.0, 1.0], ([0, 1], [2 * k, 2 * k + 1])), shape=(2, self.ndof))
        return self.xy[k], S


def close(a, b, rtol):
    """Equal to rtol relative to the larger magnitude of b (entries near zero in
    a static mode are round-off of its large ones)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    np.testing.assert_allclose(a, b, rtol=rtol, atol=rtol * max(np.abs(b).max(initial=0), 1e-300))


def in_order(ms, labels):
    """The set ``ms`` with its coordinates permuted to the order of ``labels``."""
    from dataclasses import replace

    idx = [ms.labels.index(lab) for lab in labels]
    ix = np.ix_(idx, idx)
    inv = ms.invariants
    inv = replace(
        inv, C=inv.C[:, idx], c_sq=inv.c_sq[idx], b0=inv.b0[idx], G=inv.G[ix], M_ff=inv.M_ff[ix]
    )
    return replace(
        ms, Psi=ms.Psi[:, idx], labels=tuple(labels), K=ms.K[ix], M=ms.M[ix], invariants=inv
    )


def same_set(ms, ref, rtol, frequency_rtol=None, mode_rtol=None):
    """Two ModeSets are the same basis, reduced model and invariants.

    Normal-mode columns (labels N1, N2, ...) are compared to ``mode_rtol``
    (default ``rtol``) and up to sign: the sign convention (largest entry
    positive) is the same on every path, but the two ends of a symmetric mode
    tie to round-off, so either may be largest; K, M and the invariants are
    compared with the same column signs. The invariants are compared on their
    physical scales (mass, its radius of gyration r and the largest shape
    entry p: C ~ mass p, c_sq and b0 ~ mass r p, G and M_ff ~ mass p^2), since
    some vanish by symmetry (b0 of a symmetric mode) up to round-off, to the
    looser of the two tolerances when the set has normal modes.
    """
    assert ms.labels == ref.labels and ms.fixed == ref.fixed
    normal = np.array([lab.startswith("N") for lab in ms.labels])
    sign = np.where(normal & (np.sum(ms.Psi * ref.Psi, axis=0) < 0), -1.0, 1.0)
    outer = np.outer(sign, sign)
    close(ms.Psi[:, ~normal], ref.Psi[:, ~normal], rtol)
    close(ms.Psi[:, normal] * sign[normal], ref.Psi[:, normal], mode_rtol or rtol)
    close(ms.K * outer, ref.K, rtol)
    close(ms.M * outer, ref.M, rtol)
    close(ms.frequencies, ref.frequencies, frequency_rtol or rtol)
    a, b = ms.invariants, ref.invariants
    tol = max(rtol, mode_rtol or rtol) if normal.any() else rtol
    mass, r, pmax = b.mass, np.sqrt(b.J0 / b.mass), np.abs(ref.Psi).max()
    pairs = [
        (a.mass, b.mass, mass),
        (a.c0, b.c0, mass * r),
        (a.J0, b.J0, mass * r**2),
        (a.C * sign, b.C, mass * pmax),
        (a.c_sq * sign, b.c_sq, mass * r * pmax),
        (a.b0 * sign, b.b0, mass * r * pmax),
        (a.G * outer, b.G, mass * pmax**2),
        (a.M_ff * outer, b.M_ff, mass * pmax**2),
    ]
    for got, want, scale in pairs:
        np.testing.assert_allclose(got, want, rtol=tol, atol=tol * scale)


BOX = ["A.x", "A.y", "B.y"]  # the lattice's "simply supported" frame: A fixed, B on a roller


# ---------------------------------------------------------------------------
# The protocol path is the Beam path
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mass", MASSES)
@pytest.mark.parametrize(
    "spec", ["2N", "1N1C(2y)", "1N1A(2y)", "3N1C(2y)", "1A(2y)", "1C(2y)", "2N1RA(3y)1RC(4x)"]
)
def test_beam_adapter_equals_beam(spec, mass):
    """Same DOFs, same matrices, same dense path: every mode kind equal to 1e-10
    (round-off only; the invariants come from the mesh mass matrix instead of
    the point sums). A structure names its static modes' DOFs (no "2y" default)."""
    beam = Beam(L, 8, SECTION, MATERIAL, mass=mass, point_masses={3: 0.01})
    ref = mode_set(beam, spec, reference=["1x", "1y", "9y"])
    ms = mode_set(BeamAdapter(beam), spec, reference=["1x", "1y", "9y"])
    same_set(ms, ref, 1e-10)
    assert ref.beam is beam and ref.structure is beam


@pytest.mark.parametrize("mass", MASSES)
def test_beam_adapter_nodal_and_craig_bampton(mass):
    """ "Nodal" through the protocol is the identity on the free DOFs (a lumped
    beam's rotations stay massless coordinates, as the Beam's
    rotations="coordinates"); Craig-Bampton with the far end as interface."""
    beam = Beam(L, 6, SECTION, MATERIAL, mass=mass)
    ada = BeamAdapter(beam)
    ref = mode_set(beam, "Nodal", reference=["1x", "1y", "7y"], rotations="coordinates")
    nodal = mode_set(ada, "Nodal", reference=["1x", "1y", "7y"])
    assert sorted(nodal.labels) == sorted(ref.labels)  # the same DOFs, banded order
    same_set(in_order(nodal, ref.labels), ref, 1e-10)
    cant = ["1x", "1y", "1r"]
    ref = craig_bampton(beam, ["7x", "7y"], 2, reference=cant)
    same_set(craig_bampton(ada, ["7x", "7y"], 2, reference=cant), ref, 1e-10)
    # a body point: the node's reference position and its rows of Psi
    ms = mode_set(ada, "2N1C(7x)", reference=cant)
    s0, E = ms.point_matrix(4)
    np.testing.assert_array_equal(s0, [beam.x[3], 0.0])
    np.testing.assert_array_equal(E, ms.Psi[[9, 10]])
    ref = mode_set(beam, "2N1C(7x)", reference=cant)
    np.testing.assert_array_equal(ref.point_matrix(4)[1], ref.node_matrix(4))


@pytest.mark.parametrize("mass", MASSES)
def test_sparse_beam_adapter_equals_dense_beam(mass):
    """170 elements (513 DOFs) with sparse K, M: SuperLU static modes and
    shift-invert eigsh (through the lumped beam's massless rotations, which
    the dense path condenses out) against the Beam's dense inverse and eigh.

    cond(K_ff) = 4.5e10 here (axial against bending stiffness on a fine
    mesh), so the two solvers' round-off differs far above eps: frequencies
    of "3N" to 1e-8 (measured 9e-10), the plain attachment and constraint
    modes to 1e-7 (measured 6e-9), normal and residual-constraint shapes and
    the reduced frequencies of "2N1C" to 1e-6 and 1e-7 (measured 1.9e-7 and
    2.1e-8). The residual attachment mode is a small difference (1.5e-5 of
    the attachment mode), where the dense inverse's error shows: its M-
    orthogonality to N1 (Craig eq. 19.38: exactly 0) is 7e-5 on the dense
    path and 4e-9 on the sparse one, asserted below 1e-7."""
    beam = Beam(L, 170, SECTION, MATERIAL, mass=mass)
    ada = BeamAdapter(beam, sparse=True)
    ref_dofs = ["1x", "1y", "171y"]
    for spec in ("1A(86y)", "1C(86y)"):
        ms, ref = mode_set(ada, spec, reference=ref_dofs), mode_set(beam, spec, reference=ref_dofs)
        same_set(ms, ref, 1e-7)
    ms, ref = mode_set(ada, "3N", reference=ref_dofs), mode_set(beam, "3N", reference=ref_dofs)
    same_set(ms, ref, 1e-6, frequency_rtol=1e-8)
    ms = mode_set(ada, "2N1C(86y)", reference=ref_dofs)
    same_set(ms, mode_set(beam, "2N1C(86y)", reference=ref_dofs), 1e-6, frequency_rtol=1e-7)
    phi, ra = mode_set(ada, "1N1A(86y)", reference=ref_dofs).Psi.T
    M = beam.mass_matrix()
    assert abs(phi @ M @ ra) / np.sqrt(ra @ M @ ra) < 1e-7


# ---------------------------------------------------------------------------
# The sparse path: a lattice of 660 and 3000 DOFs
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def lattices():
    """The same 30 x 11 truss lattice (660 DOFs), sparse and dense."""
    return Lattice(30, 11, sparse=True), Lattice(30, 11, sparse=False)


@pytest.mark.parametrize(
    "spec",
    ["6N", "1A(C.y)", "2C(C.x,D.y)", "2N1RA(D.y)", "3N2C(C.x,D.y)", "2N1C(200y)1A(C.x)"],
)
def test_sparse_lattice_equals_dense(lattices, spec):
    """SuperLU + eigsh (sparse K, M on 660 DOFs) against dense inv + eigh on the
    same lattice: frequencies to 1e-8 relative, static and normal modes and
    everything else to 1e-10 (measured at most 6e-13: the lattice is well
    conditioned, cond(K_ff) = 1.0e4, and its lowest w^2 are 20 % or more
    apart, so the eigenvectors are accurate to round-off). The normal modes
    are M-orthonormal to 1e-12."""
    sparse, dense = lattices
    ms = mode_set(sparse, spec, reference=BOX)
    ref = mode_set(dense, spec, reference=BOX)
    same_set(ms, ref, 1e-10, frequency_rtol=1e-8)
    phi = ms.Psi[:, [lab.startswith("N") for lab in ms.labels]]
    M = sparse.mass_matrix()
    np.testing.assert_allclose(phi.T @ (M @ phi), np.eye(phi.shape[1]), atol=1e-12)


def test_sparse_lattice_nodal_and_craig_bampton(lattices):
    """ "Nodal" (the identity on the 657 free DOFs, dense reduced matrices) and
    Craig-Bampton with the two top corners as interface: sparse = dense to
    1e-10 (measured 0 and 3e-14)."""
    sparse, dense = lattices
    same_set(
        mode_set(sparse, "Nodal", reference=BOX), mode_set(dense, "Nodal", reference=BOX), 1e-10
    )
    iface = ["C.x", "C.y", "D.x", "D.y"]
    ms = craig_bampton(sparse, iface, 3, reference=BOX)
    ref = craig_bampton(dense, iface, 3, reference=BOX)
    same_set(ms, ref, 1e-10, frequency_rtol=1e-8)
    assert ms.labels == ("N1", "N2", "N3", "C(C.x)", "C(C.y)", "C(D.x)", "C(D.y)")


def test_lattice_of_3000_dofs():
    """A 60 x 25 lattice (3000 DOFs) builds a "4N2C" set on the sparse path:
    the normal modes give Phi^T K Phi = diag(w^2), ascending (1e-9); the
    residual constraint modes are the plain ones ("2C", unit at their DOF,
    zero at the other) M-orthogonalised against them, C - Phi Phi^T M C
    (1e-10); the invariants' mass is the lattice's (1e-12)."""
    lat = Lattice(60, 25)
    ms = mode_set(lat, "4N2C(C.y,D.x)", reference=BOX)
    phi, w2 = ms.Psi[:, :4], np.diag(ms.K[:4, :4])
    close(ms.K[:4, :4], np.diag(w2), 1e-9)
    assert np.all(np.diff(w2) > 0)
    C = mode_set(lat, "2C(C.y,D.x)", reference=BOX).Psi
    close(C[[lat.dof("C.y"), lat.dof("D.x")]], np.eye(2), 1e-15)
    close(ms.Psi[:, 4:], C - phi @ (phi.T @ (lat.mass_matrix() @ C)), 1e-10)
    assert ms.invariants.mass == pytest.approx(lat.m.sum(), rel=1e-12)


# ---------------------------------------------------------------------------
# Closed forms: the fixed-fixed spring-mass chain
# ---------------------------------------------------------------------------
N_CHAIN = 402  # nodes: A, 400 moving masses, B (804 DOFs, sparse path)
M_CHAIN, KX, KY = 0.05, 1.0e4, 3.7e3  # [kg], [N/m]


@pytest.fixture(scope="module")
def chain():
    return Lattice(N_CHAIN, 1, springs="zero-length", kx=KX, ky=KY, masses=M_CHAIN)


def test_chain_frequencies_closed_form(chain):
    """The 8 lowest w of the chain held at both ends are the lowest of
    2 sqrt(k / m) sin(j pi / (2 (n + 1))), k = kx and k = ky, n = 400
    (module docstring), to 1e-12 (measured 8e-16)."""
    n = N_CHAIN - 2
    j = np.arange(1, 9)
    exact = np.sort(
        np.concatenate(
            [2 * np.sqrt(k / M_CHAIN) * np.sin(j * np.pi / (2 * (n + 1))) for k in (KX, KY)]
        )
    )[:8]
    ends = ["A.x", "A.y", "B.x", "B.y"]
    ms = mode_set(chain, "8N", reference=ends)
    np.testing.assert_allclose(ms.frequencies, exact, rtol=1e-12)
    # the reduced model of mass-normalised modes: M = I, K = diag(w^2)
    np.testing.assert_allclose(ms.M, np.eye(8), atol=1e-12)
    close(ms.K, np.diag(exact**2), 1e-10)


def test_chain_static_modes_closed_form(chain):
    """Unit x force at node i of a fixed-fixed chain of s = n + 1 springs kx:
    u_l = l (s - i) / (kx s) left of it, i (s - l) / (kx s) right (l counted
    from A); the constraint mode at node i with both ends held is the
    piecewise-linear interpolant l / i, (s - l) / (s - i) (the same shape, so
    they are two sets). Both to 1e-12 (measured 3e-14)."""
    s, i = N_CHAIN - 1, 150
    ends = ["A.x", "A.y", "B.x", "B.y"]
    l_ = np.arange(N_CHAIN)
    attach = mode_set(chain, f"1A({i + 1}x)", reference=ends)
    constraint = mode_set(chain, f"1C({i + 1}x)", reference=ends)
    close(attach.Psi[0::2, 0], np.where(l_ <= i, l_ * (s - i), i * (s - l_)) / (KX * s), 1e-12)
    close(constraint.Psi[0::2, 0], np.where(l_ <= i, l_ / i, (s - l_) / (s - i)), 1e-12)
    for ms in (attach, constraint):
        assert np.abs(ms.Psi[1::2]).max() == 0.0  # x and y decouple
    assert (attach.labels, constraint.labels) == ((f"A({i + 1}x)",), (f"C({i + 1}x)",))


# ---------------------------------------------------------------------------
# Invariants from a mesh mass matrix
# ---------------------------------------------------------------------------
def test_invariants_from_lumped_mass_matrix_equal_point_sums():
    """A diagonal mesh mass matrix is a point cloud: from_mass_matrix equals
    from_points on 40 random points and 5 random shapes to 1e-12."""
    rng = np.random.default_rng(7)
    w, s0, E = rng.uniform(0.1, 1, 40), rng.normal(size=(40, 2)), rng.normal(size=(40, 2, 5))
    ref = Invariants.from_points(w, s0, E)
    inv = Invariants.from_mass_matrix(sp.diags_array(np.repeat(w, 2)), s0.ravel(), E.reshape(80, 5))
    for f in INVARIANTS:
        close(getattr(inv, f), getattr(ref, f), 1e-12)


def test_invariants_from_consistent_triangle_mass_equal_quadrature():
    """Linear triangles (a 4 x 3 grid of rectangles cut in two, the inner nodes moved
    sideways; thickness t, density
    rho): the closed-form consistent mass rho t A / 12 [[2,1,1],[1,2,1],[1,1,2]]
    (x) I2 (Zienkiewicz & Taylor, vol. 1, eq. 16.41) in from_mass_matrix equals
    from_points over each element's 3-point rule (barycentric (2/3, 1/6, 1/6),
    weights A / 3, exact for the quadratic integrands) to 1e-12; the mass is
    rho t times the rectangle's area."""
    rho, t = 7800.0, 0.01
    nx, ny, h = 5, 4, 0.05
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    xy = np.column_stack([i.ravel() * h, j.ravel() * h * 1.3]) + [0.2, -0.1]
    inner = (i.ravel() % (nx - 1) != 0) & (j.ravel() % (ny - 1) != 0)
    xy[inner, 0] += 0.01 * np.sin(3 * np.arange(inner.sum()))  # distorted inside
    node = np.arange(nx * ny).reshape(ny, nx)
    tris = []
    for r in range(ny - 1):
        for c in range(nx - 1):
            a, b, d, e = node[r, c], node[r, c + 1], node[r + 1, c + 1], node[r + 1, c]
            tris += [(a, b, d), (a, d, e)]
    n2 = 2 * nx * ny
    Psi = np.random.default_rng(3).normal(size=(n2, 4))
    M = np.zeros((n2, n2))
    weights, s0, E = [], [], []
    for tri in tris:
        X = xy[list(tri)]
        (dx1, dy1), (dx2, dy2) = X[1] - X[0], X[2] - X[0]
        area = 0.5 * abs(dx1 * dy2 - dy1 * dx2)
        me = rho * t * area / 12 * (np.ones((3, 3)) + np.eye(3))
        dofs = np.ravel([[2 * k, 2 * k + 1] for k in tri])
        M[np.ix_(dofs, dofs)] += np.kron(me, np.eye(2))
        for g in range(3):
            N = np.full(3, 1 / 6)
            N[g] = 2 / 3
            weights.append(rho * t * area / 3)
            s0.append(N @ X)
            E.append(np.einsum("a,ajm->jm", N, Psi[dofs].reshape(3, 2, -1)))
    ref = Invariants.from_points(np.array(weights), np.array(s0), np.array(E))
    inv = Invariants.from_mass_matrix(sp.csr_array(M), xy.ravel(), Psi)
    for f in INVARIANTS:
        close(getattr(inv, f), getattr(ref, f), 1e-12)
    assert inv.mass == pytest.approx(rho * t * (nx - 1) * h * (ny - 1) * h * 1.3, rel=1e-12)


# ---------------------------------------------------------------------------
# Errors name the structure's DOFs
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("spec", "kwargs", "message"),
    [
        (
            "2N",
            {},
            "reference conditions 'simply-supported' names beam nodes (node 1 and node n): "
            "a structure (Lattice) is not a beam; give an explicit list of DOF names like "
            "['A.x', 'A.y', 'B.y'] (its DOFs are A.x, A.y, 2x, ..., C.y)",
        ),
        ("2N", {"reference": "cantilever"}, "'cantilever' names beam nodes"),
        ("2N1F", {"reference": BOX}, "mode set '2N1F': foreshortening shapes (F) are beam-only"),
        (
            "1N1A(A.y)",
            {"reference": BOX},
            "attachment mode at DOF A.y: that DOF is held by the reference conditions "
            "(A.x, A.y, B.y)",
        ),
        ("1C(B.y)", {"reference": BOX}, "constraint mode at DOF B.y: that DOF is held"),
        (
            "1N",
            {"reference": ["A.x", "A.y"]},
            "reference conditions (A.x, A.y) leave the structure (Lattice) free to move as a "
            "rigid body (rotation)",
        ),
        ("1A(Z.y)", {"reference": BOX}, "Lattice: DOF 'Z.y' does not exist"),
        ("1N", {"reference": ["A.x", "A.q", "B.y"]}, "Lattice: DOF 'A.q' does not exist"),
        ("1N1C", {"reference": BOX}, "mode set '1N1C': name the DOFs of the constraint modes"),
        (
            "700N",
            {"reference": BOX},
            "700 normal modes asked for, but the structure (Lattice) has only 657 DOFs with mass",
        ),
    ],
)
@pytest.mark.parametrize("sparse", [True, False])
def test_structure_errors_name_its_dofs(lattices, spec, kwargs, message, sparse):
    """Errors quote the set string and the structure's own DOF names (STYLE.md,
    convention 5), on the sparse and the dense path alike (the 660-DOF lattice)."""
    lat = lattices[0 if sparse else 1]
    with pytest.raises(ModeSetError, match=re.escape(message)):
        mode_set(lat, spec, **kwargs)


@pytest.mark.parametrize("sparse", [True, False])
def test_mechanism_is_refused_by_static_modes(sparse):
    """Without diagonals the 30 x 11 grid shears freely (a mechanism the three
    held DOFs do not remove): K on the free DOFs is singular, and attachment
    and constraint modes are refused on the sparse (SuperLU / condition
    estimate) and dense (cond) paths alike."""
    grid = Lattice(30, 11, springs="grid", sparse=sparse)
    for spec in ("1A(C.y)", "1C(C.y)"):
        with pytest.raises(ModeSetError, match=r"not singular|singular K_ii") as info:
            mode_set(grid, spec, reference=BOX)
        assert "C.y" in str(info.value) or "A.x, A.y, B.y" in str(info.value)


def test_mesh_mode_set_has_no_beam(lattices):
    """A mesh body's set answers .structure and .point_matrix, and .beam
    raises naming it."""
    lat = lattices[0]
    ms = mode_set(lat, "2N", reference=BOX)
    assert ms.structure is lat
    s0, E = ms.point_matrix("C")
    np.testing.assert_array_equal(s0, lat.xy[lat.corners["C"]])
    np.testing.assert_array_equal(E, ms.Psi[[lat.dof("C.x"), lat.dof("C.y")]])
    with pytest.raises(ModeSetError, match="mode set '2N' is a mesh body, it has no beam"):
        _ = ms.beam


def test_not_a_structure_names_what_is_missing():
    """An object without the protocol is refused naming the missing parts."""

    class Half:
        ndof = 4

    with pytest.raises(
        ModeSetError,
        match=r"craig_bampton: structure must be a flexdae.Beam or an object providing",
    ):
        craig_bampton(Half(), ["A.x"], 1)
    with pytest.raises(ModeSetError, match=r"missing mass, dof, dof_name"):
        mode_set(Half(), "1N")


def test_small_sparse_structure_takes_the_dense_path():
    """A sparse structure of at most SPARSE_MIN_DOFS (500) DOFs is densified and
    takes the dense path: a 12 x 12 lattice (288 DOFs) handed over sparse gives
    bit for bit the basis of the same lattice handed over dense (the reduced
    matrices Psi^T K Psi use the sparse product: equal to round-off, 1e-12)."""
    ms = mode_set(Lattice(12, 12, sparse=True), "3N1C(C.y)1A(D.x)", reference=BOX)
    ref = mode_set(Lattice(12, 12, sparse=False), "3N1C(C.y)1A(D.x)", reference=BOX)
    np.testing.assert_array_equal(ms.Psi, ref.Psi)
    same_set(ms, ref, 1e-12)


def test_the_sparse_singularity_test_is_blind_to_the_dofs_scale():
    """A well-conditioned SPD matrix with one DOF in other units (scaled by 1e8, as
    an interpolation point's DOF sums many nodes') has an unscaled 1-norm
    condition number above the 1e14 limit, but it is not singular: the sparse
    path's test runs on the Jacobi-scaled matrix and accepts it (before the fix a
    properly supported 94k-DOF strip with an RBE3 load point was refused at an
    estimate of 3.0e14); a matrix with a true null vector is still refused."""
    from flexdae.modes.linalg import _factorise

    n = 50
    K = sp.diags([-np.ones(n - 1), 2.5 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tocsc()
    D = sp.diags(np.r_[np.ones(n - 1), 1e8])
    Kd = sp.csc_array(D @ K @ D)
    assert np.linalg.cond(Kd.toarray(), 1) > 1e14
    fail = lambda cond: ModeSetError(f"singular, cond {cond:.1e}")  # noqa: E731
    lu = _factorise(Kd, fail)
    np.testing.assert_allclose(Kd @ lu.solve(np.ones(n)), np.ones(n), rtol=1e-6)
    main = np.r_[1.0, 2 * np.ones(n - 2), 1.0]  # a free chain: K @ ones = 0
    free = sp.diags([-np.ones(n - 1), main, -np.ones(n - 1)], [-1, 0, 1])
    with pytest.raises(ModeSetError, match="singular"):
        _factorise(sp.csc_array(free), fail)
