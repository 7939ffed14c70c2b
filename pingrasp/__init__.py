"""pingrasp: energy-based stability analysis for compliant multi-fingered hands.

The method of Vollhardt et al., *Energy-based stability analysis for grasp selection with
compliant multi-fingered hands* (ECC 2019), generalised to any hand given as a URDF and
solved on the exact large-displacement model. Physics, frames and signs: docs/model.md;
where each part lives: docs/architecture.md.

The public API: hands, objects and grasps (:class:`Hand`, :class:`Grasp`, the shapes),
grasp files (:func:`load_grasp`, :func:`dump_grasp`), the solvers (:func:`make_solver`,
:func:`analyse`, :func:`max_disturbance`, :class:`StabilityResult`), the selection layer
(:class:`Task`, :class:`Parameterisation`, :func:`sweep`, :func:`optimise`), the
sensitivities and robustness of α_max (:func:`sensitivity`, :func:`robustness`) and the
exceptions.
"""

from .design.optimise import optimise
from .design.parameters import Parameterisation
from .design.robust import robustness
from .design.sensitivity import sensitivity
from .design.sweep import sweep
from .design.task import Task
from .exceptions import (
    ContactError,
    DegenerateGraspError,
    FingerDetectionError,
    IKError,
    InputError,
    InternalForceError,
    ModelLoadError,
    PinGraspError,
    SolverError,
    UnknownNameError,
)
from .io.grasp_reader import GraspFile, load_grasp, load_grasp_file
from .io.grasp_writer import dump_grasp
from .model.contact import Space
from .model.fingers import Finger, FingerSpec
from .model.grasp import Contact, Grasp
from .model.hand import Hand
from .model.objects import Box, Cylinder, Disc, Pose, Shape, Sphere
from .stability import StabilityResult, analyse, make_solver, max_disturbance

__all__ = [
    "Box",
    "Contact",
    "ContactError",
    "Cylinder",
    "DegenerateGraspError",
    "Disc",
    "Finger",
    "FingerDetectionError",
    "FingerSpec",
    "Grasp",
    "GraspFile",
    "Hand",
    "IKError",
    "InputError",
    "InternalForceError",
    "ModelLoadError",
    "Parameterisation",
    "PinGraspError",
    "Pose",
    "Shape",
    "SolverError",
    "Space",
    "Sphere",
    "StabilityResult",
    "Task",
    "UnknownNameError",
    "analyse",
    "dump_grasp",
    "load_grasp",
    "load_grasp_file",
    "make_solver",
    "max_disturbance",
    "optimise",
    "robustness",
    "sensitivity",
    "sweep",
]
__version__ = "0.1.0"
