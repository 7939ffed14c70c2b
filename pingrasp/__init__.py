"""pingrasp: energy-based stability analysis for compliant multi-fingered hands."""

from .exceptions import PinGraspError
from .hand import Finger, FingerSpec, Hand

__all__ = ["Finger", "FingerSpec", "Hand", "PinGraspError"]
__version__ = "0.1.0"
