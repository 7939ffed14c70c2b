"""A manipulation task as data: waypoints, the disturbances they cause, a time scaling.

A :class:`Task` is a polyline of waypoints that the hand (holding an object of mass ``m``)
visits at rest, with straight rest-to-rest segments in between (the paper's Fig. 3). The
hand translates without rotating, so world and hand axes coincide. On each segment the
object first accelerates along the motion (the segment's *beginning*) and then
decelerates (its *end*). In the hand, the object feels the inertial (d'Alembert) force
``−m a`` on top of its weight, which stays the grasp's base load: the disturbance
direction of a phase is ``−a/‖a‖`` and the largest acceleration norm it tolerates is
``α_max(−a/‖a‖) / m`` (the paper's Table II).

Reading of the paper (Section IV.B). The text lists, per segment, "an acceleration in
the direction (−1, −1)/√2 then (1, 1)/√2" on [OA], "(−1, 0) then (1, 0)" on [AB] and
"(−1, 1)/√2 then (1, −1)/√2" on [BC]. Read as true accelerations (along the motion
first, then braking), the path runs O→A along (−1, −1)/√2, A→B along (−1, 0) and B→C
along (−1, 1)/√2 (45° down, across, 45° up, in the world frame w). The disturbances
``−a`` are then (1, 1)/√2 at the beginning of [OA] and (−1, −1)/√2 at its end, etc. This
is the reading Table II confirms: its [OA] beginning, 0.480 m/s², is Table I's
(1, 1)/√2 row (0.339·√2 N / 1 kg) and its [OA] end, 0.350 m/s², the (−1, −1)/√2 row
(0.248·√2 N). The set of disturbances equals Eq. 22 (each segment's pair is closed under
negation, which is why Eq. 22 reads like a copy of the listed accelerations):
:meth:`Task.accelerations` returns the listed accelerations in Eq. 22's order and
:meth:`Task.disturbance_directions` the disturbances ``−a`` phase by phase.

Time scaling (:meth:`Task.time_scale`). Per segment, the fastest rest-to-rest motion
along the straight line whose acceleration norm stays within the limit of the phase it is
in: the beginning's limit while speeding up, the end's limit while braking. With
acceleration bounds only (no speed or jerk bound) the time-optimal profile is bang-bang
(``"bang-bang"``: full acceleration, then full braking). The stability analysis is
quasi-static and does not see the jerk of a bang-bang switch, so ``"sine"`` offers a
smooth alternative: each phase is a half-sine acceleration pulse peaking at the limit
(acceleration continuous and zero at the waypoints and at the switch), √(π/2) ≈ 1.25
times slower. ``safety`` (0, 1] scales every limit down.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constants import STANDARD_GRAVITY
from ..exceptions import InputError, UnknownNameError
from ..model.spatial import safe_norm, safe_unit

#: Largest waypoint coordinate [m] (as object positions in grasps).
MAX_COORDINATE = 1e6

Array = NDArray[np.float64]
Profile = Literal["bang-bang", "sine"]
PROFILES: tuple[str, ...] = ("bang-bang", "sine")
PHASES: tuple[str, str] = ("beginning", "end")


def _readonly(a: ArrayLike) -> Array:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Segment:
    """A straight rest-to-rest segment between two waypoints.

    Attributes:
        name: label, e.g. ``"OA"``.
        start: first waypoint in the world [m], shape (dim,).
        end: second waypoint in the world [m], shape (dim,).
    """

    name: str
    start: Array
    end: Array

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _readonly(self.start))
        object.__setattr__(self, "end", _readonly(self.end))

    @property
    def length(self) -> float:
        """Length of the segment [m]."""
        return safe_norm(self.end - self.start)

    @property
    def direction(self) -> Array:
        """Unit vector of the motion (world axes), shape (dim,)."""
        unit = safe_unit(self.end - self.start)  # scaled first: no overflow
        if unit is None:
            raise InputError("waypoints", f"segment {self.name} has zero length")
        return unit

    def acceleration_directions(self) -> Array:
        """Unit accelerations at the beginning (along the motion) and end, shape (2, dim)."""
        u = self.direction
        return np.array([u, -u]) + 0.0  # + 0.0: no signed zeros


@dataclass(frozen=True)
class Task:
    """Waypoints visited at rest by a hand holding an object, with straight segments.

    Attributes:
        waypoints: positions of the hand (object) at the waypoints, world axes [m],
            shape (k, dim) with dim 2 (planar: world x-y) or 3.
        names: waypoint labels, k of them (default "P0", "P1", ...).
        mass: object mass [kg].
        gravity: gravity acceleration in the world [m/s²], shape (dim,) (the weight is
            the grasp's base load, not a task direction).
    """

    waypoints: Array
    mass: float
    names: tuple[str, ...] = ()
    gravity: Array = field(default_factory=lambda: _readonly([0.0, -STANDARD_GRAVITY]))

    def __post_init__(self) -> None:
        try:
            w = np.array(self.waypoints, dtype=float)
        except (TypeError, ValueError):
            raise InputError("waypoints", "expected an array of positions [m]") from None
        if w.ndim != 2 or w.shape[0] < 2 or w.shape[1] not in (2, 3):
            raise InputError(
                "waypoints", f"expected shape (k >= 2, 2 or 3) [m], got shape {w.shape}"
            )
        if not np.all(np.isfinite(w)):
            raise InputError("waypoints", "positions must be finite (no NaN or inf)")
        if np.max(np.abs(w)) > MAX_COORDINATE:
            raise InputError(
                "waypoints",
                f"expected coordinates of magnitude <= {MAX_COORDINATE:g} m, got "
                f"{float(np.max(np.abs(w))):g}",
            )
        lengths = np.array([safe_norm(d) for d in np.diff(w, axis=0)])
        if np.any(lengths <= 1e-12):
            k = int(np.argmin(lengths))
            raise InputError("waypoints", f"waypoints {k} and {k + 1} coincide (zero length)")
        if not (isinstance(self.mass, int | float) and math.isfinite(self.mass)) or not (
            self.mass > 0
        ):
            raise InputError("mass", f"expected a positive mass [kg], got {self.mass!r}")
        names = tuple(self.names) if self.names else tuple(f"P{i}" for i in range(len(w)))
        if len(names) != len(w):
            raise InputError("names", f"expected {len(w)} waypoint names, got {len(names)}")
        g = np.array(self.gravity, dtype=float)
        if g.shape != (w.shape[1],) or not np.all(np.isfinite(g)):
            raise InputError("gravity", f"expected {w.shape[1]} finite components [m/s²]")
        object.__setattr__(self, "waypoints", _readonly(w))
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "gravity", _readonly(g))
        object.__setattr__(self, "mass", float(self.mass))

    # ---------------------------------------------------------------- builders
    @classmethod
    def paper(
        cls,
        lengths: Sequence[float] = (0.2, 0.3, 0.2),
        mass: float = 1.0,
        g: float = STANDARD_GRAVITY,
    ) -> Task:
        """The pick-and-place task of the paper's Fig. 3 (see the module docstring).

        O→A along (−1, −1)/√2, A→B along (−1, 0), B→C along (−1, 1)/√2. The paper gives
        no distances; ``lengths`` only matter for the time scaling.

        Args:
            lengths: lengths of [OA], [AB], [BC] [m].
            mass: object mass [kg] (the paper: 1 kg).
            g: gravity [m/s²], along −y.
        """
        if len(lengths) != 3:
            raise InputError("lengths", f"expected 3 lengths [m], got {len(lengths)}")
        s = math.sqrt(0.5)
        dirs = np.array([[-s, -s], [-1.0, 0.0], [-s, s]])
        points = [np.zeros(2)]
        for length, d in zip(lengths, dirs, strict=True):
            points.append(points[-1] + float(length) * d)
        return cls(np.array(points), mass, ("O", "A", "B", "C"), _readonly([0.0, -g]))

    # ---------------------------------------------------------------- geometry
    @property
    def dim(self) -> int:
        """Dimension of the waypoints (2: planar, 3: spatial)."""
        return int(self.waypoints.shape[1])

    @property
    def segments(self) -> tuple[Segment, ...]:
        """The straight segments, in order."""
        w, n = self.waypoints, self.names
        return tuple(Segment(f"{n[i]}{n[i + 1]}", w[i], w[i + 1]) for i in range(len(w) - 1))

    def phases(self) -> list[tuple[str, str]]:
        """``(segment name, "beginning" | "end")`` for each phase, in order (2 per segment)."""
        return [(s.name, p) for s in self.segments for p in PHASES]

    def accelerations(self) -> Array:
        """Unit acceleration directions per phase, world axes, shape (2 s, dim).

        Beginning of a segment: along the motion; end: against it (braking).
        """
        return np.vstack([s.acceleration_directions() for s in self.segments])

    def disturbance_directions(self) -> Array:
        """Unit disturbance wrench directions per phase (Newton: ``−m a``), shape (2 s, w).

        Planar tasks give ``(Fx, Fy, Mz)`` with ``Mz = 0`` (w = 3); spatial tasks
        ``(Fx, Fy, Fz, Mx, My, Mz)`` with zero moment (w = 6). The weight is the grasp's
        base load and is not among them.
        """
        f = -self.accelerations() + 0.0  # + 0.0: no signed zeros
        pad = 1 if self.dim == 2 else 3  # Mz, or (Mx, My, Mz)
        return np.hstack([f, np.zeros((f.shape[0], pad))])

    def unique_directions(self, tol: float = 1e-9) -> Array:
        """The distinct disturbance directions, first occurrence order, shape (u, w)."""
        out: list[Array] = []
        for d in self.disturbance_directions():
            if not any(np.linalg.norm(d - e) <= tol for e in out):
                out.append(d)
        return np.array(out)

    def weight(self) -> Array:
        """The object's weight ``m g`` [N], world axes, shape (dim,)."""
        return np.asarray(self.mass * self.gravity)

    # ---------------------------------------------------------------- limits
    def acceleration_limits(self, alpha_max: ArrayLike) -> Array:
        """Largest acceleration norm per phase (Table II) [m/s²]: ``α_max / m``.

        Args:
            alpha_max: the largest disturbance [N] for each phase's disturbance direction
                (:meth:`disturbance_directions` order), shape (2 s,).

        Returns:
            Acceleration limits [m/s²], shape (2 s,).
        """
        a = np.asarray(alpha_max, dtype=float)
        n = 2 * len(self.segments)
        if a.shape != (n,):
            raise InputError("alpha_max", f"expected {n} values [N] (one per phase), got {a.shape}")
        if not np.all(np.isfinite(a)) or np.any(a < 0):
            raise InputError("alpha_max", "expected finite non-negative forces [N]")
        return np.asarray(a / self.mass)

    def time_scale(
        self, limits: ArrayLike, profile: str = "bang-bang", safety: float = 1.0
    ) -> Trajectory:
        """The fastest rest-to-rest time scaling within the acceleration limits.

        Args:
            limits: acceleration limits per phase [m/s²], shape (2 s,), e.g. from
                :meth:`acceleration_limits`.
            profile: ``"bang-bang"`` (time-optimal) or ``"sine"`` (half-sine pulses,
                continuous acceleration); see the module docstring.
            safety: factor in (0, 1] applied to every limit.

        Raises:
            InputError: wrong number of limits, a limit that is not positive (a phase the
                grasp cannot perform), a safety factor outside (0, 1], an unknown profile.
        """
        if profile not in PROFILES:
            raise UnknownNameError("profile", profile, PROFILES, what="profile")
        kind: Profile = "bang-bang" if profile == "bang-bang" else "sine"
        if not (isinstance(safety, int | float) and 0 < safety <= 1):
            raise InputError("safety", f"expected a factor in (0, 1], got {safety!r}")
        lim = np.asarray(limits, dtype=float)
        segs = self.segments
        if lim.shape != (2 * len(segs),):
            raise InputError(
                "limits", f"expected {2 * len(segs)} limits [m/s²] (one per phase), got {lim.shape}"
            )
        bad = np.flatnonzero(~np.isfinite(lim) | (lim <= 0))
        if bad.size:
            name, phase = self.phases()[int(bad[0])]
            raise InputError(
                "limits",
                f"segment {name} ({phase}): expected a positive acceleration limit [m/s²], got "
                f"{lim[bad[0]]}; the grasp cannot perform this phase",
            )
        profiles = []
        t0 = 0.0
        for i, seg in enumerate(segs):
            p = SegmentProfile.fastest(
                seg, safety * float(lim[2 * i]), safety * float(lim[2 * i + 1]), kind, t0
            )
            profiles.append(p)
            t0 += p.duration
        return Trajectory(tuple(profiles), float(safety))


@dataclass(frozen=True)
class SegmentProfile:
    """Time scaling of one segment: accelerate for ``t_accel``, brake for ``t_decel``.

    The path coordinate ``s(t)`` [m] runs from 0 to the segment length, ``ṡ`` is the
    speed [m/s], ``s̈`` the signed acceleration along the segment [m/s²].

    Attributes:
        segment: the segment.
        profile: ``"bang-bang"`` or ``"sine"``.
        accel_limit: acceleration limit used while speeding up [m/s²] (safety applied).
        decel_limit: acceleration limit used while braking [m/s²] (safety applied).
        t_accel: duration of the accelerating phase [s].
        t_decel: duration of the braking phase [s].
        v_peak: top speed, at the switch [m/s].
        t_start: time at which the segment starts in the whole trajectory [s].
    """

    segment: Segment
    profile: Profile
    accel_limit: float
    decel_limit: float
    t_accel: float
    t_decel: float
    v_peak: float
    t_start: float = 0.0

    @classmethod
    def fastest(
        cls, segment: Segment, a1: float, a2: float, profile: Profile, t_start: float = 0.0
    ) -> SegmentProfile:
        """The fastest rest-to-rest profile of a kind within limits ``a1``, ``a2`` [m/s²].

        Bang-bang: ``L = v²/2 (1/a1 + 1/a2)``; half-sine pulses: ``L = π v²/4 (1/a1 + 1/a2)``
        (a pulse of peak ``a`` and duration ``t`` gains ``2 a t/π`` of speed over ``a t²/π``).
        """
        inv = 1.0 / a1 + 1.0 / a2
        c = 0.5 if profile == "bang-bang" else math.pi / 4
        v = math.sqrt(segment.length / (c * inv))
        k = 1.0 if profile == "bang-bang" else math.pi / 2
        return cls(segment, profile, a1, a2, k * v / a1, k * v / a2, v, t_start)

    @property
    def duration(self) -> float:
        """Duration of the segment [s]."""
        return self.t_accel + self.t_decel

    def path(self, times: ArrayLike) -> tuple[Array, Array, Array]:
        """``(s, ṡ, s̈)`` at local times (clipped to [0, duration]) [m, m/s, m/s²]."""
        t = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        t1, t2, v = self.t_accel, self.t_decel, self.v_peak
        a1, a2 = self.accel_limit, self.decel_limit
        first = t <= t1
        u = np.where(first, t, t - t1)  # time into the phase
        if self.profile == "bang-bang":
            s1 = 0.5 * a1 * t1 * t1
            s = np.where(first, 0.5 * a1 * u * u, s1 + v * u - 0.5 * a2 * u * u)
            sd = np.where(first, a1 * u, v - a2 * u)
            sdd = np.where(first, a1, -a2)
        else:
            w1, w2 = math.pi / t1, math.pi / t2
            s1 = a1 * t1 * t1 / math.pi
            s = np.where(
                first,
                (a1 / w1) * (u - np.sin(w1 * u) / w1),
                s1 + v * u - (a2 / w2) * (u - np.sin(w2 * u) / w2),
            )
            sd = np.where(
                first, (a1 / w1) * (1 - np.cos(w1 * u)), v - (a2 / w2) * (1 - np.cos(w2 * u))
            )
            sdd = np.where(first, a1 * np.sin(w1 * u), -a2 * np.sin(w2 * u))
        return np.asarray(s), np.asarray(sd), np.asarray(sdd)


@dataclass(frozen=True)
class Trajectory:
    """A time-scaled task: one :class:`SegmentProfile` per segment, back to back.

    Attributes:
        profiles: the segment profiles, in order.
        safety: the safety factor that was applied to the limits.
    """

    profiles: tuple[SegmentProfile, ...]
    safety: float = 1.0

    @property
    def duration(self) -> float:
        """Total time [s]."""
        return float(sum(p.duration for p in self.profiles))

    @property
    def waypoint_times(self) -> Array:
        """Times at which the waypoints are reached [s], shape (k,)."""
        return np.concatenate([[0.0], np.cumsum([p.duration for p in self.profiles])])

    def sample(self, n: int = 1000) -> dict[str, Array]:
        """The trajectory sampled at ``n`` uniform times (waypoint times included).

        Returns:
            Dict: ``t`` (p,) [s]; ``position`` (p, dim) [m]; ``velocity`` (p, dim)
            [m/s]; ``acceleration`` (p, dim) [m/s²]; ``speed`` (p,) [m/s];
            ``acceleration_along`` (p,) signed acceleration along the current segment
            [m/s²]; ``limit`` (p,) the acceleration limit of the current phase [m/s²];
            ``braking`` (p,) True in a braking phase; ``segment`` (p,) index of the current
            segment.
        """
        if not (isinstance(n, int) and n >= 2):
            raise InputError("n", f"expected an integer >= 2, got {n!r}")
        t = np.union1d(np.linspace(0.0, self.duration, n), self.waypoint_times)
        starts = self.waypoint_times[:-1]
        seg = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.profiles) - 1)
        dim = self.profiles[0].segment.start.shape[0]
        pos, vel, acc = (np.zeros((t.size, dim)) for _ in range(3))
        s_dd = np.zeros(t.size)
        limit = np.zeros(t.size)
        braking = np.zeros(t.size, dtype=bool)
        for i, p in enumerate(self.profiles):
            sel = seg == i
            local = t[sel] - starts[i]
            s, sd, sdd = p.path(local)
            u = p.segment.direction
            pos[sel] = p.segment.start + s[:, None] * u
            vel[sel] = sd[:, None] * u
            acc[sel] = sdd[:, None] * u
            s_dd[sel] = sdd
            limit[sel] = np.where(local <= p.t_accel, p.accel_limit, p.decel_limit)
            braking[sel] = local > p.t_accel
        return {
            "t": t,
            "position": pos,
            "velocity": vel,
            "acceleration": acc,
            "speed": np.linalg.norm(vel, axis=1),
            "acceleration_along": s_dd,
            "limit": limit,
            "braking": braking,
            "segment": seg,
        }
