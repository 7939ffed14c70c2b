"""Hands: a URDF read by Pinocchio, its fingers, kinematics and inverse kinematics.

A :class:`Hand` owns a Pinocchio model (and its data), the fingers found in it and the
geometry of their tips. World frame = the URDF root (the hand's base frame). Joint-space
quantities use Pinocchio's tangent space (size ``nv``); configurations have size ``nq``
(equal to ``nv`` unless the hand has continuous joints).
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .exceptions import (
    FingerDetectionError,
    IKError,
    InputError,
    ModelLoadError,
    UnknownNameError,
)

Array = NDArray[np.float64]

#: Hands of example-robot-data that :meth:`Hand.load` knows by name: name -> URDF path
#: relative to the ``example-robot-data/robots`` folder.
EXAMPLE_ROBOT_DATA_HANDS: dict[str, str] = {
    "allegro_right_hand": "allegro_hand_description/urdf/allegro_right_hand.urdf",
    "allegro_left_hand": "allegro_hand_description/urdf/allegro_left_hand.urdf",
}


def example_robot_data_share() -> Path:
    """Folder that holds ``example-robot-data/robots`` (the ``package://`` root).

    Raises:
        ModelLoadError: example-robot-data is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise ModelLoadError(
            "example-robot-data is not installed; install it with `pip install example-robot-data`"
        ) from exc
    return Path(str(dist.locate_file("cmeel.prefix/share")))


def shipped_urdf(name: str) -> Path:
    """Path of a URDF shipped with pingrasp (package data), e.g. ``planar_two_finger``."""
    from importlib.resources import files

    stem = name.removesuffix(".urdf")
    path = Path(str(files("pingrasp.urdf").joinpath(f"{stem}.urdf")))
    if not path.is_file():
        raise UnknownNameError("hand", name, available_hands(), what="hand")
    return path


def shipped_urdfs() -> list[str]:
    """Names of the URDF hands shipped with pingrasp."""
    from importlib.resources import files

    folder = files("pingrasp.urdf")
    return sorted(
        p.name.removesuffix(".urdf") for p in folder.iterdir() if p.name.endswith(".urdf")
    )


def available_hands() -> list[str]:
    """Names :meth:`Hand.load` accepts: shipped URDFs and example-robot-data hands."""
    return shipped_urdfs() + sorted(EXAMPLE_ROBOT_DATA_HANDS)


@dataclass(frozen=True)
class Finger:
    """One finger: a kinematic chain from the hand root to a fingertip frame.

    Attributes:
        name: finger name (the tip frame name unless the user named it).
        tip_frame: name of the Pinocchio frame of the fingertip link.
        tip_frame_id: its id in the model.
        joint_names: the joints that move the tip, root first.
        v_indices: their indices in the tangent space, shape (m,).
        tip_radius: radius of the fingertip sphere [m]; 0 for a point tip.
        tip_center: centre of the tip sphere in the tip frame [m], shape (3,).
    """

    name: str
    tip_frame: str
    tip_frame_id: int
    joint_names: tuple[str, ...]
    v_indices: tuple[int, ...]
    tip_radius: float = 0.0
    tip_center: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`Hand.inverse_kinematics`.

    Attributes:
        q: configuration found, shape (nq,).
        residual: largest distance between a contact point and its target [m].
        iterations: Newton iterations used.
        success: residual below the requested tolerance.
    """

    q: Array
    residual: float
    iterations: int
    success: bool


@dataclass(frozen=True)
class FingerSpec:
    """A user's description of a finger (overrides automatic detection).

    Attributes:
        frame: name of the fingertip frame in the model.
        name: finger name (defaults to ``frame``).
        tip_radius: radius of the tip sphere [m] (None: read the collision sphere, else 0).
        tip_center: centre of the tip sphere in the tip frame [m] (None: from geometry).
    """

    frame: str
    name: str | None = None
    tip_radius: float | None = None
    tip_center: tuple[float, float, float] | None = None


@dataclass
class Hand:
    """A hand model: Pinocchio model + data, fingers and tip geometry.

    Build it with :meth:`load`, :meth:`from_urdf` or :meth:`from_model`.

    Attributes:
        model: the Pinocchio model (root = world).
        data: its data (owned by this object; do not share across threads).
        fingers: the fingers, in order.
        name: a label (the URDF file stem or the example-robot-data name).
        urdf_path: the URDF this hand was read from, if any.
        package_dirs: folders where ``package://`` URIs resolve.
        visual_model: Pinocchio visual geometry (None when not loaded).
        collision_model: Pinocchio collision geometry (None when not loaded).
    """

    model: pin.Model
    data: pin.Data
    fingers: tuple[Finger, ...]
    name: str = "hand"
    urdf_path: Path | None = None
    package_dirs: tuple[str, ...] = ()
    visual_model: pin.GeometryModel | None = None
    collision_model: pin.GeometryModel | None = None
    _cache_q: bytes = field(default=b"", repr=False)

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, spec: str | Path, fingers: Sequence[str | FingerSpec] | None = None) -> Hand:
        """Load a hand from a URDF path, a shipped hand or an example-robot-data hand name.

        Args:
            spec: a path to a ``.urdf`` file, the name of a hand shipped with pingrasp
                (``planar_two_finger``) or of an example-robot-data hand
                (``allegro_right_hand``, ``allegro_left_hand``).
            fingers: fingertip frames (or :class:`FingerSpec`) to use instead of detection.

        Raises:
            ModelLoadError: the file cannot be read or parsed.
            UnknownNameError: ``spec`` is neither a file nor a known hand name.
        """
        text = str(spec)
        path = Path(text).expanduser()
        if path.suffix.lower() == ".urdf" or path.is_file():
            return cls.from_urdf(path, fingers=fingers)
        if text in EXAMPLE_ROBOT_DATA_HANDS:
            share = example_robot_data_share()
            urdf = share / "example-robot-data" / "robots" / EXAMPLE_ROBOT_DATA_HANDS[text]
            return cls.from_urdf(urdf, fingers=fingers, package_dirs=[share], name=text)
        if text in shipped_urdfs():
            return cls.from_urdf(shipped_urdf(text), fingers=fingers, name=text)
        raise UnknownNameError("hand", text, available_hands(), what="hand")

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        fingers: Sequence[str | FingerSpec] | None = None,
        package_dirs: Sequence[str | Path] | None = None,
        name: str | None = None,
    ) -> Hand:
        """Read a hand from a URDF file.

        Args:
            path: the URDF file.
            fingers: fingertip frames (or :class:`FingerSpec`); None detects them.
            package_dirs: folders for ``package://`` URIs (default: the URDF's folder and
                the example-robot-data share folder when installed).
            name: a label for the hand (default: the file stem).

        Raises:
            ModelLoadError: the file is missing or cannot be parsed.
            FingerDetectionError: no finger chain was found.
        """
        path = Path(path).expanduser()
        if not path.is_file():
            raise ModelLoadError(f"hand: URDF file '{path}' not found")
        dirs = [str(p) for p in (package_dirs or [])]
        if not dirs:
            dirs = [str(path.parent)]
            try:
                dirs.append(str(example_robot_data_share()))
            except ModelLoadError:
                pass
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises bare RuntimeError/ValueError
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ModelLoadError(f"hand: cannot parse URDF '{path}': {msg}") from exc
        visual, collision = _load_geometry(model, path, dirs)
        return cls.from_model(
            model,
            fingers=fingers,
            name=name or path.stem,
            urdf_path=path,
            package_dirs=tuple(dirs),
            visual_model=visual,
            collision_model=collision,
        )

    @classmethod
    def from_model(
        cls,
        model: pin.Model,
        fingers: Sequence[str | FingerSpec] | None = None,
        name: str = "hand",
        urdf_path: Path | None = None,
        package_dirs: tuple[str, ...] = (),
        visual_model: pin.GeometryModel | None = None,
        collision_model: pin.GeometryModel | None = None,
    ) -> Hand:
        """Wrap an existing Pinocchio model (see :meth:`from_urdf` for the arguments)."""
        for jid in range(1, model.njoints):
            if model.joints[jid].nv != 1:
                raise ModelLoadError(
                    f"hand: joint '{model.names[jid]}' has {model.joints[jid].nv} degrees of "
                    "freedom; pingrasp supports 1-DoF joints (revolute, prismatic, continuous)"
                )
        specs = [FingerSpec(frame=f) if isinstance(f, str) else f for f in fingers or []]
        if not specs:
            specs = _detect_fingertips(model, collision_model)
        found = tuple(_make_finger(model, collision_model, s) for s in specs)
        if not found:
            raise FingerDetectionError(
                f"hand: no finger chain found in '{name}' (no leaf link moved by a joint); "
                "name the fingertip frames explicitly"
            )
        names = [f.name for f in found]
        if len(set(names)) != len(names):
            raise InputError("fingers", f"finger names must be unique, got {names}")
        return cls(
            model=model,
            data=model.createData(),
            fingers=found,
            name=name,
            urdf_path=urdf_path,
            package_dirs=package_dirs,
            visual_model=visual_model,
            collision_model=collision_model,
        )

    # --------------------------------------------------------------- properties
    @property
    def nq(self) -> int:
        """Size of a configuration vector."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of joint velocities (degrees of freedom)."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        """Names of the hand's joints, in tangent-space order."""
        return [self.model.names[j] for j in range(1, self.model.njoints)]

    @property
    def finger_names(self) -> list[str]:
        """Names of the fingers."""
        return [f.name for f in self.fingers]

    @property
    def lower_limits(self) -> Array:
        """Lower joint limits in tangent coordinates, shape (nv,) ([rad] or [m]; -inf if none)."""
        return self._limits()[0]

    @property
    def upper_limits(self) -> Array:
        """Upper joint limits in tangent coordinates, shape (nv,) ([rad] or [m]; +inf if none)."""
        return self._limits()[1]

    def _limits(self) -> tuple[Array, Array]:
        lo = np.full(self.nv, -np.inf)
        hi = np.full(self.nv, np.inf)
        for jid in range(1, self.model.njoints):
            joint = self.model.joints[jid]
            if joint.nq != 1:  # continuous joint: no limit
                continue
            lo[joint.idx_v] = self.model.lowerPositionLimit[joint.idx_q]
            hi[joint.idx_v] = self.model.upperPositionLimit[joint.idx_q]
        lo[~np.isfinite(lo) | (lo < -1e10)] = -np.inf
        hi[~np.isfinite(hi) | (hi > 1e10)] = np.inf
        bad = lo >= hi
        lo[bad], hi[bad] = -np.inf, np.inf  # URDFs without limits give 0, 0
        return lo, hi

    def finger(self, name: str) -> Finger:
        """The finger called ``name``.

        Raises:
            UnknownNameError: no such finger (the message lists the fingers).
        """
        for f in self.fingers:
            if f.name == name:
                return f
        raise UnknownNameError("finger", name, self.finger_names, what="finger")

    def frame_id(self, name: str) -> int:
        """Id of frame ``name``; raises :class:`UnknownNameError` listing the frames."""
        if not self.model.existFrame(name):
            raise UnknownNameError("frame", name, [f.name for f in self.model.frames], "frame")
        return int(self.model.getFrameId(name))

    def neutral(self) -> Array:
        """Pinocchio's neutral configuration, shape (nq,)."""
        return np.asarray(pin.neutral(self.model), dtype=float)

    def from_tangent(self, v: ArrayLike) -> Array:
        """Configuration ``neutral ⊕ v`` for tangent coordinates v (joint angles), shape (nq,)."""
        return np.asarray(pin.integrate(self.model, pin.neutral(self.model), np.asarray(v, float)))

    def to_tangent(self, q: ArrayLike) -> Array:
        """Tangent coordinates (joint angles [rad] / positions [m]) of q, shape (nv,)."""
        return np.asarray(pin.difference(self.model, pin.neutral(self.model), np.asarray(q, float)))

    def check_configuration(self, q: ArrayLike, field: str = "q") -> Array:
        """Validate a configuration: shape (nq,), finite; returns it as a float array."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            raise InputError(field, f"expected {self.nq} joint values, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(field, "joint values must be finite (no NaN or inf)")
        return arr

    # --------------------------------------------------------------- kinematics
    def _update(self, q: Array) -> None:
        if q.shape != (self.nq,):
            raise InputError("q", f"expected {self.nq} joint values, got shape {q.shape}")
        key = q.tobytes()
        if key != self._cache_q:
            if not np.all(np.isfinite(q)):
                raise InputError("q", "joint values must be finite (no NaN or inf)")
            pin.computeJointJacobians(self.model, self.data, q)  # includes the placements
            pin.updateFramePlacements(self.model, self.data)
            self._cache_q = key

    def frame_placement(self, q: ArrayLike, frame: str | int) -> pin.SE3:
        """Placement of a frame in the world for configuration q."""
        q = np.asarray(q, dtype=float)
        self._update(q)
        fid = frame if isinstance(frame, int) else self.frame_id(frame)
        return self.data.oMf[fid].copy()

    def point_position(self, q: ArrayLike, finger: Finger, local_point: ArrayLike) -> Array:
        """World position [m] of a point fixed on the fingertip link, shape (3,).

        Args:
            q: configuration, shape (nq,).
            finger: the finger.
            local_point: the point in the tip frame [m], shape (3,).
        """
        q = np.asarray(q, dtype=float)
        self._update(q)
        oMf = self.data.oMf[finger.tip_frame_id]
        return np.asarray(oMf.act(np.asarray(local_point, dtype=float)))

    def tip_center(self, q: ArrayLike, finger: Finger) -> Array:
        """World position [m] of the fingertip sphere centre (tip point), shape (3,)."""
        return self.point_position(q, finger, finger.tip_center)

    def point_jacobians(
        self, q: ArrayLike, finger: Finger, local_point: ArrayLike
    ) -> tuple[Array, Array, Array]:
        """Position and Jacobians of a point fixed on the fingertip link.

        Args:
            q: configuration, shape (nq,).
            finger: the finger.
            local_point: the point in the tip frame [m], shape (3,).

        Returns:
            ``(p, Jv, Jw)``: the point's world position [m] (3,); the Jacobian of its
            world-axis linear velocity, shape (3, nv); and the angular-velocity Jacobian of
            the tip link in world axes, shape (3, nv) (Pinocchio ``LOCAL_WORLD_ALIGNED``).
        """
        q = np.asarray(q, dtype=float)
        self._update(q)
        oMf = self.data.oMf[finger.tip_frame_id]
        jac = pin.getFrameJacobian(
            self.model, self.data, finger.tip_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        rot = oMf.rotation
        arm = rot @ np.asarray(local_point, dtype=float)
        p = oMf.translation + arm
        jw = jac[3:, :]
        ax, ay, az = arm
        # v_p = v_f + w x arm = v_f - [arm]x w
        jv = jac[:3, :] - np.array([[0.0, -az, ay], [az, 0.0, -ax], [-ay, ax, 0.0]]) @ jw
        return p, jv, jw

    def strict_ancestors(self) -> NDArray[np.bool_]:
        """``A[i, j]`` is True when dof i moves the joint of dof j (i before j in its chain).

        Shape (nv, nv). Used for the second derivatives of the kinematics.
        """
        anc = np.zeros((self.nv, self.nv), dtype=bool)
        for jid in range(1, self.model.njoints):
            j = self.model.joints[jid].idx_v
            for sid in self.model.supports[jid]:
                if 0 < sid < jid:
                    anc[self.model.joints[sid].idx_v, j] = True
        return anc

    # ---------------------------------------------------------------------- IK
    def inverse_kinematics(
        self,
        targets: Mapping[str, ArrayLike],
        q_start: ArrayLike,
        local_points: Mapping[str, ArrayLike] | None = None,
        tol: float = 1e-9,
        max_iterations: int = 200,
        damping: float = 1e-6,
    ) -> IKResult:
        """Put chosen finger points on target points, moving the joints as little as possible.

        Each iteration first takes a null-space step toward ``q_start`` (the projection of
        ``q_start - q`` on the null space of the stacked point Jacobian, so the points do
        not move to first order), then a Levenberg-Marquardt step on the stacked point
        errors with an adaptive damping (a step is kept only if it lowers the error). The
        fixed point is a first-order solution of ``min |q - q_start|`` subject to the
        targets, i.e. the smallest joint change near ``q_start``. Joint limits are enforced
        by freezing joints that a step would push past a limit (active set) and clamping.
        Only the joints of the target fingers move; the others keep their ``q_start``
        values. If the run from ``q_start`` stalls above ``tol`` (a limit or a local
        minimum), it is restarted from mid-range and a few seeded random configurations,
        still pulled toward ``q_start``; the best run is returned. The result reports the
        residual; it never raises for an unreachable target (see :meth:`solve_ik`).

        Args:
            targets: finger name -> target world position [m], shape (3,).
            q_start: start configuration, shape (nq,).
            local_points: finger name -> point in the tip frame [m] (default: tip centre).
            tol: required residual [m].
            max_iterations: iterations at most, per run.
            damping: smallest Levenberg-Marquardt damping [m²].

        Returns:
            An :class:`IKResult` (``iterations`` counts the iterations of all runs).

        Raises:
            InputError: bad ``q_start``, targets, local points or tolerances.
            UnknownNameError: a target names no finger.
        """
        q0 = self.check_configuration(q_start, "q_start")
        if not (np.isfinite(tol) and tol > 0):
            raise InputError("tol", f"expected a positive tolerance [m], got {tol}")
        if not (np.isfinite(damping) and damping >= 0):
            raise InputError("damping", f"expected >= 0 [m²], got {damping}")
        if int(max_iterations) < 1:
            raise InputError("max_iterations", f"expected >= 1, got {max_iterations}")
        fingers = [self.finger(n) for n in targets]
        unknown = set(local_points or {}) - set(targets)
        if unknown:
            raise InputError(
                "local_points", f"points given for fingers without a target: {sorted(unknown)}"
            )
        pts = []
        for f in fingers:
            p = np.asarray((local_points or {}).get(f.name, f.tip_center), dtype=float)
            if p.shape != (3,) or not np.all(np.isfinite(p)):
                raise InputError(
                    f"local_points.{f.name}", f"expected 3 finite coordinates [m], got {p}"
                )
            pts.append(p)
        goal_list = []
        for f in fingers:
            g = np.asarray(targets[f.name], dtype=float)
            if g.shape != (3,) or not np.all(np.isfinite(g)):
                raise InputError(f"targets.{f.name}", f"expected 3 finite coordinates [m], got {g}")
            goal_list.append(g)
        goal = np.concatenate(goal_list) if goal_list else np.zeros(0)
        used = np.array(sorted({i for f in fingers for i in f.v_indices}), dtype=int)
        lo, hi = self._limits()
        v0 = self.to_tangent(q0)
        if used.size == 0:
            return IKResult(q=q0.copy(), residual=0.0, iterations=0, success=True)
        v_pull = v0.copy()
        v_pull[used] = np.clip(v0[used], lo[used], hi[used])

        def run(v_init: Array) -> tuple[Array, float, int]:
            return self._ik_run(
                v_init,
                v_pull,
                fingers,
                pts,
                goal,
                used,
                lo,
                hi,
                tol,
                int(max_iterations),
                damping,
            )

        best_v, best_res, total = run(v_pull.copy())
        if best_res >= tol:
            starts = [np.where(np.isfinite(lo + hi), 0.5 * (lo + hi), v_pull)]
            rng = np.random.default_rng(0)
            span_lo = np.where(np.isfinite(lo), lo, v_pull - np.pi)
            span_hi = np.where(np.isfinite(hi), hi, v_pull + np.pi)
            starts += [rng.uniform(span_lo, span_hi) for _ in range(_IK_RESTARTS - 1)]
            for s in starts:
                v_init = v_pull.copy()
                v_init[used] = s[used]
                v, res, its = run(v_init)
                total += its
                if res < best_res:
                    best_v, best_res = v, res
                if best_res < tol:
                    break
        q = self.from_tangent(best_v)
        return IKResult(q=q, residual=best_res, iterations=total, success=best_res < tol)

    def _ik_run(
        self,
        v: Array,
        v_pull: Array,
        fingers: list[Finger],
        pts: list[Array],
        goal: Array,
        used: NDArray[np.int_],
        lo: Array,
        hi: Array,
        tol: float,
        max_iterations: int,
        damping: float,
    ) -> tuple[Array, float, int]:
        """One IK run from tangent coordinates v; returns (v, residual, iterations)."""
        v = v.copy()
        v[used] = np.clip(v[used], lo[used], hi[used])
        err, jac = self._stacked(self.from_tangent(v), fingers, pts, goal)
        cost = float(err @ err)
        lam = max(damping, 1e-6 * _mean_sq(jac[:, used]))
        it = 0
        stalled = 0
        history: list[float] = []
        for it in range(1, max_iterations + 1):  # noqa: B007
            # 1. null-space step toward q_start (minimum joint change)
            pull = np.zeros(self.nv)
            pull[used] = v_pull[used] - v[used]
            dn = _bounded_step(_NullStep(jac, pull), v, used, lo, hi)
            norm_n = float(np.linalg.norm(dn))
            if norm_n > _IK_MAX_STEP:
                dn *= _IK_MAX_STEP / norm_n
            if norm_n > 0.0:
                # J dn = 0: the points move only to second order; step 2 restores them
                v = _clip_used(v + dn, used, lo, hi)
                err, jac = self._stacked(self.from_tangent(v), fingers, pts, goal)
                cost = float(err @ err)
            # 2. Levenberg-Marquardt step on the point errors
            moved = False
            for _ in range(12 if _max_point_error(err) > 1e-3 * tol else 0):
                de = _bounded_step(_LMStep(jac, err, lam), v, used, lo, hi)
                if not np.any(de):
                    break
                v_try = _clip_used(v + de, used, lo, hi)
                e_try, j_try = self._stacked(self.from_tangent(v_try), fingers, pts, goal)
                c_try = float(e_try @ e_try)
                if c_try < cost:
                    moved = cost - c_try > 1e-14 * cost
                    v, err, jac, cost = v_try, e_try, j_try, c_try
                    lam = max(lam / 3.0, damping)
                    break
                lam = min(lam * 4.0, 1e3)
            residual = _max_point_error(err)
            if residual < tol and norm_n < _IK_PULL_TOL:
                break
            stalled = 0 if (moved or residual < tol) else stalled + 1
            history.append(cost)
            slow = (
                len(history) > _IK_WINDOW
                and residual >= tol
                and history[-_IK_WINDOW - 1] - cost < 1e-6 * history[-_IK_WINDOW - 1]
            )
            if stalled >= 3 or slow:
                break
        return v, _max_point_error(err), it

    def solve_ik(
        self,
        targets: Mapping[str, ArrayLike],
        q_start: ArrayLike,
        local_points: Mapping[str, ArrayLike] | None = None,
        tol: float = 1e-9,
    ) -> Array:
        """Like :meth:`inverse_kinematics`, but raise :class:`IKError` on failure."""
        res = self.inverse_kinematics(targets, q_start, local_points, tol=tol)
        if not res.success:
            raise IKError(
                f"ik: fingers {sorted(targets)} cannot reach their targets; residual "
                f"{res.residual:.3g} m (targets out of reach or beyond joint limits)",
                res.residual,
                res.q,
            )
        return res.q

    def _stacked(
        self, q: Array, fingers: list[Finger], pts: list[Array], goal: Array
    ) -> tuple[Array, Array]:
        errs, jacs = [], []
        for f, p_local in zip(fingers, pts, strict=True):
            p, jv, _ = self.point_jacobians(q, f, p_local)
            errs.append(p)
            jacs.append(jv)
        return np.concatenate(errs) - goal, np.vstack(jacs)


#: IK: largest step norm [rad] of the null-space pull in one iteration.
_IK_MAX_STEP = 0.3
#: IK: the pull counts as converged below this step norm [rad].
_IK_PULL_TOL = 1e-9
#: IK: a run stops when its squared error fell by < 1e-6 (relative) in this many iterations.
_IK_WINDOW = 10
#: IK: runs at most (the first from q_start, then mid-range and seeded random starts).
_IK_RESTARTS = 5


def _mean_sq(a: Array) -> float:
    return float(np.mean(a * a)) if a.size else 0.0


def _max_point_error(err: Array) -> float:
    return float(np.max(np.linalg.norm(err.reshape(-1, 3), axis=1))) if err.size else 0.0


def _clip_used(v: Array, used: NDArray[np.int_], lo: Array, hi: Array) -> Array:
    out = v.copy()
    out[used] = np.clip(v[used], lo[used], hi[used])
    return out


@dataclass(frozen=True)
class _LMStep:
    """Damped least-squares step ``-Jᵀ (J Jᵀ + λ I)⁻¹ e`` on the free columns of J."""

    jac: Array
    err: Array
    lam: float

    def __call__(self, free: NDArray[np.int_]) -> Array:
        jf = self.jac[:, free]
        jjt = jf @ jf.T + self.lam * np.eye(jf.shape[0])
        return np.asarray(-(jf.T @ np.linalg.solve(jjt, self.err)))


@dataclass(frozen=True)
class _NullStep:
    """Projection of ``pull`` on the null space of the free columns of J (rank by SVD)."""

    jac: Array
    pull: Array

    def __call__(self, free: NDArray[np.int_]) -> Array:
        jf = self.jac[:, free]
        x = self.pull[free]
        _, s, vt = np.linalg.svd(jf, full_matrices=False)
        rank = int(np.sum(s > 1e-9 * max(float(s[0]), 1e-300))) if s.size else 0
        vr = vt[:rank]
        return np.asarray(x - vr.T @ (vr @ x))


def _bounded_step(
    solve: Callable[[NDArray[np.int_]], Array],
    v: Array,
    used: NDArray[np.int_],
    lo: Array,
    hi: Array,
) -> Array:
    """A step on the used dofs that freezes dofs a step would push past their limits.

    ``solve(free)`` returns the step of the free dofs; a dof sitting on a limit whose step
    points outward is frozen and the step recomputed (at most once per dof).
    """
    free = used.copy()
    dv = np.zeros_like(v)
    for _ in range(used.size + 1):
        dv = np.zeros_like(v)
        if free.size == 0:
            return dv
        dv[free] = solve(free)
        at_lo = (v[free] <= lo[free] + 1e-12) & (dv[free] < 0)
        at_hi = (v[free] >= hi[free] - 1e-12) & (dv[free] > 0)
        out = at_lo | at_hi
        if not np.any(out):
            return dv
        free = free[~out]
    return dv


def _load_geometry(
    model: pin.Model, path: Path, dirs: list[str]
) -> tuple[pin.GeometryModel | None, pin.GeometryModel | None]:
    """Visual and collision models; meshes that cannot be found give a warning, not a failure."""
    import warnings

    out: list[pin.GeometryModel | None] = []
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        try:
            out.append(pin.buildGeomFromUrdf(model, str(path), kind, package_dirs=dirs))
        except Exception as exc:  # a missing mesh must not stop an analysis
            warnings.warn(
                f"hand: {kind.name.lower()} geometry of '{path.name}' not loaded: "
                f"{str(exc).strip().splitlines()[0] if str(exc).strip() else exc}",
                stacklevel=3,
            )
            out.append(None)
    return out[0], out[1]


def _sphere_on_frame(
    model: pin.Model, collision: pin.GeometryModel | None, frame_id: int
) -> tuple[float, tuple[float, float, float]] | None:
    """Radius and centre (in the frame) of a collision sphere attached to a body frame."""
    if collision is None:
        return None
    frame = model.frames[frame_id]
    for geom in collision.geometryObjects:
        if geom.parentFrame != frame_id:
            continue
        shape = geom.geometry
        if type(shape).__name__ == "Sphere":
            # geometry placement is relative to the parent joint; express it in the frame
            local = frame.placement.actInv(geom.placement)
            c = local.translation
            return float(shape.radius), (float(c[0]), float(c[1]), float(c[2]))
    return None


def _detect_fingertips(model: pin.Model, collision: pin.GeometryModel | None) -> list[FingerSpec]:
    """Leaf body frames moved by at least one joint; those with a sphere collision first."""
    parents = {model.frames[i].parentFrame for i in range(len(model.frames))}
    leaves = [
        i
        for i, fr in enumerate(model.frames)
        if fr.type == pin.FrameType.BODY and i not in parents and fr.parentJoint > 0
    ]
    with_sphere = [i for i in leaves if _sphere_on_frame(model, collision, i) is not None]
    chosen = with_sphere or leaves
    return [FingerSpec(frame=model.frames[i].name) for i in chosen]


def _make_finger(model: pin.Model, collision: pin.GeometryModel | None, spec: FingerSpec) -> Finger:
    if not model.existFrame(spec.frame):
        raise UnknownNameError(
            "fingers", spec.frame, [f.name for f in model.frames], what="fingertip frame"
        )
    fid = int(model.getFrameId(spec.frame))
    jid = model.frames[fid].parentJoint
    joints = [j for j in model.supports[jid] if j > 0]
    if not joints:
        raise FingerDetectionError(
            f"fingers: frame '{spec.frame}' is not moved by any joint; it cannot be a fingertip"
        )
    sphere = _sphere_on_frame(model, collision, fid)
    radius = spec.tip_radius if spec.tip_radius is not None else (sphere[0] if sphere else 0.0)
    center = (
        spec.tip_center
        if spec.tip_center is not None
        else (sphere[1] if sphere else (0.0, 0.0, 0.0))
    )
    if not (np.isfinite(radius) and radius >= 0):
        raise InputError(f"fingers.{spec.frame}.tip_radius", f"expected >= 0 m, got {radius}")
    return Finger(
        name=spec.name or spec.frame,
        tip_frame=spec.frame,
        tip_frame_id=fid,
        joint_names=tuple(model.names[j] for j in joints),
        v_indices=tuple(int(model.joints[j].idx_v) for j in joints),
        tip_radius=float(radius),
        tip_center=tuple(float(c) for c in center),  # type: ignore[arg-type]
    )
