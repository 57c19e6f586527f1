"""flexdae: planar flexible multibody dynamics as residual DAEs on SUNDIALS IDA.

Pipeline: fe (beam elements) -> modes (reduced bases, invariants) -> bodies ->
constraints, forces -> model (state layout) -> dae (residual, Jacobian) ->
solve (IDA) -> results.
"""

from flexdae import scene
from flexdae.errors import (
    ConstraintError,
    FlexdaeError,
    InitialConditionError,
    InputError,
    MeshError,
    ModelError,
    ModeSetError,
    SolverError,
)
from flexdae.fem.beam import Beam, Material, Section
from flexdae.mbs.bodies import Damping, FlexibleBody, RigidBody
from flexdae.mbs.constraints import Driver, Motion, Prismatic, Revolute, Weld
from flexdae.mbs.forces import Gravity, PointForce, SpringDamper, TorsionalSpringDamper
from flexdae.mbs.model import Model
from flexdae.modes.sets import ModeSet, craig_bampton, mode_set
from flexdae.post.results import Results

__version__ = "0.1.0"


def simulate(model, t_end, **options):
    """Integrate ``model`` to ``t_end``; see ``flexdae.solve.simulate``."""
    from flexdae.solve.ida import simulate as _simulate

    return _simulate(model, t_end, **options)


__all__ = [
    "Beam",
    "ConstraintError",
    "Damping",
    "Driver",
    "FlexdaeError",
    "FlexibleBody",
    "Gravity",
    "InitialConditionError",
    "InputError",
    "Material",
    "MeshError",
    "ModeSet",
    "ModeSetError",
    "Model",
    "ModelError",
    "Motion",
    "PointForce",
    "Prismatic",
    "Results",
    "Revolute",
    "RigidBody",
    "Section",
    "SolverError",
    "SpringDamper",
    "TorsionalSpringDamper",
    "Weld",
    "craig_bampton",
    "mode_set",
    "scene",
    "simulate",
]
