"""flexdae: planar flexible multibody dynamics as residual DAEs on SUNDIALS IDA.

Pipeline: fe (beam elements; plane meshes and their couplings) -> modes
(reduced bases, invariants) -> bodies -> constraints, forces -> model (state
layout) -> dae (residual, Jacobian) -> solve (IDA) -> results.

Node numbering: a node named by one number is numbered 1..n, everywhere: a
joint or a force at ``("rod", 5)``, the DOF names ``"5y"``, ``Results.deformation(
"rod", node=5)`` and ``node_positions``, ``PlaneMesh.node_number(point)``, the
errors. Arrays over nodes are in node order, numpy-indexed from 0: node k is
``Results.deformation("rod")[:, k - 1]`` and ``mesh.points[k - 1]``; a mesh's
node sets (``node_set``, ``nodes_in_box``, ``nearest_node``, what ``Coupling``
takes) are such 0-based index arrays.
"""

import functools

from flexdae import scene
from flexdae.errors import (
    ConstraintError,
    FlexdaeError,
    InitialConditionError,
    InputError,
    MeshError,
    ModelError,
    ModeSetError,
    OutputError,
    ResultsFileError,
    RunInterrupted,
    SolverError,
)
from flexdae.fem.beam import Beam, Material, Section
from flexdae.fem.coupling import CoupledModel, Coupling
from flexdae.fem.plane import PlaneElastic, PlaneMesh, read_mesh, write_mesh
from flexdae.fem.strip import strip_mesh
from flexdae.mbs.bodies import Damping, FlexibleBody, RigidBody
from flexdae.mbs.constraints import Driver, Motion, Prismatic, Revolute, Weld
from flexdae.mbs.forces import Gravity, PointForce, SpringDamper, Torque, TorsionalSpringDamper
from flexdae.mbs.model import Model
from flexdae.modes.sets import ModeSet, craig_bampton, mode_set
from flexdae.modes.stiffening import THEORIES as BEAM_THEORIES
from flexdae.post.joints import joint_coordinates
from flexdae.post.results import Results, Status
from flexdae.solve import ida as _ida

__version__ = "0.1.0"


@functools.wraps(_ida.simulate)
def simulate(model, t_end, *args, **options):
    # flexdae.solve.ida.simulate with its keyword-only options; a wrong name
    # or a positional option is an InputError naming it (did you mean ...?),
    # not Python's TypeError
    _ida.check_option_names(args, options)
    return _ida.simulate(model, t_end, **options)


__all__ = [
    "BEAM_THEORIES",
    "Beam",
    "CoupledModel",
    "Coupling",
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
    "PlaneElastic",
    "PlaneMesh",
    "Motion",
    "PointForce",
    "Prismatic",
    "Results",
    "Revolute",
    "RigidBody",
    "Section",
    "OutputError",
    "ResultsFileError",
    "RunInterrupted",
    "SolverError",
    "SpringDamper",
    "Status",
    "Torque",
    "TorsionalSpringDamper",
    "Weld",
    "joint_coordinates",
    "craig_bampton",
    "mode_set",
    "read_mesh",
    "scene",
    "simulate",
    "strip_mesh",
    "write_mesh",
]
