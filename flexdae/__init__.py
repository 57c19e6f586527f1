"""flexdae: planar flexible multibody dynamics as residual DAEs on SUNDIALS IDA.

Pipeline: fe (beam elements) -> modes (reduced bases, invariants) -> bodies ->
constraints, forces -> model (state layout) -> dae (residual, Jacobian) ->
solve (IDA) -> results.
"""

from . import scene
from .bodies import Damping, FlexibleBody, RigidBody
from .constraints import Driver, Motion, Prismatic, Revolute, Weld
from .errors import (
    ConstraintError,
    FlexdaeError,
    InitialConditionError,
    InputError,
    MeshError,
    ModelError,
    ModeSetError,
    SolverError,
)
from .fe import Beam, Material, Section
from .forces import Gravity, PointForce, SpringDamper, TorsionalSpringDamper
from .model import Model
from .modes import ModeSet, craig_bampton, mode_set
from .results import Results

__version__ = "0.1.0"


def simulate(model, t_end, **options):
    """Integrate ``model`` to ``t_end``; see ``flexdae.solve.simulate``."""
    from .solve import simulate as _simulate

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
