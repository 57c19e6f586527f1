"""A mechanism: bodies, constraints and forces, and its one state layout.

``Model`` is the builder users touch; ``StateLayout`` is the single owner of
index arithmetic: it hands out named slices (body "rod": coordinates, joint
"B": multipliers) and no other module computes offsets.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexdae.errors import InputError, ModelError, check_name
from flexdae.mbs.bodies import Body
from flexdae.mbs.constraints import Constraint
from flexdae.mbs.forces import Force


@dataclass(frozen=True)
class StateLayout:
    """Where everything lives in q (generalized coordinates) and lambda.

    The DAE state is y = [q, v, lambda] (index 3) or [q, v, lambda, mu] (GGL);
    v has the layout of q. Each body's coordinates are its frame (R_x, R_y,
    theta) followed by its elastic coordinates q_f (Shabana's floating frame
    of reference); what a q_f means in nodal terms (Psi) stays with the body.

    Attributes
    ----------
    bodies : dict[str, slice]
        Slice of each body's coordinates [R_x, R_y, theta, q_f...] in q.
    joints : dict[str, slice]
        Slice of each constraint's multipliers in lambda.
    nq, nc : int
        Number of coordinates and of constraint rows.
    coord_names, row_names : tuple of str
        Names of the coordinates (``"rod.theta"``) and of the constraint rows.
    frames : dict[str, slice]
        Slice of each body's frame coordinates (R_x, R_y, theta) in q.
    elastic : dict[str, slice]
        Slice of each body's elastic coordinates q_f in q (empty for rigid bodies).
    thetas : dict[str, int]
        Index of each body's frame angle theta in q.
    translation_mask, angle_mask, elastic_mask : ndarray of bool, shape (nq,)
        Which coordinates are frame translations [m], frame angles [rad] and
        elastic coordinates (modal units); together they cover q once.
        Read-only.
    """

    bodies: dict
    joints: dict
    nq: int
    nc: int
    coord_names: tuple
    row_names: tuple
    frames: dict = field(default_factory=dict)
    elastic: dict = field(default_factory=dict)
    thetas: dict = field(default_factory=dict)
    translation_mask: np.ndarray = field(default=None, repr=False)
    angle_mask: np.ndarray = field(default=None, repr=False)
    elastic_mask: np.ndarray = field(default=None, repr=False)

    def __post_init__(self):
        # the per-body slices follow from ``bodies`` (frame first, 3 coordinates)
        frames = {n: slice(s.start, s.start + 3) for n, s in self.bodies.items()}
        elastic = {n: slice(s.start + 3, s.stop) for n, s in self.bodies.items()}
        thetas = {n: s.start + 2 for n, s in self.bodies.items()}
        masks = {k: np.zeros(self.nq, dtype=bool) for k in ("translation", "angle", "elastic")}
        for n, s in self.bodies.items():
            masks["translation"][s.start : s.start + 2] = True
            masks["angle"][thetas[n]] = True
            masks["elastic"][elastic[n]] = True
        for k, m in masks.items():
            m.flags.writeable = False
            object.__setattr__(self, f"{k}_mask", m)
        object.__setattr__(self, "frames", frames)
        object.__setattr__(self, "elastic", elastic)
        object.__setattr__(self, "thetas", thetas)

    def size(self, formulation: str) -> int:
        """Number of DAE variables: 2 nq + nc (index 3) or 2 nq + 2 nc (GGL)."""
        return 2 * self.nq + self.nc * (2 if formulation == "ggl" else 1)

    def q(self) -> slice:
        """Slice of the coordinates q in the DAE state y."""
        return slice(0, self.nq)

    def v(self) -> slice:
        """Slice of the velocities v in y."""
        return slice(self.nq, 2 * self.nq)

    def lam(self) -> slice:
        """Slice of the multipliers lambda in y."""
        return slice(2 * self.nq, 2 * self.nq + self.nc)

    def mu(self) -> slice:
        """Slice of the GGL multipliers mu in y (GGL only)."""
        return slice(2 * self.nq + self.nc, 2 * self.nq + 2 * self.nc)

    def body(self, name: str) -> slice:
        """Slice of body ``name``'s coordinates in q."""
        return self._lookup(self.bodies, name)

    def frame(self, name: str) -> slice:
        """Slice of body ``name``'s frame coordinates (R_x, R_y, theta) in q."""
        return self._lookup(self.frames, name)

    def elastic_coordinates(self, name: str) -> slice:
        """Slice of body ``name``'s elastic coordinates q_f in q (empty if rigid)."""
        return self._lookup(self.elastic, name)

    def theta(self, name: str) -> int:
        """Index of body ``name``'s frame angle in q."""
        return self._lookup(self.thetas, name)

    @property
    def frame_indices(self) -> np.ndarray:
        """Indices in q of all frame coordinates, body by body (x, y, theta)."""
        return np.flatnonzero(~self.elastic_mask)

    @property
    def elastic_indices(self) -> np.ndarray:
        """Indices in q of all elastic coordinates."""
        return np.flatnonzero(self.elastic_mask)

    @property
    def theta_indices(self) -> np.ndarray:
        """Indices in q of the frame angles, in body order."""
        return np.flatnonzero(self.angle_mask)

    def _lookup(self, table, name):
        try:
            return table[name]
        except KeyError:
            raise ModelError(f"no body {name!r} (bodies: {sorted(self.bodies)})") from None

    def joint(self, name: str) -> slice:
        """Slice of joint ``name``'s multipliers in lambda."""
        try:
            return self.joints[name]
        except KeyError:
            raise ModelError(f"no joint {name!r} (joints: {sorted(self.joints)})") from None

    def state_names(self, formulation: str) -> list[str]:
        """Names of the DAE variables, in the order of y."""
        names = [f"q[{c}]" for c in self.coord_names] + [f"v[{c}]" for c in self.coord_names]
        names += [f"Phi[{r}]" for r in self.row_names]
        if formulation == "ggl":
            names += [f"dPhi[{r}]" for r in self.row_names]
        return names


class Model:
    """Builder of a planar mechanism.

    >>> m = Model("pendulum")
    >>> m.add(RigidBody("bob", 1.0, 1e-3, points={"pin": (-1, 0)}))   # doctest: +SKIP
    >>> m.add(Revolute("O", ("bob", "pin"), ground=(0, 0)), Gravity())  # doctest: +SKIP
    """

    def __init__(self, name: str = "model"):
        self.name = check_name("Model", name)
        self.bodies: list[Body] = []
        self.constraints: list[Constraint] = []
        self.forces: list[Force] = []

    def add(self, *items) -> Model:
        """Add bodies, constraints and forces; returns the model for chaining."""
        for item in items:
            if isinstance(item, Body):
                self._unique(item.name, [b.name for b in self.bodies], "body")
                self.bodies.append(item)
            elif isinstance(item, Constraint):
                self._unique(item.name, [c.name for c in self.constraints], "joint")
                self.constraints.append(item)
            elif isinstance(item, Force):
                self._unique(item.name, [f.name for f in self.forces], "force")
                self.forces.append(item)
            else:
                raise InputError(
                    f"model {self.name!r}: cannot add {item!r}; add bodies, constraints or forces"
                )
        return self

    @staticmethod
    def _unique(name, existing, what):
        if not isinstance(name, str) or not name:
            raise InputError(f"{what} name must be a non-empty string, got {name!r}")
        if name in existing:
            raise ModelError(f"{what} name {name!r} is used twice")

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise ModelError(f"model {self.name!r} has no body {name!r}")

    def layout(self) -> StateLayout:
        if not self.bodies:
            raise ModelError(f"model {self.name!r} has no bodies")
        bodies, names, off = {}, [], 0
        for b in self.bodies:
            bodies[b.name] = slice(off, off + b.n_coords)
            names += [f"{b.name}.x", f"{b.name}.y", f"{b.name}.theta"]
            labels = getattr(getattr(b, "modes", None), "labels", ())
            names += [f"{b.name}.q[{lab}]" for lab in labels]
            off += b.n_coords
        index = {b.name: (i, b) for i, b in enumerate(self.bodies)}
        joints, rows, coff = {}, [], 0
        for c in self.constraints:
            rc = c.resolve(index)
            joints[c.name] = slice(coff, coff + rc.nrows)
            rows += [f"{c.name}.{r}" for r in rc.row_names]
            coff += rc.nrows
        return StateLayout(bodies, joints, off, coff, tuple(names), tuple(rows))

    def initial_coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """q0, v0 from the bodies' given poses (elastic coordinates zero)."""
        q = np.concatenate(
            [np.concatenate([b.position, [b.angle], np.zeros(b.n_elastic)]) for b in self.bodies]
        )
        v = np.concatenate(
            [
                np.concatenate([b.velocity, [b.angular_velocity], np.zeros(b.n_elastic)])
                for b in self.bodies
            ]
        )
        return q, v
