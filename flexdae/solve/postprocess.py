"""The Results fields of an integrated run: index-1 accelerations and multipliers,
joint reactions, drift and energies at every output time (``_postprocess``),
computed in chunks of output times by the batched equations
(``dae.System.outputs_many``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from flexdae.dae.system import System
from flexdae.post.results import BodyInfo

_CHUNK = 2000  # output times per batched post-processing call


def _postprocess(system: System, formulation, t, Y) -> dict:
    """The Results fields computed from the integrated states Y, shape (T, N)."""
    L = system.layout
    T = t.size
    q, v = Y[:, L.q()], Y[:, L.v()]
    a = np.empty_like(q)
    lam = np.empty((T, system.nc))
    dpos, dvel = np.empty(T), np.empty(T)
    energy = {"kinetic": np.empty(T), "strain": np.empty(T), "potential": np.empty(T)}
    # IDA neither error-tests nor converges index-3 velocities (module
    # docstring): measured up to 10 m/s off Phi_q v = -Phi_t on the
    # slider-crank at 300 rpm. They are reported projected; drift keeps theirs.
    project = formulation == "index3"
    if project:
        v = v.copy()
    for k0 in range(0, T, _CHUNK):  # chunks bound the (T, n, n) temporaries
        k1 = min(T, k0 + _CHUNK)
        o = system.outputs_many(t[k0:k1], q[k0:k1], v[k0:k1], project_velocities=project)
        v[k0:k1], a[k0:k1], lam[k0:k1] = o["v"], o["a"], o["lam"]
        dpos[k0:k1], dvel[k0:k1] = o["drift_position"], o["drift_velocity"]
        for key in energy:
            energy[key][k0:k1] = o[key]
    bodies = {}
    for b, s in zip(system.model.bodies, system.sl):
        if hasattr(b, "modes"):  # flexible (possibly with zero modes in view)
            # with its beam theory: the meaning of its nodal rotations at large
            # deflections, which a results file then carries (its probes need it)
            info = BodyInfo.of_modes(b.name, s, b.modes)
            theory = getattr(b, "beam_theory", None)
            bodies[b.name] = info if theory is None else replace(info, beam_theory=theory)
        else:
            bodies[b.name] = BodyInfo(b.name, s, "rigid")
    return {
        "t": t,
        "q": q,
        "v": v,
        "a": a,
        "lam": lam,
        "mu": Y[:, L.mu()] if formulation == "ggl" else None,
        "coord_names": L.coord_names,
        "row_names": L.row_names,
        "bodies": bodies,
        "joints": _joint_reactions(system, lam),
        "drift": {"position": dpos, "velocity": dvel},
        "energy": energy,
    }


def _joint_reactions(system: System, lam: np.ndarray) -> dict:
    """Force and moment ON each body BY each joint over time, -L^T lam (Haug 1989, 6.6).

    Parameters
    ----------
    lam : ndarray, shape (T, nc)

    Returns
    -------
    dict
        ``{joint: {"slice": slice, "bodies": {body: {"force": (T, 2) [N], "moment": (T,) [N m]}}}}``
    """
    T = lam.shape[0]
    joints = {}
    names = [b.name for b in system.model.bodies]
    for c, sl in zip(system.constraints, system.cl):
        per = {}
        for tm in c.terms:
            bname = names[tm.body]
            ent = per.setdefault(bname, {"force": np.zeros((T, 2)), "moment": np.zeros(T)})
            gen = -lam[:, sl] @ tm.L  # (T, dim): -L^T lam, all output times at once
            if tm.kin.dim == 2:
                ent["force"] += gen
            elif tm.kin.k == 2:
                ent["moment"] += gen[:, 0]
            elif tm.kin.k in (0, 1):
                ent["force"][:, tm.kin.k] += gen[:, 0]
        joints[c.name] = {"slice": sl, "bodies": per}
    return joints
