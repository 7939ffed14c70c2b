"""Rigid objects: their shapes (in the object frame o) and their poses (o in the world w).

Units are SI (m, rad). The object frame o has its origin at the centre of the shape. Every
normal this module returns is the unit surface normal pointing **into** the object, as
the contact frames of ``docs/model.md`` ("Frames and vectors") use it.

A :class:`Shape` maps surface parameters (angles [rad] and in-face coordinates [m]) to a
surface point and its inward normal, finds the surface point nearest to any point, and
serialises to a small JSON/TOML-friendly dict (:func:`shape_from_dict` reads it back).
A :class:`Pose` is the position and rotation of o in w.

Example:
    >>> pose = Pose.from_xyz_rpy([0.0, 0.2732, 0.0], [0.0, 0.0, 0.0])
    >>> point, normal = Disc(0.1).surface_point([0.0])
    >>> pose.transform_point(point).round(4).tolist()
    [0.1, 0.2732, 0.0]
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from ..exceptions import InputError, UnknownNameError
from .spatial import safe_unit

Array = NDArray[np.float64]

#: Tolerance on the orthonormality and determinant of a rotation matrix.
ROTATION_TOL = 1e-9
#: How far [m] a surface parameter may lie outside its range (a cylinder's height, a box
#: face's u, v) and still be accepted, then clipped: room for floating-point round-off.
EDGE_TOL = 1e-9


# --------------------------------------------------------------------------------------
# Input validation
# --------------------------------------------------------------------------------------


def _array(value: ArrayLike, shape: tuple[int, ...], field: str, what: str) -> Array:
    """A finite float copy of ``value`` with the given shape, else InputError(field)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(field, f"expected {what}, got {type(value).__name__}") from exc
    if arr.shape != shape:
        raise InputError(field, f"expected {what}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(field, f"expected {what} with finite values, got NaN or inf")
    return arr


def _points(value: ArrayLike, field: str) -> Array:
    """A finite float copy of a point or vector (3,) or a stack of them (n, 3)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        got = type(value).__name__
        raise InputError(field, f"expected shape (3,) or (n, 3), got {got}") from exc
    if arr.ndim not in (1, 2) or arr.shape[-1] != 3:
        raise InputError(field, f"expected shape (3,) or (n, 3), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(field, "expected finite values, got NaN or inf")
    return arr


def _positive(value: object, field: str) -> float:
    """``value`` as a positive finite float [m], else InputError(field)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(field, f"expected a positive number [m], got {value!r}")
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise InputError(field, f"expected a positive finite number [m], got {number!r}")
    return number


def _read_only(arr: Array) -> Array:
    arr.setflags(write=False)
    return arr


def _check_keys(data: Mapping[str, Any], valid: tuple[str, ...], field: str) -> None:
    """Raise UnknownNameError for the first key of ``data`` not in ``valid``."""
    if not isinstance(data, Mapping):
        raise InputError(field, f"expected a table (dict) with keys {', '.join(valid)}")
    for key in data:
        if key not in valid:
            raise UnknownNameError(field, str(key), valid, what="key")


# --------------------------------------------------------------------------------------
# Pose
# --------------------------------------------------------------------------------------


def _rotation_matrix(rotation: Rotation) -> Array:
    return np.asarray(rotation.as_matrix(), dtype=float)


def homogeneous(position: Array, rotation: Array) -> Array:
    """The homogeneous transform of a position [m] (3,) and a rotation (3, 3), shape (4, 4)."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = position
    return out


@dataclass(frozen=True, eq=False)
class Pose:
    """Position and rotation of the object frame o in the world frame w.

    ``p_w = rotation @ p_o + position``. Both arrays are stored as read-only float copies.

    Attributes:
        position: origin of o in w [m], shape (3,).
        rotation: rotation of o in w (columns: the axes of o in w), shape (3, 3),
            orthonormal with determinant +1 to ``ROTATION_TOL``.

    Raises:
        InputError: (field ``"pose"``) wrong shapes, NaN or inf, or a rotation that is not
            orthonormal with determinant +1.
    """

    position: Array
    rotation: Array

    def __post_init__(self) -> None:
        position = _array(self.position, (3,), "pose", "a position of shape (3,) [m]")
        rotation = _array(self.rotation, (3, 3), "pose", "a rotation matrix of shape (3, 3)")
        error = float(np.max(np.abs(rotation.T @ rotation - np.eye(3))))
        det = float(np.linalg.det(rotation))
        if error > ROTATION_TOL or abs(det - 1.0) > ROTATION_TOL:
            raise InputError(
                "pose",
                f"expected an orthonormal rotation with det +1 (to {ROTATION_TOL:g}), "
                f"got max|RᵀR - I| = {error:.3g} and det = {det:.12g}",
            )
        object.__setattr__(self, "position", _read_only(position))
        object.__setattr__(self, "rotation", _read_only(rotation))

    # -- constructors -------------------------------------------------------------------

    @classmethod
    def identity(cls) -> Pose:
        """The pose with o = w."""
        return cls(np.zeros(3), np.eye(3))

    @classmethod
    def from_xyz_rpy(cls, xyz: ArrayLike, rpy: ArrayLike) -> Pose:
        """Pose from a position and roll-pitch-yaw angles, as in URDF ``<origin>``.

        Args:
            xyz: position of o in w [m], shape (3,).
            rpy: roll, pitch, yaw [rad], shape (3,); R = Rz(yaw) Ry(pitch) Rx(roll), i.e.
                rotations about the fixed world axes x, then y, then z.

        Raises:
            InputError: (field ``"xyz"`` or ``"rpy"``) wrong shape, NaN or inf.
        """
        position = _array(xyz, (3,), "xyz", "a position of shape (3,) [m]")
        roll, pitch, yaw = _array(rpy, (3,), "rpy", "roll, pitch, yaw of shape (3,) [rad]")
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        rot_x = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
        rot_y = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        rot_z = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        return cls(position, rot_z @ rot_y @ rot_x)

    @classmethod
    def from_xyz_quat(cls, xyz: ArrayLike, quat_xyzw: ArrayLike) -> Pose:
        """Pose from a position and a quaternion (scalar last, as scipy and ROS).

        Args:
            xyz: position of o in w [m], shape (3,).
            quat_xyzw: quaternion ``(x, y, z, w)``, shape (4,); it is normalised, so any
                non-zero multiple of a unit quaternion is accepted.

        Raises:
            InputError: (field ``"xyz"`` or ``"quat_xyzw"``) wrong shape, NaN or inf, or a
                zero quaternion.
        """
        position = _array(xyz, (3,), "xyz", "a position of shape (3,) [m]")
        quat = _array(quat_xyzw, (4,), "quat_xyzw", "a quaternion (x, y, z, w) of shape (4,)")
        unit = safe_unit(quat)  # scaled first: a 1e200 quaternion is not a zero one
        if unit is None:
            raise InputError("quat_xyzw", "expected a non-zero quaternion (x, y, z, w)")
        return cls(position, _rotation_matrix(Rotation.from_quat(unit)))

    # -- maps -------------------------------------------------------------------------

    def transform_point(self, p_o: ArrayLike) -> Array:
        """World coordinates of a point given in o.

        Args:
            p_o: point(s) in o [m], shape (3,) or (n, 3).

        Returns:
            The point(s) in w [m], same shape as ``p_o``.
        """
        return _points(p_o, "p_o") @ self.rotation.T + self.position

    def transform_vector(self, v_o: ArrayLike) -> Array:
        """World components of a free vector (direction, force) given in o axes.

        Args:
            v_o: vector(s) in o axes, shape (3,) or (n, 3).

        Returns:
            The vector(s) in w axes, same shape as ``v_o``.
        """
        return _points(v_o, "v_o") @ self.rotation.T

    def inverse_point(self, p_w: ArrayLike) -> Array:
        """Object-frame coordinates of a point given in w.

        Args:
            p_w: point(s) in w [m], shape (3,) or (n, 3).

        Returns:
            The point(s) in o [m], same shape as ``p_w``.
        """
        return (_points(p_w, "p_w") - self.position) @ self.rotation

    def inverse_vector(self, v_w: ArrayLike) -> Array:
        """Object-frame components of a free vector given in w axes.

        Args:
            v_w: vector(s) in w axes, shape (3,) or (n, 3).

        Returns:
            The vector(s) in o axes, same shape as ``v_w``.
        """
        return _points(v_w, "v_w") @ self.rotation

    # -- algebra ----------------------------------------------------------------------

    def compose(self, other: Pose) -> Pose:
        """The product ``self * other``: ``other`` read as a pose in the frame of ``self``.

        Args:
            other: pose of a frame b in o.

        Returns:
            The pose of b in w.

        Raises:
            InputError: (field ``"other"``) ``other`` is not a Pose.
        """
        if not isinstance(other, Pose):
            raise InputError("other", f"expected a Pose, got {type(other).__name__}")
        rotation = Rotation.from_matrix(self.rotation) * Rotation.from_matrix(other.rotation)
        return Pose(self.transform_point(other.position), _rotation_matrix(rotation))

    def inverse(self) -> Pose:
        """The pose of w in o."""
        return Pose(-(self.rotation.T @ self.position), self.rotation.T)

    def moved(self, twist: ArrayLike) -> Pose:
        """The pose after a finite displacement expressed in world axes (left perturbation).

        ``position + twist[:3]`` and ``expm([twist[3:]]×) @ rotation``: the origin of o is
        translated, then o is rotated about its own origin by the world-axis rotation vector.

        Args:
            twist: displacement ``(dp, dθ)``, shape (6,): translation of the origin [m] then
                rotation vector [rad], world axes (linear first, as Pinocchio).

        Returns:
            The displaced pose.

        Raises:
            InputError: (field ``"twist"``) wrong shape, NaN or inf.
        """
        dx = _array(twist, (6,), "twist", "a twist (dp [m], dθ [rad]) of shape (6,)")
        rotation = Rotation.from_rotvec(dx[3:]) * Rotation.from_matrix(self.rotation)
        return Pose(self.position + dx[:3], _rotation_matrix(rotation))

    def matrix(self) -> Array:
        """The homogeneous transform of o in w, shape (4, 4)."""
        return homogeneous(self.position, self.rotation)

    # -- serialisation ----------------------------------------------------------------

    def to_dict(self) -> dict[str, list[float] | list[list[float]]]:
        """JSON-friendly form: ``{"position": [x, y, z], "rotation": [[...], [...], [...]]}``."""
        return {"position": self.position.tolist(), "rotation": self.rotation.tolist()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Pose:
        """Read a pose written by :meth:`to_dict` (or by hand in a config file).

        Args:
            data: a mapping with ``"position"`` [m] (default zero) and at most one of
                ``"rotation"`` (3×3 nested lists), ``"rpy"`` [rad] (URDF convention) or
                ``"quat_xyzw"``; no rotation key means the identity.

        Raises:
            UnknownNameError: (field ``"pose"``) an unknown key; the message lists the valid
                ones.
            InputError: (field ``"pose"`` or the key) a bad value, or several rotation keys.
        """
        valid = ("position", "rotation", "rpy", "quat_xyzw")
        _check_keys(data, valid, "pose")
        given = [key for key in valid[1:] if key in data]
        if len(given) > 1:
            raise InputError("pose", f"expected one of rotation, rpy, quat_xyzw, got {given}")
        position = data.get("position", [0.0, 0.0, 0.0])
        if "rpy" in data:
            return cls.from_xyz_rpy(position, data["rpy"])
        if "quat_xyzw" in data:
            return cls.from_xyz_quat(position, data["quat_xyzw"])
        return cls(position, data.get("rotation", np.eye(3)))


# --------------------------------------------------------------------------------------
# Shapes
# --------------------------------------------------------------------------------------


class Shape(abc.ABC):
    """A rigid shape described in its object frame o (origin at its centre).

    Subclasses are frozen dataclasses whose fields are their sizes [m].

    Attributes:
        name: the shape's type name, the ``"type"`` of :meth:`to_dict`.
        planar: True for shapes meant for planar grasps (in the o x-y plane).
        n_params: number of surface parameters.
        param_names: names of the surface parameters, in order.
    """

    name: ClassVar[str]
    planar: ClassVar[bool] = False
    n_params: ClassVar[int]
    param_names: ClassVar[tuple[str, ...]]

    @property
    @abc.abstractmethod
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest sphere about the origin of o that holds the shape."""

    @abc.abstractmethod
    def _surface_point(self, params: Array) -> tuple[Array, Array]:
        """Point and inward normal for validated parameters, shape (n_params,)."""

    @abc.abstractmethod
    def _closest_point(self, p_o: Array) -> tuple[Array, Array, float]:
        """Nearest surface point, inward normal and signed distance for a validated point."""

    @abc.abstractmethod
    def _surface_params(self, p_o: Array) -> Array:
        """Parameters of the surface point nearest to a validated point."""

    def surface_point(self, params: ArrayLike) -> tuple[Array, Array]:
        """Surface point and inward unit normal for the given surface parameters.

        Args:
            params: surface parameters, shape (n_params,) (a scalar is accepted when
                n_params is 1), in the order of ``param_names``.

        Returns:
            ``(point, normal)``: the point in o [m], shape (3,), and the unit normal
            pointing into the object, o axes, shape (3,).

        Raises:
            InputError: (field ``"params"``) wrong number of parameters, NaN or inf, or a
                parameter out of its range.
        """
        if self.n_params == 1 and np.ndim(params) == 0:
            params = np.atleast_1d(params)
        what = f"{self.n_params} surface parameter(s) ({', '.join(self.param_names)})"
        return self._surface_point(_array(params, (self.n_params,), "params", what))

    def closest_point(self, p_o: ArrayLike) -> tuple[Array, Array, float]:
        """The surface point nearest to a point, the inward normal there, the signed distance.

        Args:
            p_o: a point in o [m], shape (3,).

        Returns:
            ``(point, normal, distance)``: the nearest surface point in o [m], shape (3,);
            the unit normal pointing into the object there, o axes, shape (3,); the signed
            distance [m] of ``p_o`` from the surface, positive outside and negative inside.
            Where the surface has an edge or corner and ``p_o`` is outside, ``normal`` is
            the unit vector from ``p_o`` to ``point`` (the gradient of the distance). Where
            the nearest point is not unique, the choice is documented by each shape.

        Raises:
            InputError: (field ``"p_o"``) wrong shape, NaN or inf.
        """
        return self._closest_point(_array(p_o, (3,), "p_o", "a point of shape (3,) [m]"))

    def surface_params(self, p_o: ArrayLike) -> Array:
        """Surface parameters of a point on the surface (or of its projection onto it).

        The inverse of :meth:`surface_point`: ``surface_point(surface_params(p))[0]`` is
        ``p`` for ``p`` on the surface; any other point is first projected onto the surface
        by :meth:`closest_point` (see each shape for points the parameters cannot reach).

        Args:
            p_o: a point in o [m], shape (3,).

        Returns:
            The surface parameters, shape (n_params,).

        Raises:
            InputError: (field ``"p_o"``) wrong shape, NaN or inf.
        """
        return self._surface_params(_array(p_o, (3,), "p_o", "a point of shape (3,) [m]"))

    def signed_distance(self, p_o: ArrayLike) -> float:
        """Signed distance [m] of a point in o from the surface (positive outside)."""
        return self.closest_point(p_o)[2]

    def to_dict(self) -> dict[str, str | float]:
        """JSON/TOML-friendly form: ``{"type": name, <size name>: <size [m]>, ...}``."""
        out: dict[str, str | float] = {"type": self.name}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            out[f.name] = float(getattr(self, f.name))
        return out


def _in_range(value: float, half: float, name: str) -> float:
    """``value`` clipped to [-half, half], or InputError("params") if it is further out."""
    if abs(value) > half + EDGE_TOL:
        raise InputError("params", f"expected {name} in [{-half:g}, {half:g}] m, got {value:g}")
    return min(max(value, -half), half)


def _radial(x: float, y: float) -> tuple[float, float, float]:
    """In-plane distance from the z axis and the unit direction (+x on the axis itself)."""
    rho = math.hypot(x, y)
    if rho == 0.0:
        return 0.0, 1.0, 0.0
    return rho, x / rho, y / rho


@dataclass(frozen=True)
class Disc(Shape):
    """A disc of the given radius in the o x-y plane, for planar grasps.

    Surface parameter ``angle`` [rad], from +x of o counter-clockwise about +z:
    point ``radius (cos a, sin a, 0)``, inward normal ``-(cos a, sin a, 0)``.
    :meth:`closest_point` and :meth:`surface_params` ignore z: they project onto the circle
    in the x-y plane, and the signed distance is in-plane, ``hypot(x, y) - radius``. At the
    centre they return angle 0 (``atan2``); angles come back in (-π, π].

    Attributes:
        radius: radius [m], positive.

    Raises:
        InputError: (field ``"radius"``) a radius that is not a positive finite number.
    """

    radius: float
    name: ClassVar[str] = "disc"
    planar: ClassVar[bool] = True
    n_params: ClassVar[int] = 1
    param_names: ClassVar[tuple[str, ...]] = ("angle",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive(self.radius, "radius"))

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest sphere about the origin of o that holds the shape."""
        return self.radius

    def _surface_point(self, params: Array) -> tuple[Array, Array]:
        direction = np.array([math.cos(params[0]), math.sin(params[0]), 0.0])
        return self.radius * direction, -direction

    def _closest_point(self, p_o: Array) -> tuple[Array, Array, float]:
        rho, cx, cy = _radial(p_o[0], p_o[1])
        direction = np.array([cx, cy, 0.0])
        return self.radius * direction, -direction, rho - self.radius

    def _surface_params(self, p_o: Array) -> Array:
        return np.array([math.atan2(p_o[1], p_o[0])])


@dataclass(frozen=True)
class Sphere(Shape):
    """A sphere of the given radius centred on the origin of o.

    Surface parameters ``(azimuth, elevation)`` [rad]: point
    ``radius (cos el cos az, cos el sin az, sin el)``, inward normal ``-point / radius``.
    Points are projected radially; :meth:`surface_params` returns the azimuth in (-π, π]
    and the elevation in [-π/2, π/2]. The centre projects to the point on +x, (0, 0).

    Attributes:
        radius: radius [m], positive.

    Raises:
        InputError: (field ``"radius"``) a radius that is not a positive finite number.
    """

    radius: float
    name: ClassVar[str] = "sphere"
    n_params: ClassVar[int] = 2
    param_names: ClassVar[tuple[str, ...]] = ("azimuth", "elevation")

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive(self.radius, "radius"))

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest sphere about the origin of o that holds the shape."""
        return self.radius

    def _surface_point(self, params: Array) -> tuple[Array, Array]:
        azimuth, elevation = params
        ce = math.cos(elevation)
        direction = np.array([ce * math.cos(azimuth), ce * math.sin(azimuth), math.sin(elevation)])
        return self.radius * direction, -direction

    def _closest_point(self, p_o: Array) -> tuple[Array, Array, float]:
        norm = float(np.linalg.norm(p_o))
        direction = p_o / norm if norm > 0.0 else np.array([1.0, 0.0, 0.0])
        return self.radius * direction, -direction, norm - self.radius

    def _surface_params(self, p_o: Array) -> Array:
        rho = math.hypot(p_o[0], p_o[1])
        return np.array([math.atan2(p_o[1], p_o[0]), math.atan2(p_o[2], rho)])


@dataclass(frozen=True)
class Cylinder(Shape):
    """A solid cylinder with its axis along o z, centred on the origin of o.

    Surface parameters ``(angle, height)`` describe the side surface: point
    ``(radius cos a, radius sin a, height)`` with ``height`` in ``[-length/2, length/2]`` [m]
    and ``angle`` [rad] from +x counter-clockwise; inward normal ``-(cos a, sin a, 0)``.
    :meth:`closest_point` also handles the flat caps (inward normals -z on the top cap,
    +z on the bottom one); inside, a tie between the side and a cap goes to the side, a
    point on the axis projects towards +x and a point on the plane z = 0 to the top cap.
    :meth:`surface_params` returns the side parameters of the nearest surface point: when
    that point is on a cap, the rim point at its angle (``atan2(y, x)``, 0 on the axis).

    Attributes:
        radius: radius [m], positive.
        length: length along z [m], positive.

    Raises:
        InputError: (field ``"radius"`` or ``"length"``) a size that is not a positive
            finite number.
    """

    radius: float
    length: float
    name: ClassVar[str] = "cylinder"
    n_params: ClassVar[int] = 2
    param_names: ClassVar[tuple[str, ...]] = ("angle", "height")

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive(self.radius, "radius"))
        object.__setattr__(self, "length", _positive(self.length, "length"))

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest sphere about the origin of o that holds the shape."""
        return math.hypot(self.radius, 0.5 * self.length)

    def _surface_point(self, params: Array) -> tuple[Array, Array]:
        angle = float(params[0])
        height = _in_range(float(params[1]), 0.5 * self.length, "height")
        c, s = math.cos(angle), math.sin(angle)
        return np.array([self.radius * c, self.radius * s, height]), np.array([-c, -s, 0.0])

    def _closest_point(self, p_o: Array) -> tuple[Array, Array, float]:
        half = 0.5 * self.length
        rho, cx, cy = _radial(p_o[0], p_o[1])
        cap = 1.0 if p_o[2] >= 0.0 else -1.0
        out_side = rho - self.radius
        out_cap = abs(p_o[2]) - half
        if out_side > 0.0 and out_cap > 0.0:  # beyond a rim: the edge circle is nearest
            point = np.array([self.radius * cx, self.radius * cy, cap * half])
            gap = point - p_o
            distance = float(np.linalg.norm(gap))
            return point, gap / distance, distance
        if out_side >= out_cap:  # the side is nearest (outside) or least deep (inside)
            point = np.array([self.radius * cx, self.radius * cy, p_o[2]])
            return point, np.array([-cx, -cy, 0.0]), out_side
        point = np.array([p_o[0], p_o[1], cap * half])
        return point, np.array([0.0, 0.0, -cap]), out_cap

    def _surface_params(self, p_o: Array) -> Array:
        point = self._closest_point(p_o)[0]
        return np.array([math.atan2(point[1], point[0]), point[2]])


#: Box faces in parameter order: (axis, sign of the outward normal).
BOX_FACES: tuple[tuple[int, int], ...] = ((0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1))
#: Axes of the in-face coordinates (u, v) for each axis of the face normal.
_FACE_AXES: tuple[tuple[int, int], ...] = ((1, 2), (0, 2), (0, 1))


@dataclass(frozen=True)
class Box(Shape):
    """A rectangular box of full sizes ``(size_x, size_y, size_z)`` centred on o.

    Surface parameters ``(face, u, v)``: ``face`` in 0..5 for the faces +x, -x, +y, -y,
    +z, -z (outward normal); ``u, v`` [m] are the coordinates in o along the two other axes
    in increasing index order (y, z on an x face; x, z on a y face; x, y on a z face),
    within half the box's sizes. The inward normal is minus the face's axis direction.
    :meth:`closest_point` and :meth:`surface_params` work inside and outside the box; the
    face they pick is the one along whose axis the point is furthest out (or least deep),
    ties going to the lower axis and a coordinate of exactly 0 to the + face.

    Attributes:
        size_x: full size along x [m], positive.
        size_y: full size along y [m], positive.
        size_z: full size along z [m], positive.

    Raises:
        InputError: (field ``"size_x"``, ``"size_y"`` or ``"size_z"``) a size that is not
            a positive finite number.
    """

    size_x: float
    size_y: float
    size_z: float
    name: ClassVar[str] = "box"
    n_params: ClassVar[int] = 3
    param_names: ClassVar[tuple[str, ...]] = ("face", "u", "v")

    def __post_init__(self) -> None:
        for key in ("size_x", "size_y", "size_z"):
            object.__setattr__(self, key, _positive(getattr(self, key), key))

    @property
    def half_sizes(self) -> Array:
        """Half sizes along x, y, z [m], shape (3,)."""
        return 0.5 * np.array([self.size_x, self.size_y, self.size_z])

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest sphere about the origin of o that holds the shape."""
        return float(np.linalg.norm(self.half_sizes))

    def _surface_point(self, params: Array) -> tuple[Array, Array]:
        face = float(params[0])
        if face != round(face) or not 0 <= face <= 5:
            raise InputError("params", f"expected face an integer in 0..5, got {face:g}")
        axis, sign = BOX_FACES[int(face)]
        half = self.half_sizes
        point = np.empty(3)
        point[axis] = sign * half[axis]
        for name, coord, other in zip("uv", params[1:], _FACE_AXES[axis], strict=True):
            point[other] = _in_range(float(coord), float(half[other]), name)
        normal = np.zeros(3)
        normal[axis] = -sign
        return point, normal

    def _face(self, p_o: Array) -> tuple[int, int]:
        """Axis and outward sign of the face nearest to ``p_o`` (see the class docstring)."""
        axis = int(np.argmax(np.abs(p_o) - self.half_sizes))
        return axis, 1 if p_o[axis] >= 0.0 else -1

    def _closest_point(self, p_o: Array) -> tuple[Array, Array, float]:
        half = self.half_sizes
        point = np.clip(p_o, -half, half)
        gap = point - p_o
        distance = float(np.linalg.norm(gap))
        if distance > 0.0:  # outside: the clip is the nearest point
            return point, gap / distance, distance
        axis, sign = self._face(p_o)
        point[axis] = sign * half[axis]
        normal = np.zeros(3)
        normal[axis] = -sign
        return point, normal, float(abs(p_o[axis]) - half[axis])

    def _surface_params(self, p_o: Array) -> Array:
        axis, sign = self._face(p_o)
        point = self._closest_point(p_o)[0]
        u_axis, v_axis = _FACE_AXES[axis]
        return np.array([BOX_FACES.index((axis, sign)), point[u_axis], point[v_axis]])


#: The shape classes by type name.
SHAPES: dict[str, type[Shape]] = {cls.name: cls for cls in (Disc, Sphere, Cylinder, Box)}


def shape_from_dict(data: Mapping[str, Any]) -> Shape:
    """Build a shape from the dict that :meth:`Shape.to_dict` writes.

    Args:
        data: ``{"type": <a key of SHAPES>, <size name>: <size [m]>, ...}``; every size of
            that type is required (e.g. ``{"type": "box", "size_x": 0.1, ...}``).

    Returns:
        The shape.

    Raises:
        UnknownNameError: (field ``"shape.type"`` or ``"shape"``) an unknown type, or a key
            that this type does not have; the message lists the valid ones.
        InputError: (field ``"shape"`` or the size's name) a missing key or a bad size.
    """
    if not isinstance(data, Mapping):
        got = type(data).__name__
        raise InputError("shape", f"expected a table (dict) with a 'type' key, got {got}")
    if "type" not in data:
        raise InputError("shape", f"missing key 'type'; expected one of {', '.join(SHAPES)}")
    kind = data["type"]
    if not isinstance(kind, str) or kind not in SHAPES:
        raise UnknownNameError("shape.type", str(kind), SHAPES, what="shape type")
    cls = SHAPES[kind]
    sizes = tuple(f.name for f in dataclasses.fields(cls))  # type: ignore[arg-type]
    _check_keys(data, ("type", *sizes), "shape")
    missing = [key for key in sizes if key not in data]
    if missing:
        raise InputError(
            "shape", f"missing key(s) {', '.join(missing)}; a {kind} needs {', '.join(sizes)}"
        )
    return cls(**{key: data[key] for key in sizes})
