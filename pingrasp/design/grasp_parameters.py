"""Grasp parameters beyond :class:`Parameterisation`: the object mass and pose (issue 18).

:class:`GraspParameters` takes the names of :mod:`pingrasp.design.parameters` plus

==================  ==========================================================  =======
name                what it sets                                                unit
==================  ==========================================================  =======
``mass``            the object mass; the base load scales with it (the base     kg
                    load is taken as the weight ``m g``)
``pose.x``, ``.y``, an offset of the object's position along a world axis       m
``pose.z``          (base value 0)
``pose.rx``, ...    a rotation of the object about a world axis through its     rad
                    origin (base value 0)
==================  ==========================================================  =======

A pose offset moves the object with its contact points (material points of the object)
and re-solves the hand by IK from the base configuration so that each finger's contact
point reaches its moved contact point (minimum joint change, as a moved contact in
:class:`Parameterisation`): the same grasp of the object, placed where the object really
is. An unreachable pose raises :class:`~pingrasp.IKError` (a sweep row ``unreachable``).
The contact forces keep their components in the contact frames, which move with the
object, so they stay internal. A planar grasp takes ``pose.x``, ``pose.y``, ``pose.rz``.

It is picklable (a sweep's build function: call it with a dict).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError, UnknownNameError
from ..model.grasp import Grasp
from ..model.objects import Pose
from .parameters import Parameter, Parameterisation, valid_names

Array = NDArray[np.float64]

#: The mass parameter [kg].
MASS = "mass"
#: Pose offsets, world axes: translations [m] then rotations [rad].
POSE_AXES = ("x", "y", "z", "rx", "ry", "rz")
#: Pose names, in axis order.
POSE_NAMES = tuple(f"pose.{a}" for a in POSE_AXES)
_PLANAR_POSE = ("pose.x", "pose.y", "pose.rz")
#: IK tolerance of a moved object [m]: tighter than the contact placement's 1e-10 m, so
#: that differences of the residual in a pose offset (steps of 1e-5 m) are not IK noise.
POSE_IK_TOL = 1e-13


class GraspParameters:
    """Named parameters of :class:`Parameterisation` plus ``mass`` and ``pose.*``.

    Args:
        base: the base grasp.
        names: parameter names.

    Attributes:
        base: the base grasp.
        names: the names, in order.
        inner: the :class:`Parameterisation` of the other names (None if there are none).

    Raises:
        UnknownNameError, InputError: as :class:`Parameterisation`; ``mass`` on a grasp
            without a weight; a pose axis a planar grasp does not have; a name twice.
    """

    def __init__(self, base: Grasp, names: Sequence[str]) -> None:
        if isinstance(names, str):
            names = [names]
        names = list(names)
        if not names:
            raise InputError("params", "expected at least one parameter name")
        for n in set(names):
            if names.count(n) > 1:
                raise InputError("params", f"'{n}' is given twice")
        own = [n for n in names if n == MASS or n.startswith("pose.")]
        for n in own:
            if n.startswith("pose.") and n not in POSE_NAMES:
                raise UnknownNameError("params", n, POSE_NAMES, what="pose parameter")
            if base.space.is_planar and n.startswith("pose.") and n not in _PLANAR_POSE:
                raise InputError("params", f"{n}: a planar grasp moves in x, y and rz only")
        if MASS in names and not (base.mass > 0 and np.any(base.base_load != 0)):
            raise InputError(
                "params", "mass: the grasp has no weight (give the object a mass and gravity)"
            )
        other = [n for n in names if n not in own]
        self.base = base
        self.names: tuple[str, ...] = tuple(names)
        self.inner = Parameterisation(base, other) if other else None

    def __repr__(self) -> str:
        return f"GraspParameters({self.base.name!r}, {list(self.names)!r})"

    @property
    def size(self) -> int:
        """Number of parameters."""
        return len(self.names)

    def parameter(self, name: str) -> Parameter | None:
        """The parsed :class:`Parameter` of a name (None for ``mass`` and ``pose.*``)."""
        if self.inner is None or name not in self.inner.names:
            return None
        return self.inner.parameters[self.inner.names.index(name)]

    def base_values(self) -> Array:
        """The base grasp's value of each parameter, shape (p,) (NaN: no single value)."""
        inner = iter(self.inner.base_values() if self.inner is not None else ())
        out = np.empty(self.size)
        for i, name in enumerate(self.names):
            if name == MASS:
                out[i] = self.base.mass
            elif name.startswith("pose."):
                out[i] = 0.0
            else:
                out[i] = next(inner)
        return out

    def __call__(self, params: Mapping[str, Any]) -> Grasp:
        """The grasp for a dict of values (every name, and only those)."""
        for key in params:
            if key not in self.names:
                raise UnknownNameError("params", str(key), self.names, what="parameter")
        missing = [n for n in self.names if n not in params]
        if missing:
            raise InputError("params", f"no value for {missing}")
        return self.apply([params[n] for n in self.names])

    def apply(self, values: ArrayLike) -> Grasp:
        """The grasp for the given values (in :attr:`names` order).

        Raises:
            IKError: a moved contact or pose cannot be reached.
            InputError: a value out of range (the message names the field).
        """
        try:
            v = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise InputError("values", f"expected {self.size} numbers, got {values!r}") from None
        if v.shape != (self.size,) or not np.all(np.isfinite(v)):
            raise InputError("values", f"expected {self.size} finite values {self.names}")
        by_name = dict(zip(self.names, v, strict=True))
        inner = [by_name[n] for n in self.inner.names] if self.inner is not None else []
        grasp = self.inner.apply(inner) if self.inner is not None else self.base
        rolling = [c.rolling for c in self.base.contacts]
        if [c.rolling for c in grasp.contacts] != rolling:
            # moved contacts are rebuilt with the default (rolling tips): keep the base's
            contacts = [
                dataclasses.replace(c, rolling=r)
                for c, r in zip(grasp.contacts, rolling, strict=True)
            ]
            grasp = grasp.replace(contacts=contacts)
        if MASS in by_name:
            mass = float(by_name[MASS])
            if not mass > 0:
                raise InputError("mass", f"expected a mass > 0 kg, got {mass}")
            scale = mass / self.base.mass
            grasp = grasp.replace(base_load=np.asarray(self.base.base_load) * scale, mass=mass)
        offset = np.array([by_name.get(n, 0.0) for n in POSE_NAMES])
        if np.any(offset != 0):
            grasp = moved_object(grasp, offset)
        return grasp


def moved_object(grasp: Grasp, offset: Array) -> Grasp:
    """The grasp with its object moved by ``offset`` and the hand re-solved by IK.

    Args:
        grasp: the grasp.
        offset: ``(dx, dy, dz, rx, ry, rz)``: a world translation [m] and a rotation vector
            [rad] about the object origin, shape (6,).

    Raises:
        IKError: a finger cannot reach its moved contact point.
    """
    pose = grasp.pose
    rot = pin.exp3(np.asarray(offset[3:], dtype=float)) @ np.asarray(pose.rotation)
    new_pose = Pose(np.asarray(pose.position) + offset[:3], rot)
    hand = grasp.hand
    targets = {c.finger: new_pose.transform_point(np.asarray(c.point)) for c in grasp.contacts}
    local = {c.finger: np.asarray(c.local_point) for c in grasp.contacts}
    q = hand.solve_ik(targets, grasp.q, local_points=local, tol=POSE_IK_TOL)
    return grasp.replace(q=q, pose=new_pose)


__all__ = ["MASS", "POSE_NAMES", "GraspParameters", "moved_object", "valid_names"]
