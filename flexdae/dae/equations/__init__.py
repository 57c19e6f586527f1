"""The equations of motion, written once: every term of the residual, of its
Jacobian and of the post-processed quantities.

This package is the single source of flexdae's dynamics, written as plain
loops over states, bodies, coordinates and points (the ``@njit``-optional
pattern), one module per concern:

- ``fields``: the packed arrays' field numbers and their readers;
- ``kinematics``: body frames, material points, point forces as generalized forces;
- ``constraints``: Phi = L p - c - f(t) and its derivatives;
- ``inertia``: the floating frame's mass matrix, quadratic velocity and elastic forces;
- ``beams``: the beam bodies' nonlinear energies (elements in ``flexdae.fem.beam_vk``,
  ``beam_exact``, ``beam_energy``);
- ``massless``: the rows of the elastic coordinates without inertia;
- ``springs``, ``torsion``: spring-dampers;
- ``entry``: the entry points ``residual``, ``jacobian``, ``outputs``, ``powers``.

``flexdae.dae.compiled`` compiles the modules a scene needs with numba (the
``"numba"`` backend, a few microseconds per residual); imported as it is, this
package runs the same loops as plain Python (the ``"python"`` backend: the same
numbers, ~100 times slower). Nothing else in flexdae evaluates the equations;
``tests/oracle.py`` keeps an independent body-by-body version as a test oracle.

Data: the model's constants arrive packed in three flat arrays ``I``, ``R``,
``Z`` (``fields``; packed by ``flexdae.dae.arrays``). One state is q, v, a
(nq,) (coordinates, velocities, accelerations in the order of
``StateLayout``: per body x, y, theta, then its elastic coordinates).
Planar vectors are complex numbers (``kinematics``).
"""

from flexdae.dae.equations.beams import *  # noqa: F403
from flexdae.dae.equations.constraints import *  # noqa: F403
from flexdae.dae.equations.entry import *  # noqa: F403
from flexdae.dae.equations.fields import *  # noqa: F403
from flexdae.dae.equations.inertia import *  # noqa: F403
from flexdae.dae.equations.kinematics import *  # noqa: F403
from flexdae.dae.equations.massless import *  # noqa: F403
from flexdae.dae.equations.springs import *  # noqa: F403
from flexdae.dae.equations.torsion import *  # noqa: F403
from flexdae.fem.beam_energy import *  # noqa: F403
from flexdae.fem.beam_exact import *  # noqa: F403
from flexdae.fem.beam_vk import *  # noqa: F403
from flexdae.fem.loops import *  # noqa: F403
