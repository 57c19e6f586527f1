"""Beam theories beyond the linear one: von Karman and geometrically exact.

An option of the body stage, ``FlexibleBody(..., beam_theory=...)``:

- ``"linear"``: 1/2 q_f.K q_f, the paper's model (no object here);
- ``"von-karman"`` (``VonKarman``; ``geometric_stiffening=True``): the
  second-order axial strain below, for moderate rotations of the sections
  relative to the body frame;
- ``"exact"`` (``ExactBeam``): the co-rotational shallow-arch Euler-Bernoulli
  element of ``flexdae.fem.beam_exact.cr_element``, exact for rigid motions of every
  element, valid for rotations and displacements of any size with small
  strains.

Both nonlinear energies are evaluated on the full mesh at d = Psi q_f and
projected (a Ritz projection); the DAE evaluates the same element functions.

Von Karman. The elastic energy of every Euler-Bernoulli element becomes

    U_e = int_0^Le [ EA/2 (u' + v'^2/2)^2 + EI/2 v''^2 ] dx

(von Karman's moderate-rotation strain, e.g. Crisfield, *Non-linear Finite
Element Analysis of Solids and Structures*, vol. 1, 1991, sec. 3.2; Reddy,
*An Introduction to Nonlinear Finite Element Analysis*, 2004, sec. 5.2), with
u linear and v the cubic Hermite interpolant of the element's DOFs
(u1, v1, r1, u2, v2, r2) in the body frame, the shape functions of
``fe.shape_functions``. Its quadratic part is the linear 0.5 d^T K_e d the
rest of flexdae already carries; this module adds the remainder

    U_nl = int EA/2 (u' v'^2 + v'^4/4) dx

evaluated on the body's reduced basis, d = Psi q_f, so that an axial force
N = EA (u' + v'^2/2) stiffens (tension) or softens (compression) bending and
bending shortens the beam axially. The integrand is a polynomial of degree 8
in x; a 5-point Gauss rule per element integrates it exactly.

With a = u' and b = v' at the Gauss points (a = Du q, b = Dv q, the maps Du,
Dv, shape (n_elements * 5, m), built once) and the weights w [m]:

    U_nl   = sum w EA (a b^2/2 + b^4/8)
    f      = dU_nl/dq = Du^T (w EA b^2/2) + Dv^T (w N b),      N = EA (a + b^2/2)
    K_nl   = df/dq    = Du^T diag(w EA b) Dv + Dv^T diag(w EA b) Du
                        + Dv^T diag(w (EA b^2 + N)) Dv

the last two the internal force beyond K q_f and its (symmetric) tangent; at
a state with v = 0 the tangent is the classical geometric stiffness
Dv^T diag(w N) Dv (Przemieniecki 1968, sec. 15.2).

What the projection keeps and what it neglects
----------------------------------------------
- It is a Ritz approximation on the body's basis: the nonlinear energy is
  evaluated only on shapes d = Psi q_f. For the lumped-mass ``"Nodal"`` set
  the massless rotations are not coordinates but follow the translations
  through the *linear* static condensation (``flexdae.fem.beam.condensation_basis``), so
  the nonlinear energy is evaluated on that linear condensation (the
  rotations are not re-condensed with the geometric stiffness): a Ritz
  approximation, an upper bound on buckling loads, that converges with the
  mesh (the condensed interpolant is the cubic spline through the nodal
  deflections). The consistent-mass ``"Nodal"`` set keeps the rotations
  as coordinates and is the plain finite-element model.
- Axial strain lives only in axial shapes. A modal basis without any axial
  shape (``"1N"``, ``"1N1C"`` with the default ``2y`` DOF, ...) has u' = 0:
  an axial load on the body never reaches the elastic coordinates, so there
  is no stiffening by it. Include axial shapes: a constraint or attachment
  mode at the free end's axial DOF (``"1N1C(5x)"``, ``"1N2C(2y,5x)"``,
  ``"1N1A(5x)"`` on 4 elements; node n x is free in both the simply
  supported and the cantilever reference), or normal modes up to the first
  axial one (the 6th of the paper's rod on 8 or more elements, simply
  supported; the 7th as a cantilever). Those static modes are the uniform
  stretch u = x / L: u', hence N up to v'^2/2, is constant along the body;
  it carries an end load exactly but not a distributed axial load (the
  centrifugal one). The first axial normal mode alone carries an end load
  with the quarter-wave strain cos(pi x / 2L): 112 / (15 pi^2) = 76 % of
  the stiffening of the first bending mode.
- Spurious membrane energy (membrane locking). The exact energy of a bent
  beam whose end is free axially has no membrane part: u' = -v'^2/2, N = 0.
  A basis that cannot follow -v'^2/2 keeps EA/2 int (u' + v'^2/2)^2 > 0, a
  quartic hardening of large deflections. For v = a sin(pi x/L) it is, as a
  multiple of the bending energy EI a^2 (pi/L)^4 L / 4 and with
  c = a^2 / (16 r^2), r^2 = I/A (the radius of gyration):
  3 c without axial shapes; c with one uniform-stretch mode (the variance of
  v'^2/2 stays); (pi/n)^2 c / 3 for the ``"Nodal"`` set of n elements with
  the membrane strain taken point by point (u' is constant and v'^2 quartic
  in each element). For the paper's rod (r = 1.59 mm) at its 2.9 cm
  mid-span deflection c = 21: the spurious energy is 63, 21 and, with 4, 16,
  64 Nodal elements, about 3.9, 0.27, 0.017 times the bending energy.
  Hence the default ``membrane="element"``: each element's membrane strain
  is its mean, u'_e + mean(v'^2)/2, which the element's constant u' can
  cancel (reduced integration of the membrane strain, the classical remedy
  of membrane locking: Stolarski & Belytschko, J. Appl. Mech. 49, 1982).
  It removes the element-level locking: a Nodal mesh then relaxes a bent
  beam exactly (tested). A modal basis still needs the axial
  freedom: the foreshortening shapes ``F`` of ``modes`` (u_ij = -1/2
  int_0^x psi_i' psi_j') relax its bending shapes exactly, or the full axial
  field (constraint modes at every axial DOF); one uniform-stretch mode
  keeps the variance of the element means. ``membrane="pointwise"`` keeps
  the plain integral (for comparison).
- Shear deformation, rotary inertia, the change of the cross-section, the
  u'^2/2 term of the Green-Lagrange strain and rotations of the
  cross-section of order one are neglected (von Karman order): the frame of
  reference carries the large rotation, the elastic slopes stay moderate
  (|v'| << 1).

Evaluation: on the full mesh, d = Psi q_f (a Ritz projection), element by
element with the functions ``vk_element`` and ``vk_element_tangent`` of
``flexdae.fem.beam_vk`` (the DAE calls the same ones, compiled), and
projected back: f = Psi^T f_d, K_t = Psi^T K_d Psi. A call costs O(n_elements
m) for the force and O(ndof^2 m + ndof m^2) for the tangent.
"""

from __future__ import annotations

import logging

import numpy as np

from flexdae.errors import InputError
from flexdae.fem import beam_energy as eq
from flexdae.fem.beam_exact import cr_local
from flexdae.modes.basis import ModeSet

log = logging.getLogger(__name__)

# 5-point Gauss-Legendre rule on [0, 1]: exact to degree 9, the nonlinear
# energy integrand (u' v'^2 + v'^4 / 4, u' constant, v' quadratic) has degree 8.
_GX, _GW = np.polynomial.legendre.leggauss(5)
GAUSS_XI = 0.5 * (_GX + 1.0)
GAUSS_W = 0.5 * _GW

AXIAL_TOL = 1e-10  # no axial shape if max |u'| <= this fraction of max |u'|, |v'|
MEMBRANE = ("element", "pointwise")  # membrane strain: element mean (default) or at each point


def slope_matrices(xi: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    """d/dx of the element shape functions at xi = x / L in [0, 1].

    Parameters
    ----------
    xi : ndarray, shape (g,)
    L : float
        Element length [m].

    Returns
    -------
    bu, bv : ndarray, shape (g, 6)
        u' and v' [-] per unit element DOF (u1 v1 r1 u2 v2 r2): the
        derivatives of rows 0 and 1 of ``fe.shape_functions``.
    """
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    bu = np.zeros((xi.size, 6))
    bu[:, 0] = -1.0 / L
    bu[:, 3] = 1.0 / L
    bv = np.zeros((xi.size, 6))
    bv[:, 1] = (-6 * xi + 6 * xi**2) / L
    bv[:, 2] = 1 - 4 * xi + 3 * xi**2
    bv[:, 4] = (6 * xi - 6 * xi**2) / L
    bv[:, 5] = -2 * xi + 3 * xi**2
    return bu, bv


class BeamEnergy:
    """The elastic energy of a beam body beyond 1/2 q_f.K q_f, on its basis.

    Base of ``VonKarman`` and ``ExactBeam``: both are evaluated element by
    element on the full mesh at d = Psi q_f by the functions of
    ``flexdae.fem.beam_energy`` (``nl_projected``: the DAE calls the same ones,
    compiled) and projected back, f = Psi^T f_d, K_t = Psi^T K_d Psi.

    Attributes
    ----------
    kind : int
        ``beam_energy.VON_KARMAN`` or ``beam_energy.EXACT``.
    theory : str
        ``"von-karman"`` or ``"exact"``.
    EA : float
        Axial stiffness [N].
    size : int
        m, the number of elastic coordinates.
    name : str
        The mode set's name.
    """

    kind = -1
    theory = ""
    membrane = "element"

    def __init__(self, modes: ModeSet):
        if not isinstance(modes, ModeSet):
            raise InputError(
                f"{type(self).__name__}: modes must be a flexdae.modes.ModeSet (e.g. "
                f"mode_set(beam, '1N1C(5x)')), got {type(modes).__name__} {modes!r:.60}"
            )
        beam = modes.beam
        self.modes = modes
        self.Psi = np.ascontiguousarray(modes.Psi, dtype=float)
        self.sel = eq.basis_selection(self.Psi)  # its row map (nodal: a gather)
        self.elements = beam.elements
        self.element_length = beam.element_length
        self.EA = beam.material.youngs_modulus * beam.section.area
        self.bu, self.bv = slope_matrices(GAUSS_XI, beam.element_length)  # (5, 6)
        self.weight = np.tile(GAUSS_W * beam.element_length, beam.elements)
        self.element_stiffness = np.ascontiguousarray(beam.element_stiffness())
        self.size = modes.size
        self.name = modes.name

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, m={self.size}, elements={self.elements})"

    # -- evaluation: the element energies of flexdae.fem.beam_energy (nl_projected) ------
    def element_data(self) -> tuple:
        """The element data ``ed`` of ``beam_energy.nl_element`` (what arrays.py packs)."""
        return (
            self.kind,
            int(self.membrane == "pointwise"),
            self.EA * self.element_length,
            self.bu,
            self.bv,
            GAUSS_W,
            self.element_length,
            self.element_stiffness,
        )

    def _element_dofs(self, qf: np.ndarray) -> np.ndarray:
        """The 6 DOFs (u, v, r of both nodes) of every element at d = Psi q_f, (ne, 6)."""
        return self._nodal_element_dofs(self.Psi @ np.asarray(qf, dtype=float))

    def energy(self, qf: np.ndarray) -> float:
        """Strain energy beyond 0.5 qf.K.qf [J]."""
        q = np.asarray(qf, dtype=float)
        return float(eq.nl_projected(self.Psi, self.sel, self.elements, self.element_data(), q)[0])

    def force(self, qf: np.ndarray) -> np.ndarray:
        """Internal elastic force beyond K qf, d energy / d qf, shape (m,) [N, N m]."""
        q = np.asarray(qf, dtype=float)
        return eq.nl_projected(self.Psi, self.sel, self.elements, self.element_data(), q)[1]

    def tangent(self, qf: np.ndarray) -> np.ndarray:
        """d force / d qf, shape (m, m), symmetric (dense): Psi^T K_d Psi."""
        q = np.asarray(qf, dtype=float)
        return eq.nl_projected_tangent(self.Psi, self.sel, self.elements, self.element_data(), q)

    def energy_many(self, QF: np.ndarray) -> np.ndarray:
        """energy() for states QF, shape (T, m) -> (T,) [J]."""
        return np.array([self.energy(q) for q in np.atleast_2d(QF)])

    def force_many(self, QF: np.ndarray) -> np.ndarray:
        """force() for states QF, shape (T, m) -> (T, m)."""
        return np.array([self.force(q) for q in np.atleast_2d(QF)])

    # -- internal forces of the elements (post-processing: flexdae.post.export) ---------
    def _nodal_element_dofs(self, d: np.ndarray) -> np.ndarray:
        """The 6 DOFs of every element of full nodal vectors d (..., ndof) -> (..., ne, 6)."""
        d = np.asarray(d, dtype=float)
        ndof = 3 * self.elements + 3
        if d.shape[-1] != ndof:
            raise InputError(
                f"{type(self).__name__} {self.name!r}: nodal vectors need {ndof} DOFs "
                f"({self.elements + 1} nodes x 3), got {d.shape[-1]}"
            )
        return d[..., self.modes.beam.element_dofs()]

    def element_end_forces(self, d: np.ndarray) -> np.ndarray:
        """End forces of every element: the gradient of its whole elastic energy.

        f_e = k_e d_e + dU_nl/dd_e, the linear part plus the gradient of this
        theory's element energy (``equations.nl_element``, the function the
        energy, the force and the DAE evaluate): the forces ON the element BY
        its nodes, body axes, DOFs u1 v1 r1 u2 v2 r2 (for the linear theory
        alone, f_e = k_e d_e).

        Parameters
        ----------
        d : ndarray, shape (..., ndof)
            Full nodal DOF vectors (x, y, rotation per node, body frame) [m, rad],
            e.g. ``Psi @ q_f``.

        Returns
        -------
        ndarray, shape (..., n_elements, 6) [N, N m]
        """
        de = self._nodal_element_dofs(d)
        flat = de.reshape(-1, 6)
        ed = self.element_data()
        f = flat @ self.element_stiffness.T
        for k, dk in enumerate(flat):
            f[k] += eq.nl_element(np.ascontiguousarray(dk), ed)[1]
        return f.reshape(de.shape)

    def element_axes(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The axes in which each element's axial force, shear and moments are resolved.

        Von Karman: the body axes (the theory's displacements are measured
        along them): direction (1, 0) and length Le.

        Parameters
        ----------
        d : ndarray, shape (..., ndof)

        Returns
        -------
        c, s, length : ndarray, each shape (..., n_elements)
            cos, sin of the element axis in the body frame [-] and its length [m].
        """
        shape = self._nodal_element_dofs(d).shape[:-1]
        return np.ones(shape), np.zeros(shape), np.full(shape, self.element_length)


class VonKarman(BeamEnergy):
    """Von Karman (second-order axial strain) energy of a body on its basis.

    Parameters
    ----------
    modes : ModeSet
        The body's reduced basis; ``modes.Psi`` maps its m elastic
        coordinates to the full nodal DOF vector (3 per node: x, y, r).
    membrane : {"element", "pointwise"}
        ``"element"`` (default): the membrane strain u' + v'^2/2 enters as its
        mean over each element, eps_e = u'_e + mean(v'^2)/2 (u' is constant in
        an element), which removes the element's membrane locking (module
        docstring); ``"pointwise"``: at every Gauss point, the plain integral.

    Attributes
    ----------
    weight : ndarray, shape (n_elements * 5,)
        Gauss weights times the element length [m] (the points of ``slopes``).
    has_axial : bool
        Whether the basis carries any axial strain (False: see the module
        docstring, no stiffening by axial loads).

    Raises
    ------
    InputError
        If ``modes`` is not a ``ModeSet`` or ``membrane`` is not one of MEMBRANE.
    """

    kind = eq.VON_KARMAN
    theory = "von-karman"

    def __init__(self, modes: ModeSet, membrane: str = "element"):
        if membrane not in MEMBRANE:
            raise InputError(f"VonKarman: membrane must be one of {MEMBRANE}, got {membrane!r}")
        self.membrane = membrane
        super().__init__(modes)
        beam = modes.beam
        bu_all = self.Psi[beam.element_dofs()]  # (ne, 6, m) nodal DOFs per coordinate
        du = np.einsum("gj,ejm->egm", self.bu, bu_all)
        dv = np.einsum("gj,ejm->egm", self.bv, bu_all)
        # normal modes of the condensed model carry round-off axial rows (1e-17)
        scale = max(np.abs(du).max(initial=0.0), np.abs(dv).max(initial=0.0))
        self.has_axial = bool(np.abs(du).max(initial=0.0) > AXIAL_TOL * scale)
        if not self.has_axial:
            log.warning(
                "VonKarman on mode set %r: no shape with axial strain, so axial loads "
                "do not stiffen it and v'^2/2 hardens large deflections; add an axial "
                "static mode, e.g. '1N1C(%dx)'",
                modes.name,
                beam.n_nodes,
            )

    def slopes(self, qf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """u' and v' [-] at the Gauss points, each shape (n_elements * 5,)."""
        de = self._element_dofs(qf)
        return (de @ self.bu.T).reshape(-1), (de @ self.bv.T).reshape(-1)

    def axial_force(self, qf: np.ndarray) -> np.ndarray:
        """N = EA (u' + v'^2/2) [N] at the Gauss points, shape (n_elements * 5,)
        (with ``membrane="element"`` the element's mean, repeated on its points)."""
        a, c = (x.reshape(self.elements, -1) for x in self.slopes(qf))
        h = 0.5 * c * c
        if self.membrane == "element":
            h = np.repeat((h @ GAUSS_W)[:, None], GAUSS_W.size, axis=1)
        return (self.EA * (a + h)).reshape(-1)


class ExactBeam(BeamEnergy):
    """Geometrically exact (co-rotational) elastic energy of a beam body on its basis.

    Every element's rigid motion relative to the body frame is removed exactly
    by its chord and a shallow-arch Euler-Bernoulli element acts on the rest
    (``equations.cr_element``; Crisfield 1991, vol. 1, sec. 7.2-7.4): valid for
    rotations and displacements of any size with small strains, and converging
    to the elastica with the mesh (pure bending O(h^4); tests/test_exact_beam.py). Nodal
    coordinates carry the nodal rotations as the sections' angles; on a modal
    basis the energy is evaluated on the full mesh at d = Psi q_f (a Ritz
    projection), where a section angle is the linear combination of the
    shapes' rotations, so large deflections need shapes that follow the
    foreshortening (``F`` shapes, or the full axial field).

    Its internal forces (the co-rotational element's N, V, M, from the gradient
    of this energy) are ``flexdae.post.export.element_forces(energy, d)``.

    Raises
    ------
    InputError
        If ``modes`` is not a ``ModeSet``, or is the lumped-mass ``"Nodal"`` set with
        its rotations condensed linearly (invalid at large rotations: build it with
        ``mode_set(beam, "Nodal", rotations="coordinates")``).
    """

    kind = eq.EXACT
    theory = "exact"

    def __init__(self, modes: ModeSet):
        super().__init__(modes)
        if getattr(modes, "condensed", False):
            raise InputError(
                f"ExactBeam on mode set {modes.name!r}: its nodal rotations are condensed "
                "out linearly (lumped mass), which holds only at small rotations; build it "
                "with mode_set(beam, 'Nodal', rotations='coordinates') (the rotations then "
                "enter the DAE as algebraic coordinates) or use mass='consistent'"
            )

    def element_axes(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The co-rotational axes of every element: its chord (``equations.cr_local``).

        The element's end forces (``element_end_forces``, the gradient of the
        co-rotational energy) resolve along the chord into the local axial
        force N = EA eps (eps the element's membrane strain, chord stretch
        plus the shallow-arch term of ``cr_element``) and the shear
        (M1 + M2) / l across it.

        Parameters
        ----------
        d : ndarray, shape (..., ndof)

        Returns
        -------
        c, s, length : ndarray, each shape (..., n_elements)
            cos, sin of the chord in the body frame [-] and the chord length l [m].
        """
        de = self._nodal_element_dofs(d)
        out = np.array([cr_local(dk, self.element_length)[:3] for dk in de.reshape(-1, 6)])
        out = out.reshape(*de.shape[:-1], 3)
        return out[..., 1], out[..., 2], out[..., 0]


THEORIES = ("linear", "von-karman", "exact")


def beam_energy(modes: ModeSet, theory: str) -> BeamEnergy | None:
    """The nonlinear energy of ``theory`` ("linear": none) on ``modes``."""
    if theory == "linear":
        return None
    if theory == "von-karman":
        return VonKarman(modes)
    if theory == "exact":
        return ExactBeam(modes)
    raise InputError(f"beam_theory must be one of {THEORIES}, got {theory!r}")
