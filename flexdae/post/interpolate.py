"""Fields between output nodes and output times: what drawing a run needs.

``centre_line``: a beam's deformed centre line between its nodes is the
finite-element field itself: the transverse displacement is the element's
cubic Hermite interpolation of the nodal translations and rotations
(Euler-Bernoulli element, ``flexdae.fem.beam.shape_functions``), the axial one
linear, so a four-element rod is the smooth curve the model represents, not a
polygon. ``nearest_times``: the frames of one run matched to another's times.
"""

from __future__ import annotations

import numpy as np

from flexdae.fem.beam import shape_functions

__all__ = ["centre_line", "nearest_times"]


def centre_line(
    reference: np.ndarray,
    displacement: np.ndarray,
    rotation: np.ndarray,
    *,
    magnify: float = 1.0,
    refine: int = 8,
) -> np.ndarray:
    """Deformed centre line of a beam, shape (elements * refine + 1, 2) [m].

    r(xi) = R + A (s0(xi) + k S(xi) u_e) on each element, with A the rotation
    of the undeformed chord (node 1 to node n) and k = ``magnify``.

    Parameters
    ----------
    reference : ndarray, shape (n, 2)
        Undeformed node positions carried by the body frame, R + A s0_j [m].
    displacement : ndarray, shape (n, 2)
        Nodal translations u_j in the body frame [m].
    rotation : ndarray, shape (n,)
        Nodal rotations [rad].
    magnify : float
        Deformation magnification k.
    refine : int
        Points per element (>= 1); the element ends are nodes.
    """
    ref = np.asarray(reference, float)[:, :2]
    u = np.asarray(displacement, float)[:, :2]
    rot = np.asarray(rotation, float)
    axis = ref[-1] - ref[0]
    axis = axis / np.linalg.norm(axis)
    A = np.array([[axis[0], -axis[1]], [axis[1], axis[0]]])
    xi = np.linspace(0.0, 1.0, int(refine) + 1)
    out = [ref[:1]]
    for e in range(len(ref) - 1):
        Le = np.linalg.norm(ref[e + 1] - ref[e])
        ue = np.array([u[e, 0], u[e, 1], rot[e], u[e + 1, 0], u[e + 1, 1], rot[e + 1]])
        s = np.column_stack([xi * Le, np.zeros_like(xi)]) + magnify * (shape_functions(xi, Le) @ ue)
        out.append((ref[e] + s @ A.T)[1:])
    return np.vstack(out)


def nearest_times(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """For each of ``at``, the index of the nearest of the sorted ``times`` (a tie
    takes the earlier), shape (len(at),)."""
    times, at = np.asarray(times, float), np.asarray(at, float)
    j = np.searchsorted(times, at).clip(0, len(times) - 1)
    jm = (j - 1).clip(0)
    return np.where(np.abs(times[jm] - at) <= np.abs(times[j] - at), jm, j)
