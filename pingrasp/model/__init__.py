"""The model layer: hands, objects, contacts, stiffness and the grasp state.

Modules, lowest first: :mod:`~pingrasp.model.spatial` (spatial algebra),
:mod:`~pingrasp.model.urdf` (URDF reading, mimic joints, reduction, re-rooting),
:mod:`~pingrasp.model.fingers` (finger chains, tip detection, hands inside robots),
:mod:`~pingrasp.model.catalogue` (shipped and example-robot-data hands),
:mod:`~pingrasp.model.ik` (inverse kinematics), :mod:`~pingrasp.model.hand` (the
:class:`~pingrasp.model.hand.Hand`), :mod:`~pingrasp.model.objects` (shapes and poses),
:mod:`~pingrasp.model.contact` (contact frames, grasp maps, cones),
:mod:`~pingrasp.model.stiffness`, :mod:`~pingrasp.model.grasp` (the grasp state) and
:mod:`~pingrasp.model.authoring` (building a grasp from a few choices). The model layer
imports only the base modules (:mod:`pingrasp.exceptions`, :mod:`pingrasp.constants`,
:mod:`pingrasp.safety`).
"""
