"""The loading protocol of a simulation: settle, ramp (or hold), detect the limit.

1. **Settle**: from the grasp at rest (servos at ``q₀``, no load), the servo references
   move to ``q_ref`` over :attr:`RampProtocol.preload_time` (the squeeze builds up), then
   the base load (gravity) grows to its full value over ``load_time``, then the grasp
   rests for ``settle_time``. The settled state is the reference of every displacement.
2. **Ramp**: the disturbance ``α d`` (a world wrench on the object, moment about its
   origin) grows at ``fast_rate`` up to ``start_fraction`` of pingrasp's predicted limit,
   then at ``rate`` [N/s] (the quasi-static ramp) until a limit is seen or α reaches
   ``max_fraction`` of the prediction.
3. **Detect** (checked every ``check_interval``):
   - *separation*: a fingertip has no contact with the object;
   - *slip*: a contact's slip speed (tangential relative velocity of the object and the
     fingertip at the contact point; rolling gives none) stays above ``slip_speed`` for
     ``confirm`` checks in a row, or it slides ``slip_distance`` in one sliding episode
     (slip speed above ``slip_floor``); the limit is the α where the episode started;
   - *instability*: the object runs away (its speed exceeds ``runaway_factor`` times the
     quasi-static speed plus ``runaway_speed``, ``confirm`` checks in a row), or it is
     more than ``path_deviation`` away from pingrasp's
     quasi-static path at the same α (translation [m]; rotations count times the lever
     arm) with every contact sticking; the limit is the α where it was first
     ``path_deviation / 4`` away.
4. **Hold** (:func:`hold`): ramp at ``rate`` to a load and keep it for ``hold_time``;
   held when nothing above is seen. Around a fold a ramp overshoots (the slow mode of the
   grasp, ≈ 2.5 Hz for the paper's, is excited), so a fold is bracketed by holds.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import InputError
from ..stability import StabilityResult, direction_6d, max_disturbance
from .mujoco_model import SimModel, import_mujoco
from .result import SimulationResult

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RampProtocol:
    """Times, rates and thresholds of the protocol (module docstring).

    Attributes:
        rate: the quasi-static ramp rate [N/s].
        fast_rate: the ramp rate below ``start_fraction`` of the prediction [N/s].
        start_fraction: where the slow ramp starts, as a fraction of pingrasp's α_max.
        max_fraction: stop (mode ``held``) at this multiple of the prediction (+ 1 N).
        preload_time: servo references ramped from q₀ to q_ref over this time [s].
        load_time: base load ramped up over this time [s].
        settle_time: rest before the disturbance [s].
        hold_time: duration of a hold [s].
        check_interval: time between two checks [s].
        slip_speed: slip threshold [m/s].
        confirm: checks in a row above the slip threshold that make a slip.
        slip_floor: a sliding episode of a contact starts when its slip speed exceeds this
            [m/s] (a sticking contact slips at ~1e-8 m/s with the noslip solver) and ends
            when it falls below; a slip's limit is the α where its episode started.
        slip_distance: a slip also when a contact has slid this far [m] in one episode
            (a slow, steady slide that never reaches ``slip_speed``).
        path_deviation: instability when the object is this far from the quasi-static
            path at the same α [m] (plus ``path_deviation_relative`` of its displacement).
        path_deviation_relative: see ``path_deviation``.
        runaway_speed: instability when the object moves faster than ``runaway_factor``
            times the quasi-static path's speed at the current rate plus this [m/s]
            (rotations count times the lever arm), ``confirm`` checks in a row.
        runaway_factor: see ``runaway_speed``.
        cone_ratio: a fingertip that loses contact with ``|f_t| / (μ f_n)`` at least this
            at the check before slid off (slip), else it separated.
        record_interval: time between two recorded samples [s].
    """

    rate: float = 0.2
    fast_rate: float = 0.5
    start_fraction: float = 0.6
    max_fraction: float = 1.5
    preload_time: float = 0.3
    load_time: float = 0.5
    settle_time: float = 1.0
    hold_time: float = 4.0
    check_interval: float = 4e-3
    slip_speed: float = 2e-3
    slip_floor: float = 1e-4
    slip_distance: float = 2e-4
    confirm: int = 5
    path_deviation: float = 5e-3
    path_deviation_relative: float = 0.1
    runaway_speed: float = 5e-3
    runaway_factor: float = 5.0
    cone_ratio: float = 0.98
    record_interval: float = 0.02

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if name == "confirm":
                if not (isinstance(value, int) and value >= 1):
                    raise InputError(f"protocol.{name}", f"expected an integer >= 1, got {value!r}")
                continue
            ok = isinstance(value, int | float) and math.isfinite(value)
            if not ok or value < 0 or (value == 0 and name not in ("start_fraction",)):
                raise InputError(f"protocol.{name}", f"expected a number > 0, got {value!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        return asdict(self)


def _cross(a: Array, b: Array) -> Array:
    """``a × b`` of two 3-vectors (np.cross costs ~20 µs a call, this ~2)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


class _Run:
    """The engine state of one run and the measurements the checks need."""

    def __init__(self, sim: SimModel, protocol: RampProtocol) -> None:
        self.mujoco = import_mujoco()
        self.sim = sim
        self.m = sim.model
        self.d = self.mujoco.MjData(self.m)
        self.protocol = protocol
        self.grasp = sim.grasp
        self.dofs = list(self.grasp.space.object_dofs)
        self.lever = max(self.grasp.lever_arm(), 1e-3)
        self.mujoco.mj_resetDataKeyframe(self.m, self.d, 0)
        self.ctrl0 = self.d.qpos[list(sim.actuated_qpos)].copy()
        self.ctrl_ref = self.d.ctrl.copy()
        self.obj_geom = int(self.mujoco.mj_name2id(self.m, self.mujoco.mjtObj.mjOBJ_GEOM, "object"))
        self.steps_per_check = max(1, round(protocol.check_interval / self.m.opt.timestep))
        self.gravity = np.asarray(sim.gravity, dtype=float)
        self.ref_pos = np.zeros(3)
        self.ref_rot = np.eye(3)
        self.wall = 0.0

    # ------------------------------------------------------------------ stepping
    def step(self, wrench: Array) -> None:
        """Advance one check interval with a constant external world wrench (6,)."""
        self.d.xfrc_applied[self.sim.object_body] = np.concatenate([wrench[:3], wrench[3:]])
        t0 = time.perf_counter()
        self.mujoco.mj_step(self.m, self.d, nstep=self.steps_per_check)
        self.wall += time.perf_counter() - t0

    def settle(self) -> dict[str, Any]:
        p = self.protocol
        m = self.m
        self.d.ctrl[:] = self.ctrl0
        m.opt.gravity[:] = 0.0
        const = np.asarray(self.sim.constant_wrench, dtype=float)
        t_end = p.preload_time + p.load_time + p.settle_time
        while self.d.time < t_end:
            t = self.d.time
            s = min(t / p.preload_time, 1.0)
            self.d.ctrl[:] = self.ctrl0 + s * (self.ctrl_ref - self.ctrl0)
            g = min(max((t - p.preload_time) / p.load_time, 0.0), 1.0)
            m.opt.gravity[:] = g * self.gravity
            self.step(g * const)
        self.d.ctrl[:] = self.ctrl_ref
        m.opt.gravity[:] = self.gravity
        self.ref_pos, self.ref_rot = self.object_pose()
        lost = [k for k, f in enumerate(self.contact_forces()) if f is None]
        return {"settled_at": float(self.d.time), "contacts_lost_settling": lost}

    # ------------------------------------------------------------------ measurements
    def object_pose(self) -> tuple[Array, Array]:
        b = self.sim.object_body
        return self.d.xpos[b].copy(), self.d.xmat[b].reshape(3, 3).copy()

    def displacement(self) -> Array:
        pos, rot = self.object_pose()
        dth = pin.log3(rot @ self.ref_rot.T)
        return np.concatenate([pos - self.ref_pos, dth])[self.dofs]

    def _contacts(self) -> list[int | None]:
        """Index in ``d.contact`` of each tip's contact with the object (None: none)."""
        out: list[int | None] = [None] * len(self.sim.tip_geoms)
        where = {g: k for k, g in enumerate(self.sim.tip_geoms)}
        for i in range(self.d.ncon):
            c = self.d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if g2 == self.obj_geom and g1 in where:
                out[where[g1]] = i
            elif g1 == self.obj_geom and g2 in where:
                out[where[g2]] = i
        return out

    def contact_forces(self) -> list[Array | None]:
        """Per contact: (normal, t1, t2) force [N], or None when not touching."""
        out: list[Array | None] = []
        f6 = np.zeros(6)
        for i in self._contacts():
            if i is None:
                out.append(None)
                continue
            self.mujoco.mj_contactForce(self.m, self.d, i, f6)
            out.append(f6[:3].copy() if f6[0] > 0 else None)
        return out

    def friction_ratios(self) -> Array:
        """``|f_t| / (μ f_n)`` at each contact (0 when not touching)."""
        out = np.zeros(len(self.sim.tip_geoms))
        for k, f in enumerate(self.contact_forces()):
            if f is not None:
                out[k] = math.hypot(f[1], f[2]) / (self.grasp.contacts[k].mu * f[0])
        return out

    def slip_speeds(self) -> Array:
        """Tangential relative speed at each contact [m/s] (inf when not touching)."""
        out = np.full(len(self.sim.tip_geoms), np.inf)
        v6 = np.zeros(6)
        xbody = self.mujoco.mjtObj.mjOBJ_XBODY
        for k, i in enumerate(self._contacts()):
            if i is None:
                continue
            c = self.d.contact[i]
            p = np.asarray(c.pos)
            n = np.asarray(c.frame[:3])
            vel = []
            for body in (self.sim.object_body, self.sim.tip_bodies[k]):
                self.mujoco.mj_objectVelocity(self.m, self.d, xbody, body, v6, 0)
                vel.append(v6[3:] + _cross(v6[:3], p - self.d.xpos[body]))
            rel = vel[0] - vel[1]
            tang = rel - n * float(rel @ n)
            out[k] = math.sqrt(float(tang @ tang))
        return out

    def object_speed(self) -> float:
        """Object speed [m/s], rotations times the lever arm."""
        v6 = np.zeros(6)
        self.mujoco.mj_objectVelocity(
            self.m, self.d, self.mujoco.mjtObj.mjOBJ_XBODY, self.sim.object_body, v6, 0
        )
        twist = np.concatenate([v6[3:], v6[:3]])[self.dofs]
        w = np.array([1.0 if i < 3 else self.lever for i in self.dofs])
        return float(np.linalg.norm(twist * w))

    def path_distance(self, disp: Array, qs: Array) -> float:
        """Distance of two displacements, rotations times the lever arm [m]."""
        diff = np.asarray(disp - qs, dtype=float)
        w = np.array([1.0 if i < 3 else self.lever for i in self.dofs])
        return float(np.linalg.norm(diff * w))


def _qs_interpolator(reference: StabilityResult, dofs: list[int]) -> tuple[Array, Array]:
    """Pingrasp's path as (α (p,), displacement from its first point (p, k))."""
    alphas = np.asarray(reference.path_alpha, dtype=float)
    poses = np.asarray(reference.path_pose, dtype=float)
    if alphas.size == 0:
        return np.zeros(1), np.zeros((1, len(dofs)))
    p0, r0 = poses[0, :3, 3], poses[0, :3, :3]
    disp = np.array(
        [np.concatenate([T[:3, 3] - p0, pin.log3(T[:3, :3] @ r0.T)])[dofs] for T in poses]
    )
    order = np.argsort(alphas, kind="stable")
    return alphas[order], disp[order]


def _path_slope(alpha: float, table: tuple[Array, Array], run: _Run) -> float:
    """``|dX/dα|`` of the quasi-static path at α [m/N] (rotations times the lever arm)."""
    a, disp = table
    if a.size < 2:
        return 0.0
    i = int(np.clip(np.searchsorted(a, alpha), 1, a.size - 1))
    da = float(a[i] - a[i - 1])
    if da <= 0:
        return 0.0
    w = np.array([1.0 if j < 3 else run.lever for j in run.dofs])
    return float(np.linalg.norm((disp[i] - disp[i - 1]) * w) / da)


def _qs_at(alpha: float, table: tuple[Array, Array]) -> Array:
    a, disp = table
    if alpha > a[-1]:
        return disp[-1]
    return np.array([np.interp(alpha, a, disp[:, j]) for j in range(disp.shape[1])])


def _finger_name(sim: SimModel, k: int | None) -> str | None:
    return None if k is None else sim.grasp.contacts[k].finger


def simulate(
    sim: SimModel,
    direction: Any,
    protocol: RampProtocol | None = None,
    reference: StabilityResult | None = None,
    hold_alpha: float | None = None,
) -> SimulationResult:
    """Settle, ramp (or ramp and hold) along one direction, and detect the limit.

    Args:
        sim: the compiled model (:func:`~pingrasp.sim.build_model`).
        direction: the disturbance direction (as for :func:`pingrasp.analyse`).
        protocol: the protocol (default :class:`RampProtocol`).
        reference: pingrasp's exact result for the direction (computed when None).
        hold_alpha: ramp to this load [N] and hold it for ``protocol.hold_time`` instead of
            ramping to a limit.

    Returns:
        The :class:`SimulationResult`; its ``alpha`` is the engine's limit.
    """
    protocol = protocol or RampProtocol()
    grasp = sim.grasp
    d6 = direction_6d(grasp, direction)
    if reference is None:
        reference = max_disturbance(grasp, d6)
    wall_start = time.perf_counter()
    run = _Run(sim, protocol)
    diag = run.settle()
    table = _qs_interpolator(reference, run.dofs)
    predicted = max(float(reference.alpha_max), 0.05)
    base_wrench = np.asarray(sim.constant_wrench, dtype=float)
    if hold_alpha is not None:
        a_start = protocol.start_fraction * hold_alpha
        a_stop = float(hold_alpha)
    else:
        a_start = protocol.start_fraction * predicted
        a_stop = protocol.max_fraction * predicted + 1.0
    times, alphas, disps, qss, slips = [], [], [], [], []
    mode, contact = "held", None
    alpha = 0.0
    t_ramp = run.d.time
    t_hold_end = math.inf
    t_next_record = t_ramp
    above = fast = 0
    rate_seen = protocol.fast_rate
    ratios = [run.friction_ratios()]
    episode_start: list[float | None] = [None] * grasp.n_contacts
    episode_distance = np.zeros(grasp.n_contacts)
    k_above = 0
    first_slip_alpha = first_fast_alpha = 0.0
    dt = run.steps_per_check * run.m.opt.timestep
    limit = math.nan
    if diag["contacts_lost_settling"]:
        mode, limit = "base_load_not_held", 0.0
        contact = _finger_name(sim, diag["contacts_lost_settling"][0])
    while mode == "held":
        if alpha < a_start:
            alpha = min(alpha + protocol.fast_rate * dt, a_start)
        elif alpha < a_stop:
            alpha = min(alpha + protocol.rate * dt, a_stop)
        elif hold_alpha is not None and math.isinf(t_hold_end):
            t_hold_end = run.d.time + protocol.hold_time
        if (hold_alpha is None and alpha >= a_stop) or run.d.time >= t_hold_end:
            limit = alpha
            break
        run.step(base_wrench + alpha * d6)
        disp = run.displacement()
        qs = _qs_at(alpha, table)
        speeds = run.slip_speeds()
        if run.d.time >= t_next_record:
            times.append(run.d.time)
            alphas.append(alpha)
            disps.append(disp)
            past = alpha > table[0][-1]
            qss.append(np.full(len(run.dofs), np.nan) if past else qs)
            slips.append(float(np.max(speeds)) if np.all(np.isfinite(speeds)) else math.inf)
            t_next_record += protocol.record_interval
        lost = np.flatnonzero(~np.isfinite(speeds))
        if lost.size:
            k_lost = int(lost[0])
            # a tip that leaves the surface while it was sliding, or with its force on the
            # cone during the last `confirm` checks, slid off it: a slip, from its onset
            ratio = float(np.max([r[k_lost] for r in ratios]))
            sliding = ratio >= protocol.cone_ratio or (above > 0 and k_above == k_lost)
            mode = "slip" if sliding else "separation"
            contact = _finger_name(sim, k_lost)
            limit = first_slip_alpha if (above > 0 and k_above == k_lost) else alpha
            diag["friction_ratio_before_loss"] = ratio
            break
        ratios.append(run.friction_ratios())
        del ratios[: -protocol.confirm]
        # sliding episodes: from the check a contact's slip speed first exceeds the floor
        for k, v in enumerate(speeds):
            if v > protocol.slip_floor:
                if episode_start[k] is None:
                    episode_start[k] = alpha
                episode_distance[k] += v * dt
            else:
                episode_start[k], episode_distance[k] = None, 0.0
        k_max = int(np.argmax(speeds))
        if speeds[k_max] > protocol.slip_speed:
            if above == 0:
                first_slip_alpha, k_above = alpha, k_max
            above += 1
            if above >= protocol.confirm:
                start = episode_start[k_above]
                mode, contact = "slip", _finger_name(sim, k_above)
                limit = start if start is not None else first_slip_alpha
                break
        else:
            above = 0
        k_far = int(np.argmax(episode_distance))
        if episode_distance[k_far] > protocol.slip_distance:  # a slow, steady slide
            start = episode_start[k_far]
            mode, contact = "slip", _finger_name(sim, k_far)
            limit = start if start is not None else alpha
            diag["slow_slide"] = True
            break
        # run-away: the object moves much faster than the quasi-static path at this rate
        rate_now = protocol.fast_rate if alpha < a_start else protocol.rate
        if alpha >= a_stop:
            rate_now = 0.0
        # the object catches up with a faster ramp over a few damping times: the rate the
        # speed is compared with decays from the fast one over 0.5 s
        rate_seen = max(rate_now, rate_seen * math.exp(-dt / 0.5))
        v_qs = rate_seen * _path_slope(alpha, table, run)
        speed = run.object_speed()
        if speed > protocol.runaway_factor * v_qs + protocol.runaway_speed:
            if fast == 0:
                first_fast_alpha = alpha
            fast += 1
            if fast >= protocol.confirm:
                mode, limit = "instability", first_fast_alpha
                break
        else:
            fast = 0
        dist = run.path_distance(disp, qs)
        allowed = protocol.path_deviation + protocol.path_deviation_relative * run.path_distance(
            qs, np.zeros_like(qs)
        )
        if dist > allowed:
            mode, limit = "instability", alpha
            diag["left_path"] = True
            break
    diag.update(
        settled_position=run.ref_pos.tolist(),
        qs_reference_position=np.asarray(reference.path_pose, dtype=float)[0, :3, 3].tolist()
        if np.asarray(reference.path_pose).shape[0]
        else run.ref_pos.tolist(),
        alpha_start=a_start,
        alpha_stop=a_stop,
        hold_alpha=hold_alpha,
        path_distance_final=run.path_distance(run.displacement(), _qs_at(alpha, table)),
        alpha_at_detection=alpha,
        engine_wall_time=run.wall,
        limit_in_fast_ramp=bool(mode != "held" and alpha <= a_start),
    )
    times.append(run.d.time)
    alphas.append(alpha)
    disps.append(run.displacement())
    qss.append(_qs_at(alpha, table))
    sp = run.slip_speeds()
    slips.append(float(np.max(sp)) if np.all(np.isfinite(sp)) else math.inf)
    return SimulationResult(
        engine="mujoco",
        direction=d6[run.dofs],
        alpha=float(limit),
        mode=mode,
        limiting_contact=contact,
        alpha_exact=float(reference.alpha_max),
        mode_exact=str(reference.mode),
        rate=0.0 if hold_alpha is not None else protocol.rate,
        tip_radius=sim.tip_radius,
        times=np.array(times),
        alphas=np.array(alphas),
        displacements=np.array(disps),
        qs_displacements=np.array(qss),
        slip_speeds=np.array(slips),
        simulated_time=float(run.d.time),
        wall_time=time.perf_counter() - wall_start,
        settings=sim.settings.to_dict(),
        protocol=protocol.to_dict(),
        diagnostics=diag,
    )


def hold(
    sim: SimModel,
    direction: Any,
    alpha: float,
    protocol: RampProtocol | None = None,
    reference: StabilityResult | None = None,
) -> SimulationResult:
    """Ramp to ``alpha`` [N] and hold it (:attr:`RampProtocol.hold_time`); mode ``held`` or not."""
    if not (math.isfinite(alpha) and alpha >= 0):
        raise InputError("alpha", f"expected a load >= 0 N, got {alpha}")
    return simulate(sim, direction, protocol, reference, hold_alpha=alpha)


#: The hold protocol used around folds (docs/simulate.md): a slow ramp from zero and a
#: small contact sphere, since a fold's path can pass within a few hundredths of a newton
#: of a friction cone (the paper's grasp along (±1, 0) with its weight).
FOLD_PROTOCOL = RampProtocol(rate=0.05, start_fraction=0.5, hold_time=3.0)
#: Contact sphere radius of the hold protocol [m].
FOLD_TIP_RADIUS = 2e-5


@dataclass(frozen=True)
class FoldBracket:
    """Holds just below and just above a predicted fold.

    Attributes:
        alpha_exact: pingrasp's fold load [N].
        below: the hold at ``(1 − margin) alpha_exact``.
        above: the hold at ``(1 + margin) alpha_exact``.
        margin: the relative margin.
    """

    alpha_exact: float
    below: SimulationResult
    above: SimulationResult
    margin: float

    @property
    def confirmed(self) -> bool:
        """Held below and lost (by a fold) above."""
        return self.below.mode == "held" and self.above.mode == "instability"

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        return {
            "alpha_exact": self.alpha_exact,
            "margin": self.margin,
            "confirmed": self.confirmed,
            "below": self.below.to_dict(),
            "above": self.above.to_dict(),
        }


def fold_bracket(
    sim: SimModel,
    direction: Any,
    reference: StabilityResult,
    margin: float = 0.02,
    protocol: RampProtocol | None = None,
) -> FoldBracket:
    """Hold ``(1 ∓ margin)`` times pingrasp's fold load and say what the engine does.

    Args:
        sim: the compiled model (use :data:`FOLD_TIP_RADIUS` for the paper's grasp).
        direction: the disturbance direction.
        reference: pingrasp's result for it (mode ``instability``).
        margin: relative distance of the two holds from the fold, in (0, 1).
        protocol: the protocol (default :data:`FOLD_PROTOCOL`).
    """
    if not (0 < margin < 1):
        raise InputError("margin", f"expected a relative margin in (0, 1), got {margin}")
    protocol = protocol or FOLD_PROTOCOL
    a = float(reference.alpha_max)
    below = hold(sim, direction, (1 - margin) * a, protocol, reference)
    above = hold(sim, direction, (1 + margin) * a, protocol, reference)
    return FoldBracket(alpha_exact=a, below=below, above=above, margin=margin)
