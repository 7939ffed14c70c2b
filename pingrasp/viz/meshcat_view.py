"""The meshcat viewer under its first name: :mod:`pingrasp.viz.meshcat` (kept for the docs).

Everything here is re-exported from :mod:`pingrasp.viz.meshcat`; new code imports that.
"""

from __future__ import annotations

from .meshcat import *  # noqa: F403
from .meshcat import __all__  # noqa: F401
