"""A model's constants gathered once into the packed arrays the equations read.

``assemble(model, layout)`` walks the bodies, the resolved constraints and the
resolved forces a single time and returns ``Assembled``: the three flat arrays
(``I`` int, ``R`` float, ``Z`` complex) whose fields are numbered in
``flexdae.dae.equations`` (``B_QS``, ``M_K``, ...), plus what cannot be packed
because it is a user's Python callable of time: the prescribed motions of the
drivers and the time-dependent point loads. ``Assembled.inputs(t)`` evaluates
those for an array of times.

Packing is generic: a field is an array; ``pack`` lays the fields end to end
in the array of their kind and writes a table (offset, size) per field at the
head of ``I``, which ``equations.ivec``/``rvec``/``zvec`` read. Three arrays
instead of dozens keep the call into compiled code cheap (numba checks the
type of every argument on each call).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from flexdae.dae import equations as eq
from flexdae.errors import ModelError
from flexdae.mbs.model import StateLayout
from flexdae.modes.stiffening import GAUSS_W, BeamEnergy


def pack(fields: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lay out ``{field number: array}`` into (I, R, Z); see the module docstring."""
    n = eq.N_FIELDS
    table = np.zeros(1 + 2 * n, dtype=np.int64)
    table[0] = n
    parts = {"i": [], "r": [], "z": []}
    offset = {"i": table.size, "r": 0, "z": 0}
    for k in range(n):
        a = np.asarray(fields[k]).ravel()
        kind = "z" if np.iscomplexobj(a) else ("i" if a.dtype.kind in "iub" else "r")
        table[1 + 2 * k] = offset[kind]
        table[2 + 2 * k] = a.size
        parts[kind].append(a)
        offset[kind] += a.size

    def cat(kind, dtype):
        return np.ascontiguousarray(np.concatenate([np.zeros(0, dtype)] + parts[kind]), dtype)

    I = np.concatenate([table, cat("i", np.int64)])
    return I, cat("r", np.float64), cat("z", np.complex128)


def _ints(values) -> np.ndarray:
    return np.asarray(values, dtype=np.int64).reshape(-1)


def _reals(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).reshape(-1)


def _cplx(values) -> np.ndarray:
    return np.asarray(values, dtype=np.complex128).reshape(-1)


def _c2(v) -> complex:
    v = np.reshape(np.asarray(v, float), 2)
    return complex(v[0], v[1])


def _erow(E) -> np.ndarray:
    """A (2, m) body-frame matrix as the complex row E_x + i E_y."""
    E = np.asarray(E, float).reshape(2, -1)
    return E[0] + 1j * E[1]


def body_pattern(body, energy=None):
    """The compressed-row pattern (row pointer (m + 1,), columns (nnz,)) that the
    equations store a body's G, M_ff, K and D on (``equations.body_pattern``): the union
    of their nonzeros and, with a nonlinear beam ``energy``, of its tangent's (each
    element couples the coordinates its DOFs take part in; ``BeamEnergy``), and the
    diagonal. Dense or sparse matrices; none is densified."""
    m = body.n_elastic
    if m == 0:
        return np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    inv = body.inv
    union = sp.csr_array(sp.eye_array(m))
    for A in (inv.G, inv.M_ff, body.K, body.D):
        union = union + abs(sp.csr_array(A))
    if energy is not None:
        Psi = np.asarray(energy.Psi)
        ne = energy.elements
        nz = np.abs(Psi) > 0
        # element e: DOFs 3e .. 3e + 5 of the basis rows
        S = np.zeros((ne, m), dtype=bool)
        for e in range(ne):
            S[e] = nz[3 * e : 3 * e + 6].any(axis=0)
        Ss = sp.csr_array(S.astype(float))
        union = union + Ss.T @ Ss
    union = sp.csr_array(union)
    union.sum_duplicates()
    union.sort_indices()
    return union.indptr.astype(np.int64), union.indices.astype(np.int64)


def on_pattern(A, ptr, cols) -> np.ndarray:
    """The values of A (dense or sparse, (m, m)) at a pattern's entries, (nnz,)."""
    m = ptr.size - 1
    rows = np.repeat(np.arange(m), np.diff(ptr))
    if sp.issparse(A):
        return np.asarray(sp.csr_array(A)[rows, cols], dtype=float).reshape(-1)
    return np.asarray(A, dtype=float)[rows, cols] if m else np.zeros(0)


def evaluate(fn, t: np.ndarray, shape: tuple) -> np.ndarray:
    """fn at the times t (T,), each value of ``shape``: one vectorized call where fn
    accepts an array of times and returns the right shape, one call per time otherwise."""
    T = t.size
    try:
        out = np.asarray(fn(t), dtype=float)
        if out.shape in ((), shape):  # a constant: the same at every time
            return np.broadcast_to(out, (T, *shape)).copy()
        if out.shape == (T, *shape) or (shape == () and out.shape == (T,)):
            return out.reshape((T, *shape))
        if shape == (2,) and out.shape == (2, T):
            return out.T.copy()
    except Exception:  # noqa: BLE001 - a scalar function (if t < ...): call per time
        pass
    return np.array([np.asarray(fn(float(tk)), float).reshape(shape) for tk in t]).reshape(
        (T, *shape)
    )


@dataclass(frozen=True)
class Assembled:
    """The packed model and its time-dependent inputs.

    Attributes
    ----------
    I, R, Z : ndarray
        Packed constants (``pack``).
    nq, nc, npt, N_ggl, N_index3 : int
    motions : tuple of (slice, Motion)
        Constraint rows with a prescribed motion.
    loads : tuple of (int, callable, bool)
        Time-dependent point loads: point index, F(t) -> (2,), body frame?
    F_const : ndarray, shape (npt,) complex
        Constant global point forces (point loads, gravity at the mass centres);
        conservative: the potential of ``equations.potential``.
    torques : tuple of (int, int, callable, bool)
        Applied moments: q index of theta_a, of theta_b (-1: the ground), M(t) or
        M(t, angle, rate), whether it takes the state (``flexdae.dae.system``
        adds them to the equations: Python callables, like the loads).
    point_names : tuple of str
        What each point is, for messages.
    """

    I: np.ndarray
    R: np.ndarray
    Z: np.ndarray
    nq: int
    nc: int
    npt: int
    motions: tuple
    loads: tuple
    F_const: np.ndarray
    point_names: tuple
    torques: tuple = ()

    def inputs_at(self):
        """A fast ``fn(t) -> (f, df, Fg, Fb)`` for one time (each (1, n)): the IDA
        callbacks' inputs, in preallocated arrays (overwritten by the next call)."""
        f = np.zeros((1, self.nc))
        df = np.zeros((1, self.nc))
        Fg = self.F_const[None, :].copy()
        Fb = np.zeros((1, self.npt), dtype=complex)
        f0, df0 = f[0], df[0]  # 1-d views: scalar stores are the cheapest numpy writes
        motions = [
            (r, mo.f, mo.df) for rows, mo in self.motions for r in range(rows.start, rows.stop)
        ]
        loads = [(k, fn, body_frame) for k, fn, body_frame in self.loads]
        const = self.F_const

        def at(t):
            for r, fn, dfn in motions:
                f0[r] = fn(t)
                df0[r] = dfn(t)
            if loads:
                Fg[0] = const
                Fb[0] = 0.0
                for k, fn, body_frame in loads:
                    F = fn(t)
                    Fc = complex(F[0], F[1])
                    if body_frame:
                        Fb[0, k] += Fc
                    else:
                        Fg[0, k] += Fc
            return f, df, Fg, Fb

        return at

    def inputs(self, t: np.ndarray):
        """f, f', f'' (T, nc) and the global and body-frame point forces Fg, Fb (T, npt)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        T = t.size
        f = np.zeros((T, self.nc))
        df = np.zeros((T, self.nc))
        ddf = np.zeros((T, self.nc))
        for rows, mo in self.motions:
            f[:, rows] = evaluate(mo.f, t, ())[:, None]
            df[:, rows] = evaluate(mo.df, t, ())[:, None]
            ddf[:, rows] = evaluate(mo.ddf, t, ())[:, None]
        Fg = np.repeat(self.F_const[None, :], T, axis=0)
        Fb = np.zeros((T, self.npt), dtype=complex)
        for k, fn, body_frame in self.loads:
            F = evaluate(fn, t, (2,))
            Fc = F[:, 0] + 1j * F[:, 1]
            if body_frame:
                Fb[:, k] += Fc
            else:
                Fg[:, k] += Fc
        return f, df, ddf, Fg, Fb


def massless(body) -> np.ndarray:
    """1 for each elastic coordinate of ``body`` without inertia (``ModeSet.massless``),
    0 otherwise, shape (m,); none for a rigid body."""
    modes = getattr(body, "modes", None)
    if modes is None:
        return np.zeros(body.n_elastic, dtype=np.int64)
    return modes.massless.astype(np.int64)


def quasi_static(body) -> np.ndarray:
    """1 for each quasi-static elastic coordinate of ``body`` (``FlexibleBody``,
    ``quasi_static_above``), 0 otherwise, shape (m,); none for a rigid body."""
    mask = getattr(body, "quasi_static", None)
    if mask is None:
        return np.zeros(body.n_elastic, dtype=np.int64)
    return np.asarray(mask, dtype=np.int64)


class _Forces:
    """What the packers of the applied forces fill in (``PACKERS``)."""

    def __init__(self, qs, point):
        self.qs = qs  # first coordinate of each body in q
        self.point = point  # point(body, s0, E, name) -> its index
        self.loads = []  # (point, F(t), body frame?) of the time-dependent loads
        self.F_const = {}  # point -> constant global force (conservative)
        self.springs = []  # (point a, point b or -1, ground point, k, c, l0)
        self.torsions = []  # (q index of theta_a, of theta_b or -1, k, c, angle0)
        self.torques = []  # (q index of theta_a, of theta_b or -1, M(...), of the state?)


def _pack_gravity(f, p: _Forces) -> None:
    """m g at each body's mass centre: a constant global point force."""
    for i, m, c0, C, _n in f.items:
        k = p.point(i, np.asarray(c0) / m, np.asarray(C) / m, f"gravity {f.name!r}")
        p.F_const[k] = p.F_const.get(k, 0) + m * _c2(f.g)


def _pack_constant_point_force(f, p: _Forces) -> None:
    k = p.point(f.i, f.kin.s0, f.kin.E, f"force {f.name!r}")
    p.F_const[k] = p.F_const.get(k, 0) + _c2(f.fn(0.0))


def _pack_point_force(f, p: _Forces) -> None:
    k = p.point(f.i, f.kin.s0, f.kin.E, f"force {f.name!r}")
    p.loads.append((k, f.fn, bool(f.body_frame)))


def _pack_spring(f, p: _Forces) -> None:
    ends = [p.point(i, kin.s0, kin.E, f"spring {f.name!r}") for i, kin in f.ends]
    ground = 0j if f.ground is None else _c2(f.ground)
    p.springs.append((ends[0], ends[1] if len(ends) == 2 else -1, ground, f.k, f.c, f.l0))


def _pack_torsion(f, p: _Forces) -> None:
    idx = [p.qs[i] + 2 for i, _n in f.idx]
    p.torsions.append((idx[0], idx[1] if len(idx) == 2 else -1, f.k, f.c, f.a0))


def _pack_torque(f, p: _Forces) -> None:
    idx = [p.qs[i] + 2 for i in f.idx]
    p.torques.append((idx[0], idx[1] if len(idx) == 2 else -1, f.fn, bool(f.state)))


# each kind of resolved force (``kind`` of flexdae.mbs.forces' resolved classes) and the
# function that lays it out in the packed arrays
PACKERS = {
    "gravity": _pack_gravity,
    "constant_point_force": _pack_constant_point_force,
    "point_force": _pack_point_force,
    "spring": _pack_spring,
    "torsion": _pack_torsion,
    "torque": _pack_torque,
}


def assemble(model, layout: StateLayout, constraints, forces) -> Assembled:
    """Pack a model (its bodies, resolved constraints and resolved forces).

    Parameters
    ----------
    model : flexdae.mbs.model.Model
    layout : StateLayout
    constraints : list of ResolvedConstraint
    forces : list of resolved forces (``Force.resolve``)
    """
    bodies = model.bodies
    nb = len(bodies)
    qs = [layout.body(b.name).start for b in bodies]
    ms = [b.n_elastic for b in bodies]
    foff = np.concatenate([[0], np.cumsum(ms)])[:-1]
    energies = {}
    for i, b in enumerate(bodies):
        en = getattr(b, "stiffening", None)
        if isinstance(en, BeamEnergy):
            energies[i] = en
    patterns = [body_pattern(b, energies.get(i)) for i, b in enumerate(bodies)]
    moff = np.concatenate([[0], np.cumsum([c.size for _, c in patterns])])[:-1]
    inv = [b.inv for b in bodies]
    F = {}
    F[eq.B_QS], F[eq.B_M], F[eq.B_FOFF], F[eq.B_MOFF] = (
        _ints(qs),
        _ints(ms),
        _ints(foff),
        _ints(moff),
    )
    F[eq.B_MASS] = _reals([i.mass for i in inv])
    F[eq.B_J0] = _reals([i.J0 for i in inv])
    F[eq.B_C0] = _cplx([_c2(i.c0) for i in inv])
    F[eq.F_C] = _cplx(np.concatenate([_erow(i.C) for i in inv]))
    F[eq.F_CSQ] = _reals(np.concatenate([np.reshape(i.c_sq, -1) for i in inv]))
    F[eq.F_B0] = _reals(np.concatenate([np.reshape(i.b0, -1) for i in inv]))

    def values(matrices):
        return _reals(
            np.concatenate([np.zeros(0)] + [on_pattern(A, *p) for A, p in zip(matrices, patterns)])
        )

    F[eq.M_G] = values([i.G for i in inv])
    F[eq.M_MFF] = values([i.M_ff for i in inv])
    F[eq.M_K] = values([b.K for b in bodies])
    F[eq.M_D] = values([b.D for b in bodies])
    F[eq.M_PTR] = _ints(np.concatenate([p for p, _ in patterns]))
    F[eq.M_COL] = _ints(np.concatenate([np.zeros(0, np.int64)] + [c for _, c in patterns]))

    # points: joint points, then load points, gravity's mass centres, spring ends
    pts: list = []  # (body, s0 complex, E row complex, name)

    def point(body: int, s0, E, name: str) -> int:
        pts.append((body, _c2(s0), _erow(E), name))
        return len(pts) - 1

    coords: list = []  # q index of each coordinate primitive
    Lr, Lc, Lv, c = [], [], [], []
    motions = []
    for rc in constraints:
        rows = layout.joint(rc.name)
        c.extend(np.reshape(rc.c, -1))
        if rc.motion is not None:
            motions.append((rows, rc.motion))
        for tm in rc.terms:
            Lb = np.asarray(tm.L, float)
            if tm.kin.dim == 2:
                k = point(tm.body, tm.kin.s0, tm.kin.E, f"joint {rc.name!r}")
                cols = [2 * k, 2 * k + 1]
            else:
                coords.append(qs[tm.body] + tm.kin.k)
                cols = [("c", len(coords) - 1)]  # a column number once npt is known
            for i in range(Lb.shape[0]):
                for j, col in enumerate(cols):
                    if Lb[i, j] != 0:
                        Lr.append(rows.start + i)
                        Lc.append(col)
                        Lv.append(Lb[i, j])
    packed = _Forces(qs, point)
    for f in forces:
        packer = PACKERS.get(getattr(f, "kind", None))
        if packer is None:
            raise ModelError(
                f"force {f.name!r}: flexdae.dae.arrays has no packer for its kind "
                f"{getattr(f, 'kind', None)!r} (known: {sorted(PACKERS)})"
            )
        packer(f, packed)
    loads, F_const, springs, torsions = (
        packed.loads,
        packed.F_const,
        packed.springs,
        packed.torsions,
    )
    vks = []
    npt = len(pts)
    Lc = [col if isinstance(col, int) else 2 * npt + col[1] for col in Lc]
    F[eq.P_B] = _ints([p[0] for p in pts])
    F[eq.P_S0] = _cplx([p[1] for p in pts])
    F[eq.P_EOFF] = _ints(np.concatenate([[0], np.cumsum([p[2].size for p in pts])])[:-1])
    F[eq.P_E] = _cplx(np.concatenate([np.zeros(0, complex)] + [p[2] for p in pts]))
    nprim = 2 * npt + len(coords)
    L = np.zeros((layout.nc, nprim))
    for r, col, val in zip(Lr, Lc, Lv):
        L[r, col] += val
    F[eq.L_D] = _reals(L)
    F[eq.C_C] = _reals(c)
    F[eq.CRD] = _ints(coords)
    F[eq.S_PA] = _ints([s[0] for s in springs])
    F[eq.S_PB] = _ints([s[1] for s in springs])
    F[eq.S_G] = _cplx([s[2] for s in springs])
    F[eq.S_K] = _reals([s[3] for s in springs])
    F[eq.S_C] = _reals([s[4] for s in springs])
    F[eq.S_L0] = _reals([s[5] for s in springs])
    F[eq.T_A] = _ints([s[0] for s in torsions])
    F[eq.T_B] = _ints([s[1] for s in torsions])
    F[eq.T_K] = _reals([s[2] for s in torsions])
    F[eq.T_C] = _reals([s[3] for s in torsions])
    F[eq.T_A0] = _reals([s[4] for s in torsions])
    bu_all, bv_all, psi_all, sel_all, ke_all, poff = [], [], [], [], [], 0
    for i, b in enumerate(bodies):
        en = getattr(b, "stiffening", None)
        if not isinstance(en, BeamEnergy):
            continue
        kind, pointwise, eale, bu, bv, _gw, le, ke = en.element_data()
        vks.append((i, en.elements, pointwise, poff, eale, kind, le))
        bu_all.append(bu.ravel())
        bv_all.append(bv.ravel())
        ke_all.append(ke.ravel())
        psi_all.append(en.Psi.ravel())
        sel_all.append(en.sel)
        poff += en.Psi.size
    F[eq.V_BODY] = _ints([v[0] for v in vks])
    F[eq.V_NE] = _ints([v[1] for v in vks])
    F[eq.V_POINTWISE] = _ints([v[2] for v in vks])
    F[eq.V_POFF] = _ints([v[3] for v in vks])
    F[eq.V_EALE] = _reals([v[4] for v in vks])
    F[eq.V_KIND] = _ints([v[5] for v in vks])
    F[eq.V_LE] = _reals([v[6] for v in vks])
    F[eq.V_BU] = _reals(np.concatenate([np.zeros(0)] + bu_all))
    F[eq.V_BV] = _reals(np.concatenate([np.zeros(0)] + bv_all))
    F[eq.V_KE] = _reals(np.concatenate([np.zeros(0)] + ke_all))
    F[eq.V_GW] = _reals(GAUSS_W)
    F[eq.V_PSI] = _reals(np.concatenate([np.zeros(0)] + psi_all))
    F[eq.V_SEL] = _ints(np.concatenate([np.zeros(0, int)] + sel_all))
    F[eq.F_MASSLESS] = _ints(np.concatenate([np.zeros(0, int)] + [massless(b) for b in bodies]))
    F[eq.F_QS] = _ints(np.concatenate([np.zeros(0, int)] + [quasi_static(b) for b in bodies]))
    nc = layout.nc
    F[eq.HEAD] = _ints([layout.nq, nc, nb, npt, len(coords), len(springs), len(torsions), len(vks)])
    I, R, Z = pack(F)
    Fc = np.zeros(npt, dtype=complex)
    for k, v in F_const.items():
        Fc[k] = v
    return Assembled(
        I=I,
        R=R,
        Z=Z,
        nq=layout.nq,
        nc=nc,
        npt=npt,
        motions=tuple(motions),
        loads=tuple(loads),
        F_const=Fc,
        point_names=tuple(p[3] for p in pts),
        torques=tuple(packed.torques),
    )
