"""Joint coordinates: what a joint lets move, over a run's output times.

A revolute joint lets body a turn relative to body b (or to the ground): its
coordinate is the relative angle theta_a - theta_b [rad] of the two body
frames and its rate w_a - w_b [rad/s] (the sign convention of
``TorsionalSpringDamper`` and ``Torque``). For a flexible body the frame's
angle is meant (its reference conditions define the frame; the section's own
rotation at the pin adds the elastic slope there). A prismatic joint lets a
body point slide along its line: the coordinate is the distance along the
line's direction from its origin point, (r_P - origin) . d [m], and its rate
v_P . d [m/s]. A weld lets nothing move; a driver's coordinate is the one it
prescribes (``Results.coordinates``).

Like ``flexdae.post.energy.energy_balance`` this needs the model that was
simulated (for the joints' definitions).
"""

from __future__ import annotations

import numpy as np

from flexdae.errors import InputError, ModelError

__all__ = ["joint_coordinates"]


def joint_coordinates(results, model, joint: str) -> dict:
    """The coordinate of one joint and its rate at every output time.

    Parameters
    ----------
    results : Results
        A run of ``model``.
    model : Model
    joint : str
        A revolute or prismatic joint of ``model``.

    Returns
    -------
    dict of ndarray, shape (T,)
        Revolute: ``angle`` [rad] and ``rate`` [rad/s]; prismatic: ``slide`` [m]
        and ``rate`` [m/s] (module docstring).

    Raises
    ------
    ModelError
        If ``model`` has no such joint, or it is of a kind that has no coordinate.
    InputError
        If ``results`` are not a run of ``model`` (another state layout).
    """
    from flexdae.mbs.constraints import Prismatic, Revolute

    constraints = {c.name: c for c in model.constraints}
    if joint not in constraints:
        raise ModelError(
            f"joint_coordinates: model {model.name!r} has no joint {joint!r} "
            f"(joints: {sorted(constraints)})"
        )
    c = constraints[joint]
    layout = model.layout()
    Q, V = np.asarray(results.q), np.asarray(results.v)
    if Q.shape[1:] != (layout.nq,):
        raise InputError(
            f"joint_coordinates: results have {Q.shape[1]} coordinates, model {model.name!r} "
            f"has {layout.nq}: pass the model that was simulated"
        )
    if isinstance(c, Revolute):
        sa = layout.body(c.a[0])
        angle, rate = Q[:, sa.start + 2].copy(), V[:, sa.start + 2].copy()
        if c.b is not None:
            sb = layout.body(c.b[0])
            angle -= Q[:, sb.start + 2]
            rate -= V[:, sb.start + 2]
        return {"angle": angle, "rate": rate}
    if isinstance(c, Prismatic):
        body = next(b for b in model.bodies if b.name == c.a[0])
        op = body.point(c.a[1])
        s = layout.body(body.name)
        q, v = Q[:, s], V[:, s]
        th, w = q[:, 2], v[:, 2]
        local = op.s0[None, :] + q[:, 3:] @ op.E.T  # (T, 2) body frame
        local_rate = v[:, 3:] @ op.E.T
        cos, sin = np.cos(th), np.sin(th)
        rot = np.stack(
            [cos * local[:, 0] - sin * local[:, 1], sin * local[:, 0] + cos * local[:, 1]], 1
        )
        rot_rate = np.stack(
            [
                cos * local_rate[:, 0] - sin * local_rate[:, 1],
                sin * local_rate[:, 0] + cos * local_rate[:, 1],
            ],
            1,
        )
        r = q[:, :2] + rot
        rv = v[:, :2] + w[:, None] * np.stack([-rot[:, 1], rot[:, 0]], 1) + rot_rate
        d = c.direction
        return {"slide": (r - c.origin[None, :]) @ d, "rate": rv @ d}
    raise ModelError(
        f"joint_coordinates: joint {joint!r} is a {c.kind} joint, which lets nothing move "
        "(revolute and prismatic joints have coordinates)"
    )
