"""Check a pingrasp analysis in a physics engine (MuJoCo): ``pip install "pingrasp[sim]"``.

:func:`build_model` writes and compiles the MuJoCo model of a grasp,
:func:`simulate` / :func:`hold` run the loading protocol along a direction,
:func:`extrapolate` fits the engine's α to a point tip and a vanishing ramp rate,
:func:`converged_limit` converges it for a grasp with its own fingertip spheres.
docs/simulate.md describes the settings, the protocol and the extrapolation.
"""

from __future__ import annotations

from .converge import ConvergedLimit, converged_limit
from .extrapolate import Extrapolation, extrapolate
from .mujoco_model import POINT_TIP, SimModel, SimSettings, build_model, import_mujoco
from .protocol import (
    FOLD_PROTOCOL,
    FOLD_TIP_RADIUS,
    FoldBracket,
    RampProtocol,
    fold_bracket,
    hold,
    simulate,
)
from .result import ENGINE_MODES, SimulationResult

__all__ = [
    "ENGINE_MODES",
    "FOLD_PROTOCOL",
    "FOLD_TIP_RADIUS",
    "POINT_TIP",
    "ConvergedLimit",
    "Extrapolation",
    "FoldBracket",
    "RampProtocol",
    "SimModel",
    "SimSettings",
    "SimulationResult",
    "build_model",
    "converged_limit",
    "extrapolate",
    "fold_bracket",
    "hold",
    "import_mujoco",
    "simulate",
]
