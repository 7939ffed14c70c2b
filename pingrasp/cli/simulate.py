"""The ``pingrasp simulate`` command: a grasp file's limits checked in MuJoCo.

Usage::

    pingrasp simulate GRASP [--direction C ...] [--engine mujoco] [--json OUT]
                            [--extrapolate] [--rate N_PER_S] [--tip-radius M]
                            [--no-weight] [--fold-margin F]

For each direction (the file's ``[analysis]`` directions plus ``--direction``; none: the
default directions) it computes pingrasp's exact α_max, builds the MuJoCo model of the
grasp (:mod:`pingrasp.sim`), settles it under the base load, ramps the disturbance and
prints the engine's α next to α_max with the modes and the simulated and wall times.
``--extrapolate`` runs the design of :mod:`pingrasp.sim.extrapolate` and prints the
engine's limit for a point tip, zero ramp rate and stiff contact. Where pingrasp predicts
a fold (mode ``instability``) it also holds the load ``--fold-margin`` below and above the
fold (:func:`pingrasp.sim.fold_bracket`). Without MuJoCo it prints
``pingrasp: error: ... pip install "pingrasp[sim]"`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError
from ..io.atomic import atomic_write_text
from .common import add_direction_argument

Array = NDArray[np.float64]

ENGINES = ("mujoco",)


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``simulate`` command to a parser's subparsers; its handler is ``func``.

    Returns:
        The ``simulate`` parser.
    """
    p: argparse.ArgumentParser = subparsers.add_parser(
        "simulate",
        help="check the limits in a physics engine (MuJoCo)",
        description=(
            "Simulate the grasp in MuJoCo: settle under the base load, ramp the disturbance "
            "along each direction and print the engine's limit next to pingrasp's exact "
            "alpha_max, with the modes (docs/simulate.md). Needs pip install "
            '"pingrasp[sim]".'
        ),
    )
    p.add_argument("grasp", metavar="GRASP", help="a TOML grasp file, or a shipped example name")
    add_direction_argument(p)
    p.add_argument("--engine", choices=ENGINES, default="mujoco", help="physics engine")
    p.add_argument("--json", metavar="OUT", help="write every result as JSON to OUT ('-': stdout)")
    p.add_argument(
        "--extrapolate",
        action="store_true",
        help="fit the limit over tip radius, ramp rate and contact stiffness (7 runs per "
        "direction) and print the extrapolated limit",
    )
    p.add_argument("--rate", type=float, help="slow ramp rate [N/s] of a single run (0.2)")
    p.add_argument("--tip-radius", type=float, help="contact sphere radius [m] of a single run")
    p.add_argument("--no-weight", action="store_true", help="drop the base load")
    p.add_argument(
        "--fold-margin",
        type=float,
        default=0.02,
        help="relative margin of the holds around a predicted fold (0.02; 0: no holds)",
    )
    p.set_defaults(func=run)
    return p


def _positive(value: float | None, field: str, what: str) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise InputError(field, f"expected {what} > 0, got {value}")


def run(args: argparse.Namespace) -> int:
    """Run ``pingrasp simulate`` (module docstring); returns the exit status."""
    from ..sim.mujoco_model import contact_tip_radius, import_mujoco

    _positive(args.rate, "--rate", "a ramp rate [N/s]")
    _positive(args.tip_radius, "--tip-radius", "a radius [m]")
    if args.extrapolate and (args.rate is not None or args.tip_radius is not None):
        raise InputError(
            "--extrapolate", "sets the rates and radii itself; drop --rate/--tip-radius"
        )
    if not (math.isfinite(args.fold_margin) and 0 <= args.fold_margin < 1):
        raise InputError("--fold-margin", f"expected a value in [0, 1), got {args.fold_margin}")
    import_mujoco()  # fail early, with the install command
    from ..io.grasp_reader import load_grasp_file
    from ..sim import (
        FOLD_TIP_RADIUS,
        RampProtocol,
        SimSettings,
        build_model,
        extrapolate,
        fold_bracket,
        simulate,
    )
    from ..stability import analyse, default_directions, direction_6d

    gf = load_grasp_file(args.grasp)
    grasp = gf.grasp
    if args.no_weight:
        grasp = grasp.replace(base_load=np.zeros(6))
    dirs: list[Array] = [
        np.asarray(d, dtype=float) for d in (gf.directions if gf.directions is not None else [])
    ]
    for i, comps in enumerate(args.direction or []):
        field = f"--direction[{i}]" if len(args.direction) > 1 else "--direction"
        direction_6d(grasp, comps, field)
        dirs.append(np.asarray(comps, dtype=float))
    if not dirs:
        dirs = [np.asarray(d, dtype=float) for d in default_directions(grasp)]
    exacts = analyse(grasp, dirs)
    protocol = RampProtocol() if args.rate is None else RampProtocol(rate=args.rate)
    settings = SimSettings(tip_radius=args.tip_radius)
    sim = None if args.extrapolate else build_model(grasp, settings)
    rows: list[list[str]] = []
    payload: list[dict[str, Any]] = []
    for d, ex in zip(dirs, exacts, strict=True):
        entry: dict[str, Any] = {"direction": d.tolist(), "exact": ex.to_dict()}
        if args.extrapolate:
            fit = extrapolate(grasp, d, reference=ex)
            entry["extrapolation"] = fit.to_dict()
            alpha, mode, wall, simt = fit.alpha, fit.mode, fit.wall_time, fit.simulated_time
        else:
            assert sim is not None
            res = simulate(sim, d, protocol, ex)
            entry["simulation"] = res.to_dict()
            alpha, mode, wall, simt = res.alpha, res.mode, res.wall_time, res.simulated_time
        note = ""
        if ex.mode == "instability" and args.fold_margin > 0:
            fsim = build_model(grasp, SimSettings(tip_radius=FOLD_TIP_RADIUS))
            br = fold_bracket(fsim, d, ex, args.fold_margin)
            entry["fold_bracket"] = br.to_dict()
            note = (
                f"hold {br.below.diagnostics['hold_alpha']:.3f}: {br.below.mode}; "
                f"hold {br.above.diagnostics['hold_alpha']:.3f}: {br.above.mode}"
            )
            wall += br.below.wall_time + br.above.wall_time
            simt += br.below.simulated_time + br.above.simulated_time
        err = 100.0 * (alpha / ex.alpha_max - 1.0) if ex.alpha_max > 0 else float("nan")
        rows.append(
            [
                "(" + ", ".join(f"{c:.3f}" for c in d) + ")",
                f"{ex.alpha_max:.4f}",
                ex.mode,
                f"{alpha:.4f}",
                mode,
                f"{err:+.2f}",
                f"{simt:.1f}",
                f"{wall:.1f}",
                note,
            ]
        )
        payload.append(entry)
    text = json.dumps(
        {
            "grasp": grasp.name,
            "file": str(gf.path),
            "engine": args.engine,
            "extrapolated": bool(args.extrapolate),
            "results": payload,
        }
    )
    if args.json == "-":
        print(text)
        return 0
    if args.json is not None:
        atomic_write_text(args.json, text + "\n", "--json")
    how = (
        "extrapolated to a point tip, zero rate and stiff contact"
        if args.extrapolate
        else f"one run: tip radius {contact_tip_radius(grasp, settings):g} m, "
        f"ramp {protocol.rate:g} N/s (biased low; --extrapolate fits the bias out)"
    )
    print(f"grasp '{grasp.name}' ({gf.path}); engine {args.engine}, {how}")
    header = [
        "direction",
        "pingrasp alpha_max [N]",
        "mode",
        f"{args.engine} alpha [N]",
        "mode",
        "error [%]",
        "simulated [s]",
        "wall [s]",
        "fold holds",
    ]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    out = sys.stdout
    print("  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip(), file=out)
    print("  ".join("-" * w for w in widths), file=out)
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip(), file=out)
    if args.json is not None:
        print(f"results written to {args.json}")
    return 0
