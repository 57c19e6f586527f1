"""Floating-frame inertia invariants of a body: the few sums that make its mass
matrix and quadratic velocity vector small products (Shabana 2005, sec. 5.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from flexdae.errors import ModeSetError

__all__ = ["ITILDE", "Invariants"]

ITILDE = np.array([[0.0, -1.0], [1.0, 0.0]])


@dataclass(frozen=True)
class Invariants:
    """Floating-frame inertia invariants of one body (sums over mass points k).

    With s_k = s0_k + E_k q_f (body frame) and Itilde = [[0,-1],[1,0]]:

    ========  ==========================  ===========
    mass      sum w_k                     [kg]
    c0        sum w_k s0_k                (2,)
    J0        sum w_k s0_k . s0_k         [kg m^2]
    C         sum w_k E_k                 (2, m)
    c_sq      sum w_k E_k^T s0_k          (m,)
    b0        sum w_k E_k^T Itilde s0_k   (m,)
    G         sum w_k E_k^T Itilde E_k    (m, m), skew
    M_ff      sum w_k E_k^T E_k           (m, m)
    ========  ==========================  ===========

    Shabana (Dynamics of Multibody Systems, 2005, sec. 5.5) calls these the
    inertia shape integrals; for lumped masses they are the node sums of the
    paper's eq. (12).
    """

    mass: float
    c0: np.ndarray
    J0: float
    C: np.ndarray
    c_sq: np.ndarray
    b0: np.ndarray
    G: np.ndarray
    M_ff: np.ndarray

    @classmethod
    def from_points(cls, weight, s0, E) -> Invariants:
        """Invariants of points ``weight`` (p,), ``s0`` (p, 2), ``E`` (p, 2, m)."""
        w = np.asarray(weight, float)
        Is0 = s0 @ ITILDE.T
        IE = np.einsum("ab,kbj->kaj", ITILDE, E)
        return cls(
            mass=float(w.sum()),
            c0=w @ s0,
            J0=float(w @ np.einsum("ka,ka->k", s0, s0)),
            C=np.einsum("k,kaj->aj", w, E),
            c_sq=np.einsum("k,kaj,ka->j", w, E, s0),
            b0=np.einsum("k,kaj,ka->j", w, E, Is0),
            G=np.einsum("k,kai,kaj->ij", w, E, IE),
            M_ff=np.einsum("k,kai,kaj->ij", w, E, E),
        )

    @classmethod
    def from_mass_matrix(cls, M, x0, Psi_mesh, sparse: bool = False) -> Invariants:
        """Invariants of a mesh from its mass matrix, node positions and mode shapes.

        With Tr the (2N, 2) translation columns [1, 0, 1, 0, ...] and
        [0, 1, 0, 1, ...] and Itilde_blk the block diagonal of Itilde per node::

            mass = Tr_x^T M Tr_x       c0 = Tr^T M x0       J0 = x0^T M x0
            C = Tr^T M Psi             c_sq = Psi^T M x0    b0 = Psi^T M Itilde_blk x0
            G = Psi^T M Itilde_blk Psi                      M_ff = Psi^T M Psi

        For isoparametric continuum elements this is exact: the consistent
        mass rho int N_a N_b I2 dA commutes with Itilde_blk, and the body's
        position field is interpolated by the same N_a, so the sums of
        ``from_points`` over the element quadrature points collapse into
        these products (Shabana 2005, sec. 5.5). For a lumped (diagonal) M
        they are the node sums of ``from_points`` exactly.

        Parameters
        ----------
        M : ndarray or scipy.sparse matrix, shape (2N, 2N)
            Symmetric mesh mass matrix [kg], DOFs interleaved [u_0x, u_0y, u_1x, ...].
        x0 : ndarray, shape (2N,)
            Node positions in the body frame, interleaved [x_0, y_0, x_1, ...] [m].
        Psi_mesh : ndarray or scipy.sparse matrix, shape (2N, m)
            Node displacements per unit modal coordinate (T Psi).
        sparse : bool
            Keep G and M_ff as scipy csr_arrays (a large "Nodal" set's), not dense.
        """
        x0 = np.asarray(x0, dtype=float)
        M = M if sp.issparse(M) else np.asarray(M, dtype=float)
        n2 = x0.shape[0] if x0.ndim == 1 else -1
        if n2 < 0 or n2 % 2:
            raise ModeSetError(
                "Invariants.from_mass_matrix: x0 must be a 1-D array of interleaved node "
                f"coordinates [x_0, y_0, x_1, ...] (even length), got shape {x0.shape}"
            )
        Psi = Psi_mesh if sp.issparse(Psi_mesh) else np.asarray(Psi_mesh, dtype=float)
        if Psi.ndim != 2 or Psi.shape[0] != n2 or M.shape != (n2, n2):
            raise ModeSetError(
                f"Invariants.from_mass_matrix: M {M.shape}, x0 ({n2},) and Psi_mesh "
                f"{Psi.shape} must be (2N, 2N), (2N,) and (2N, m)"
            )
        Tr = np.zeros((n2, 2))
        Tr[0::2, 0] = 1.0
        Tr[1::2, 1] = 1.0
        Iblk = sp.kron(sp.eye_array(n2 // 2), ITILDE, format="csr")  # Itilde per node

        def dense(A):
            return A.toarray() if sp.issparse(A) else np.asarray(A)

        MTr, MPsi = dense(M @ Tr), M @ Psi  # M symmetric: Tr^T M = (M Tr)^T
        return cls(
            mass=float(Tr[:, 0] @ MTr[:, 0]),
            c0=x0 @ MTr,
            J0=float(x0 @ dense(M @ x0)),
            C=dense((Psi.T @ MTr).T),
            c_sq=dense(MPsi.T @ x0),
            b0=dense(MPsi.T @ (Iblk @ x0)),
            G=(sp.csr_array if sparse else dense)(MPsi.T @ (Iblk @ Psi)),
            M_ff=(sp.csr_array if sparse else dense)(MPsi.T @ Psi),
        )

    @classmethod
    def rigid(cls, mass: float, inertia: float, center_of_mass=(0.0, 0.0)) -> Invariants:
        """A rigid body of ``inertia`` about its centre of mass [kg m^2], which sits at
        ``center_of_mass`` (x, y) [m] in the body frame: c0 = m c, J0 = J + m |c|^2
        (parallel axes, Shabana 2005 sec. 5.5)."""
        z = np.zeros((0,))
        c = np.asarray(center_of_mass, dtype=float).reshape(2)
        return cls(
            mass=float(mass),
            c0=float(mass) * c,
            J0=float(inertia) + float(mass) * float(c @ c),
            C=np.zeros((2, 0)),
            c_sq=z,
            b0=z,
            G=np.zeros((0, 0)),
            M_ff=np.zeros((0, 0)),
        )
