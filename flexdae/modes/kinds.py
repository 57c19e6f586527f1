"""The individual mode kinds, on the free DOFs (the reference conditions held;
Craig 1981, ch. 17-19):

- normal modes: K phi = w^2 M phi, mass-normalised (``normal_modes``);
- attachment mode of DOF k: K^-1 e_k, a unit force at k (``attachment_mode``);
- residual attachment mode: K^-1 e_k - Phi W^-2 Phi^T e_k (Craig eq. 19.38),
  M- and K-orthogonal to the kept normal modes (``residual_attachment_mode``);
- constraint mode of DOF b: unit displacement at b, the other boundary DOFs
  held, the interior unloaded (Craig eq. 19.50, ``constraint_mode``);
- residual constraint mode: the constraint mode M-orthogonalised against the
  kept normal modes.

The public functions take a structure and its held DOFs; the private ones a
``flexdae.modes.linalg._Problem`` that ``mode_set`` builds once per set.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flexdae.errors import ModeSetError
from flexdae.fem.beam import condensation_basis
from flexdae.modes.linalg import _COND_MAX, _fix_signs, _Problem
from flexdae.modes.structure import rigid_basis

log = logging.getLogger(__name__)

__all__ = [
    "attachment_mode",
    "constraint_mode",
    "free_modes",
    "normal_modes",
    "residual_attachment_mode",
]


def normal_modes(structure, fixed, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The n lowest mass-normalised normal modes and their frequencies.

    Lumped mass makes a beam's rotations massless; the eigenproblem is solved
    on the exactly condensed model (see ``flexdae.fem.beam.condensation_basis``) and the
    modes expanded back, so Phi^T M Phi = I on the full DOFs. On the sparse
    path (``flexdae.modes.linalg``) shift-invert Lanczos (``eigsh``, sigma = 0) finds
    them on the factorised K; massless DOFs need no condensation there (their
    infinite eigenvalues map to 0).

    Parameters
    ----------
    structure : Beam or structure (``flexdae.modes.structure``)
    fixed : sequence of int
        Held DOFs (``reference_dofs``).
    n : int
        Number of modes.

    Returns
    -------
    Phi : ndarray, shape (ndof, n)
        Mass-normalised, ascending in frequency, largest entry of each positive.
    omega : ndarray, shape (n,) [rad/s]
    """
    p = _Problem(structure, fixed)
    return _normal_modes(p, n)


def _normal_modes(p: _Problem, n: int):
    if p.sparse:
        K, M = p.K, p.M
        n_mass = int(np.count_nonzero(np.asarray(abs(M).sum(axis=1)).ravel()))
        if n > n_mass:
            raise ModeSetError(
                f"{n} normal modes asked for, but the {p.what} has only {n_mass} "
                "DOFs with mass under these reference conditions"
            )
        if n == 0:
            return np.zeros((p.structure.ndof, 0)), np.zeros(0)
        if n < n_mass - 1:
            return _normal_modes_sparse(p, n)
        K, M = K.toarray(), M.toarray()  # (nearly) all modes: Lanczos cannot; dense eigh
    else:
        K, M = p.K, p.M
    T = condensation_basis(K, M)
    Kc, Mc = T.T @ K @ T, T.T @ M @ T
    if n > Kc.shape[0]:
        raise ModeSetError(
            f"{n} normal modes asked for, but the {p.what} has only {Kc.shape[0]} "
            "DOFs with mass under these reference conditions"
        )
    if n == 0:
        return np.zeros((p.structure.ndof, 0)), np.zeros(0)
    lam, V = sla.eigh(Kc, Mc, subset_by_index=[0, n - 1])
    if lam[0] < -1e-8 * max(1.0, abs(lam[-1])):
        raise ModeSetError(f"negative eigenvalue {lam[0]:.3e}: K is not positive")
    omega = np.sqrt(np.clip(lam, 0.0, None))
    Phi = T @ V
    _fix_signs(Phi)
    return p.expand(Phi), omega


def _normal_modes_sparse(p: _Problem, n: int):
    """The n lowest modes by shift-invert Lanczos on the factorised K (sigma = 0).

    ARPACK's mode 3 with the M inner product (Ericsson & Ruhe 1980): the
    eigenvalues of K^-1 M of largest magnitude are 1 / w^2 of the lowest
    modes; converged to machine precision (tol 0), from a fixed start vector
    so that the result is reproducible. The vectors are M-normalised again
    and sorted ascending.
    """
    lu = p.factor()
    nf = p.free.size
    op = spla.LinearOperator((nf, nf), matvec=lu.solve, matmat=lu.solve, dtype=float)
    v0 = np.random.default_rng(0).standard_normal(nf)
    t0 = time.perf_counter()
    try:
        lam, V = spla.eigsh(p.K, k=n, M=p.M, sigma=0.0, which="LM", OPinv=op, v0=v0, tol=0.0)
    except spla.ArpackNoConvergence as e:
        raise ModeSetError(
            f"{n} normal modes of the {p.what} ({nf} free DOFs): the shift-invert Lanczos "
            f"iteration (eigsh) did not converge ({e}); ask for fewer modes"
        ) from None
    order = np.argsort(lam)
    lam, V = lam[order], V[:, order]
    log.debug(
        "%s: %d normal modes on %d free DOFs by eigsh (shift-invert) in %.3f s",
        p.what,
        n,
        nf,
        time.perf_counter() - t0,
    )
    if lam[0] < -1e-8 * max(1.0, abs(lam[-1])):
        raise ModeSetError(f"negative eigenvalue {lam[0]:.3e}: K is not positive")
    V = V / np.sqrt(np.einsum("ij,ij->j", V, p.M @ V))
    _fix_signs(V)
    return p.expand(V), np.sqrt(np.clip(lam, 0.0, None))


def free_modes(structure, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The n lowest elastic normal modes of the free structure (nothing held).

    The eigenproblem K phi = w^2 M phi of the unconstrained structure has the
    three rigid motions R (``rigid_basis``) at w = 0; the elastic modes are the
    next n, M-orthogonal to R: Tr^T M phi = 0 and (rotation)^T M phi = 0, the
    linearised mean-axis (Tisserand) conditions, so a body frame on them
    follows the body's centre of mass and mean rotation (Shabana 2005,
    sec. 5.6; Craig 1981, sec. 14.4). Dense path: the problem is solved on the
    M-orthogonal complement of R (exactly, after condensing massless DOFs);
    sparse path: shift-invert Lanczos about a small negative shift finds the
    n + 3 lowest modes and the three of w ~ 0 are dropped.

    Returns
    -------
    Phi : ndarray, shape (ndof, n)
        Mass-normalised, ascending, largest entry of each positive.
    omega : ndarray, shape (n,) [rad/s]

    Raises
    ------
    ModeSetError
        Too many modes, or a zero-frequency mode beyond the three rigid motions
        (a mechanism: a part or DOF without stiffness).
    """
    return _free_modes(_Problem(structure, ()), n)


def _free_modes(p: _Problem, n: int):
    R = rigid_basis(p.structure)
    if n == 0:
        return np.zeros((p.structure.ndof, 0)), np.zeros(0)
    if p.sparse and n + 3 < p.free.size - 1:
        lam, Phi = _free_modes_sparse(p, n)
        scale = float(p.K.diagonal().sum() / p.M.diagonal().sum())
    else:
        K = p.K.toarray() if sp.issparse(p.K) else p.K
        M = p.M.toarray() if sp.issparse(p.M) else p.M
        T = condensation_basis(K, M)  # massless DOFs (lumped beam rotations) out
        kept = np.flatnonzero(~(np.all(M == 0, axis=1) & np.all(M == 0, axis=0)))
        Kc, Mc = T.T @ K @ T, T.T @ M @ T
        if n > Kc.shape[0] - 3:
            raise ModeSetError(
                f"{n} free-free normal modes asked for, but the {p.what} has only "
                f"{Kc.shape[0]} DOFs with mass, three of them its rigid motions"
            )
        Q = sla.null_space((Mc @ R[kept]).T)  # M-orthogonal complement of R, (n_t, n_t - 3)
        Kq, Mq = Q.T @ Kc @ Q, Q.T @ Mc @ Q
        lam, V = sla.eigh(0.5 * (Kq + Kq.T), 0.5 * (Mq + Mq.T), subset_by_index=[0, n - 1])
        Phi = T @ (Q @ V)
        scale = float(np.trace(Kc) / np.trace(Mc))
    if not lam[0] > 1e-10 * scale:
        raise ModeSetError(
            f"the free {p.what} has a mode of zero frequency besides its three rigid "
            f"motions (w^2 = {lam[0]:.3e}, against K/M ~ {scale:.3e}): a mechanism, a part "
            "or DOF without stiffness; couple or remove it"
        )
    MR = p.M @ R
    Phi = Phi - R @ np.linalg.solve(R.T @ MR, MR.T @ Phi)  # round-off of the M-orthogonality
    Phi = Phi / np.sqrt(np.einsum("ij,ij->j", Phi, p.M @ Phi))
    _fix_signs(Phi)
    return Phi, np.sqrt(lam)


def _free_modes_sparse(p: _Problem, n: int):
    """The n lowest elastic modes of a free sparse structure: eigsh in shift-invert
    mode about sigma = -1e-6 trace(K) / trace(M) (K - sigma M is positive definite,
    factorised once); the three lowest of the n + 3 found are the rigid motions."""
    scale = float(p.K.diagonal().sum() / p.M.diagonal().sum())
    sigma = -1e-6 * scale
    A = sp.csc_array(p.K - sigma * p.M)
    lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A")
    nf = p.free.size
    op = spla.LinearOperator((nf, nf), matvec=lu.solve, matmat=lu.solve, dtype=float)
    v0 = np.random.default_rng(0).standard_normal(nf)
    try:
        lam, V = spla.eigsh(p.K, k=n + 3, M=p.M, sigma=sigma, which="LM", OPinv=op, v0=v0, tol=0.0)
    except spla.ArpackNoConvergence as e:
        raise ModeSetError(
            f"{n} free-free normal modes of the {p.what} ({nf} DOFs): the shift-invert "
            f"Lanczos iteration (eigsh) did not converge ({e}); ask for fewer modes"
        ) from None
    order = np.argsort(lam)
    return lam[order][3:], V[:, order][:, 3:]


def attachment_mode(structure, fixed, dof) -> np.ndarray:
    """Static deflection under a unit force at ``dof`` (Craig eq. 17.3), shape (ndof,)."""
    p = _Problem(structure, fixed)
    return _attachment(p, structure.dof(dof))


def _attachment(p: _Problem, dof: int) -> np.ndarray:
    k = p.local(dof, "attachment")
    if p.sparse:
        e = np.zeros(p.free.size)
        e[k] = 1.0
        return p.expand(p.factor().solve(e))
    return p.expand(p.flexibility()[:, k])


def residual_attachment_mode(structure, fixed, dof, Phi, omega) -> np.ndarray:
    """K^-1 e_k - Phi W^-2 Phi^T e_k (Craig eq. 19.38), shape (ndof,)."""
    p = _Problem(structure, fixed)
    return _residual_attachment(p, structure.dof(dof), Phi, omega)


def _residual_attachment(p: _Problem, dof: int, Phi, omega) -> np.ndarray:
    psi = _attachment(p, dof)
    if Phi.shape[1]:
        psi = psi - Phi @ (Phi[dof, :] / omega**2)
    return psi


def constraint_mode(structure, fixed, dof, others=()) -> np.ndarray:
    """Unit displacement at ``dof``, the other boundary DOFs held, interior unloaded.

    The boundary is ``fixed`` plus ``others`` (the other constraint-mode DOFs of
    the set). Craig eq. 19.50: psi_i = -K_ii^-1 K_ib.
    """
    p = _Problem(structure, fixed)
    return _constraint(p, structure.dof(dof), [structure.dof(o) for o in others])


def _constraint(p: _Problem, dof: int, others) -> np.ndarray:
    b = p.local(dof, "constraint")
    bset = {b} | {p.local(o, "constraint") for o in others}
    psi = np.zeros(p.free.size)
    psi[b] = 1.0
    if p.sparse:
        interior, lu = p.interior_factor(bset, dof)
        if interior.size:
            Kib = sp.csr_array(p.K[:, [b]])[interior].toarray().ravel()
            psi[interior] = -lu.solve(Kib)
        return p.expand(psi)
    interior = np.array([i for i in range(p.free.size) if i not in bset])
    if interior.size:
        Kii = p.K[np.ix_(interior, interior)]
        if np.linalg.cond(Kii) > _COND_MAX:
            raise ModeSetError(
                f"constraint mode at {p.name(dof)}: with the boundary DOFs held the "
                "interior can still move freely (singular K_ii); the reference "
                "conditions must restrain rigid motion"
            )
        psi[interior] = -np.linalg.solve(Kii, p.K[interior, b])
    return p.expand(psi)


def _residual_constraint(p: _Problem, dof: int, others, Phi) -> np.ndarray:
    psi = _constraint(p, dof, others)
    if Phi.shape[1]:
        if p.sparse:
            Mpsi = np.zeros(p.structure.ndof)
            Mpsi[p.free] = p.M @ psi[p.free]
        else:
            Mfull = np.zeros((p.structure.ndof, p.structure.ndof))
            Mfull[np.ix_(p.free, p.free)] = p.M
            Mpsi = Mfull @ psi
        psi = psi - Phi @ (Phi.T @ Mpsi)
    return psi
