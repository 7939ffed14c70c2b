"""Visualisation: static figures with matplotlib (:mod:`pingrasp.viz.plots`).

The plotting functions draw on matplotlib axes and use :class:`matplotlib.figure.Figure`
directly (no ``pyplot``, no display, no global backend change), so they run headless.
matplotlib is optional: ``pip install "pingrasp[plots]"``.
"""

from __future__ import annotations

__all__ = ["plots"]
