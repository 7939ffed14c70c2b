"""pingrasp: energy-based stability analysis for compliant multi-fingered hands.

The method of Vollhardt et al., *Energy-based stability analysis for grasp selection with
compliant multi-fingered hands* (ECC 2019), generalised to any hand given as a URDF and
solved on the exact large-displacement model. Physics, frames and signs: MODEL.md.
"""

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
from .stability import StabilityResult, analyse, max_disturbance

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
    "PinGraspError",
    "Pose",
    "Shape",
    "SolverError",
    "Space",
    "Sphere",
    "StabilityResult",
    "UnknownNameError",
    "analyse",
    "dump_grasp",
    "load_grasp",
    "load_grasp_file",
    "max_disturbance",
]
__version__ = "0.1.0"
