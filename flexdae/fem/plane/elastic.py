"""Plane elasticity on a ``PlaneMesh``: ``PlaneElastic``, its stiffness, mass and stresses.

Nodes are indexed 0..n-1 in the arrays; DOF names elsewhere in flexdae use node
numbers 1..n (``"17x"`` is node index 16). The DOF vector is interleaved per
node: ``u = [u_0x, u_0y, u_1x, u_1y, ...]``, ``ndof = 2 n_nodes``. The
matrices are assembled with scikit-fem, imported when first needed.
"""

from __future__ import annotations

import logging
from dataclasses import KW_ONLY, dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from flexdae.errors import InputError, MeshError, check_choice, check_positive
from flexdae.fem.beam import Material
from flexdae.fem.plane.mesh import _INTORDER, PlaneMesh, _skfem

log = logging.getLogger(__name__)

# plane stress: in-plane size (bounding-box diagonal) over thickness outside this
# range is reported (a mesh in mm read as m: a 350 mm plate 5 mm thick gives 7e4)
_ASPECT = (1.0, 5e3)


@dataclass(frozen=True, eq=False, repr=False)
class PlaneElastic:
    """Plane-stress or plane-strain linear elasticity on a PlaneMesh.

    Parameters
    ----------
    mesh : PlaneMesh
    material : Material
        With ``poissons_ratio`` set.
    thickness : float
        Out-of-plane thickness t [m] (plane strain: the length the matrices
        are per; use 1 for per-metre values).
    plane : {"stress", "strain"}
        Plane stress (thin plate, sigma_zz = 0) or plane strain (eps_zz = 0).
    mass : {"consistent", "lumped"}
        Consistent rho t int N^T N, or diagonal: row sums for linear cells,
        HRZ for quadratic ones (Hinton, Rock and Zienkiewicz 1976: each
        cell's diagonal scaled to the cell's mass; row sums of quadratic
        triangles are zero at the corners).

    Notes
    -----
    DOFs are interleaved per node, ``[u_0x, u_0y, u_1x, u_1y, ...]``. Stiffness
    (skfem.models.elasticity.linear_elasticity)::

        K = t int eps(v) : C eps(u) dA,  C eps = 2 mu eps + lambda tr(eps) I

    with mu = E / (2 (1 + nu)) and lambda = E nu / ((1 + nu)(1 - 2 nu)) in plane
    strain, lambda* = 2 lambda mu / (lambda + 2 mu) = E nu / (1 - nu^2) in plane
    stress.
    """

    mesh: PlaneMesh
    material: Material
    thickness: float
    _: KW_ONLY
    plane: str = "stress"
    mass: str = "consistent"

    def __post_init__(self):
        if not isinstance(self.mesh, PlaneMesh):
            raise InputError(f"PlaneElastic: mesh must be a PlaneMesh, got {self.mesh!r}")
        if not isinstance(self.material, Material):
            raise InputError(f"PlaneElastic: material must be a Material, got {self.material!r}")
        if self.material.poissons_ratio is None:
            raise InputError(
                f"PlaneElastic on mesh {self.mesh.name!r}: material.poissons_ratio is None; "
                "a continuum needs it, e.g. Material(2.1e11, 7850.0, poissons_ratio=0.3)"
            )
        object.__setattr__(
            self, "thickness", check_positive("PlaneElastic", "thickness", self.thickness)
        )
        check_choice("PlaneElastic", "plane", self.plane, ("stress", "strain"))
        check_choice("PlaneElastic", "mass", self.mass, ("consistent", "lumped"))
        if self.plane == "stress":
            self._check_proportions()

    def _check_proportions(self) -> None:
        """Log a warning when the plate's in-plane size over its thickness is outside
        ``_ASPECT``: a mesh drawn in mm and read as metres (or a thickness in mm)."""
        size, t = self.mesh.size_scale, self.thickness
        ratio = size / t
        if _ASPECT[0] <= ratio <= _ASPECT[1]:
            return
        mass = self.material.density * t * float(np.sum(self._basis.dx))
        if ratio > _ASPECT[1]:
            hint = (
                "was the mesh drawn in mm? read it with read_mesh(path, unit='mm') or "
                "scale it with mesh.scaled(1e-3)"
            )
        else:
            hint = "plane stress is for thin plates; is the thickness in mm instead of m?"
        log.warning(
            "PlaneElastic on mesh %r: the mesh is %.3g m across and %.3g m thick (ratio "
            "%.3g, plausible %g..%g), a plate of %.4g kg; %s",
            self.mesh.name,
            size,
            t,
            ratio,
            *_ASPECT,
            mass,
            hint,
        )

    def __repr__(self) -> str:
        return (
            f"PlaneElastic({self.mesh!r}, plane {self.plane}, {self.mass} mass, "
            f"thickness {self.thickness:g} m)"
        )

    # -- sizes ---------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return self.mesh.n_nodes

    @property
    def ndof(self) -> int:
        return 2 * self.mesh.n_nodes

    @property
    def area(self) -> float:
        """Area of the mesh [m^2] (integrated with the cells' quadrature)."""
        return float(np.sum(self._basis.dx))

    @property
    def total_mass(self) -> float:
        """rho t area [kg]."""
        return self.material.density * self.thickness * self.area

    @property
    def lame(self) -> tuple[float, float]:
        """(lambda, mu) [Pa] of the plane problem (lambda* in plane stress)."""
        E, nu = self.material.youngs_modulus, self.material.poissons_ratio
        lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
        mu = E / (2.0 * (1.0 + nu))
        if self.plane == "stress":
            lam = 2.0 * lam * mu / (lam + 2.0 * mu)
        return lam, mu

    def positions(self) -> np.ndarray:
        """Interleaved undeformed node coordinates [x_0, y_0, x_1, ...], shape (ndof,) [m]."""
        return self.mesh.points.ravel().copy()

    # -- scikit-fem plumbing ---------------------------------------------------
    @cached_property
    def _skmesh(self):
        return self.mesh.to_skfem()

    @cached_property
    def _basis(self):
        skfem = _skfem()
        smesh, elem = self._skmesh
        return skfem.Basis(smesh, elem, intorder=_INTORDER[self.mesh.cell_type])

    @cached_property
    def _perm(self) -> np.ndarray:
        """perm[i] = scikit-fem DOF of interleaved DOF i (2 node + component)."""
        ed = self._basis.element_dofs  # (2 nodes_per_cell, n_cells), local (node, comp)
        cells = self.mesh.cells
        mine = (2 * cells[:, :, None] + np.arange(2)[None, None, :]).reshape(cells.shape[0], -1)
        perm = np.full(self.ndof, -1, dtype=np.int64)
        perm[mine.ravel()] = ed.T.ravel()
        check = np.full(self.ndof, -1, dtype=np.int64)
        check[ed.T.ravel()] = mine.ravel()
        if np.any(perm < 0) or np.any(check[perm] != np.arange(self.ndof)):
            raise MeshError(  # pragma: no cover - a scikit-fem numbering change
                f"PlaneElastic on mesh {self.mesh.name!r}: the scikit-fem DOF numbering "
                "does not match the mesh's nodes"
            )
        return perm

    def _permuted(self, A) -> sp.csr_array:
        p = self._perm
        return sp.csr_array(sp.csr_array(A)[p][:, p])

    def _to_skfem_vector(self, u: np.ndarray) -> np.ndarray:
        out = np.empty(self.ndof)
        out[self._perm] = u
        return out

    # -- matrices ------------------------------------------------------------
    @cached_property
    def _K(self) -> sp.csr_array:
        from skfem import asm
        from skfem.models.elasticity import linear_elasticity

        lam, mu = self.lame
        K = asm(linear_elasticity(lam, mu), self._basis) * self.thickness
        return self._permuted(K)

    @cached_property
    def _M(self) -> sp.csr_array:
        from skfem import BilinearForm, asm
        from skfem.helpers import dot

        @BilinearForm
        def mass(u, v, w):
            return dot(u, v)

        rt = self.material.density * self.thickness
        M = self._permuted(asm(mass, self._basis) * rt)
        if self.mass == "consistent":
            return M
        if self.mesh.order == 1:
            d = np.asarray(M.sum(axis=1)).ravel()
        else:
            d = np.repeat(self._hrz_node_masses(), 2)
        return sp.csr_array(sp.diags_array(d))

    def _hrz_node_masses(self) -> np.ndarray:
        """HRZ nodal masses [kg], shape (n_nodes,): each cell's mass in proportion to
        the diagonal of its scalar mass matrix."""
        b = self._basis
        dx = b.dx  # (n_cells, n_quad) quadrature weights times |det J|
        # the x components of the vector basis are the scalar shape functions
        phi = np.stack([np.asarray(b.basis[2 * j][0])[0] for j in range(self.mesh.nodes_per_cell)])
        diag = np.einsum("jeq,eq->ej", phi**2, dx)  # (n_cells, nodes_per_cell)
        m_cell = dx.sum(axis=1)
        share = diag * (m_cell / diag.sum(axis=1))[:, None]
        rt = self.material.density * self.thickness
        return rt * np.bincount(self.mesh.cells.ravel(), share.ravel(), self.n_nodes)

    def stiffness(self) -> sp.csr_array:
        """Stiffness matrix K, shape (ndof, ndof) [N/m], interleaved DOFs."""
        return self._K.copy()

    def mass_matrix(self) -> sp.csr_array:
        """Mass matrix M, shape (ndof, ndof) [kg], consistent or lumped (see ``mass``).

        Either way u^T M u over a rigid translation u is rho t area per direction.
        """
        return self._M.copy()

    # -- post-processing -----------------------------------------------------
    @cached_property
    def _nodal_basis(self):
        """The vector basis evaluated at each cell's own nodes (``stress``), built once:
        exporting a run calls ``stress`` at every output time."""
        smesh, elem = self._skmesh
        X = np.asarray(elem.elem.doflocs, dtype=float).T  # reference nodes, local order
        return _skfem().Basis(smesh, elem, quadrature=(X, np.ones(X.shape[1])))

    def stress(self, u) -> tuple[np.ndarray, np.ndarray]:
        """Nodal stresses of a displacement field.

        Each cell's stress is evaluated at its own nodes and averaged over the
        cells that share a node (unweighted).

        Parameters
        ----------
        u : array_like, shape (ndof,)
            Interleaved nodal displacements [m].

        Returns
        -------
        sigma : ndarray, shape (n_nodes, 3)
            sigma_xx, sigma_yy, sigma_xy [Pa].
        von_mises : ndarray, shape (n_nodes,)
            Plane stress: sqrt(sxx^2 - sxx syy + syy^2 + 3 sxy^2); plane strain
            with szz = nu (sxx + syy) [Pa].
        """
        u = np.asarray(u, dtype=float)
        if u.shape != (self.ndof,) or not np.all(np.isfinite(u)):
            raise InputError(
                f"PlaneElastic.stress on mesh {self.mesh.name!r}: u must be a finite "
                f"vector of {self.ndof} interleaved displacements, got shape {u.shape}"
            )
        grad = self._nodal_basis.interpolate(self._to_skfem_vector(u)).grad  # (2, 2, cells, n)
        exx, eyy = grad[0, 0], grad[1, 1]
        exy = 0.5 * (grad[0, 1] + grad[1, 0])
        lam, mu = self.lame
        tr = exx + eyy
        s_cell = np.stack([lam * tr + 2 * mu * exx, lam * tr + 2 * mu * eyy, 2 * mu * exy], -1)
        cells = self.mesh.cells.ravel()
        count = np.bincount(cells, minlength=self.n_nodes)
        sigma = np.column_stack(
            [np.bincount(cells, s_cell[..., k].ravel(), self.n_nodes) for k in range(3)]
        )
        sigma /= count[:, None]
        sxx, syy, sxy = sigma.T
        if self.plane == "stress":
            vm2 = sxx**2 - sxx * syy + syy**2 + 3 * sxy**2
        else:
            szz = self.material.poissons_ratio * (sxx + syy)
            vm2 = 0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3 * sxy**2
        return sigma, np.sqrt(np.maximum(vm2, 0.0))
