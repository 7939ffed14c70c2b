"""Visualisation: static figures with matplotlib and the meshcat viewer.

:mod:`~pingrasp.viz.plots` and :mod:`~pingrasp.viz.selection_plots` draw on matplotlib
axes and use :class:`matplotlib.figure.Figure` directly (no ``pyplot``, no display, no
global backend change), so they run headless; matplotlib is optional
(``pip install "pingrasp[plots]"``). :mod:`~pingrasp.viz.meshcat` is the 3D viewer
(``pip install "pingrasp[viz]"``). Nothing is imported here: each optional dependency is
loaded only by the module that needs it.
"""
