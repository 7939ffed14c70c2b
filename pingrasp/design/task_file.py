"""Task files: a manipulation task (mass, gravity, waypoints, threshold) as a small TOML file.

:func:`load_task` reads a file into a :class:`~pingrasp.design.task.Task`;
:func:`load_task_file` also returns its name and required threshold (:class:`TaskFile`).
The reader lives next to :class:`Task` (the design layer) because it builds one; it uses
the shared field readers of :mod:`pingrasp.io.fields`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..constants import STANDARD_GRAVITY
from ..exceptions import (
    InputError,
    UnknownNameError,
)
from ..io.fields import describe_value, number
from ..safety import read_toml_file
from .task import Task

#: Largest task file read [bytes] (1 MiB).
MAX_TASK_BYTES = 1 << 20
#: Largest waypoint coordinate and gravity component [m, m/s²] (as object positions): a
#: 1e200 m waypoint overflows the segment lengths and the acceleration directions.
MAX_TASK_COORDINATE = 1e6
#: Largest object mass [kg] (its weight stays below the grasps' force cap, 1e12 N).
MAX_TASK_MASS = 1e10

# --------------------------------------------------------------------------- tasks
_TASK_KEYS = ("name", "mass", "gravity", "waypoints", "threshold")


_WAYPOINT_KEYS = ("name", "position")


@dataclass(frozen=True)
class TaskFile:
    """A task file read by :func:`load_task_file`.

    Attributes:
        task: the task.
        name: its label (default: the file name).
        threshold: the required disturbance [N] if the file gives one, else None.
        path: the file read.
    """

    task: Task
    name: str
    threshold: float | None
    path: Path | None = None


def load_task(path: str | os.PathLike[str]) -> Task:
    """Read a task file (TOML) into a :class:`~pingrasp.design.task.Task`.

    Format (``examples/paper_task.toml`` is the paper's pick-and-place task)::

        name = "pick and place"      # optional label
        mass = 1.0                   # [kg], required
        gravity = [0.0, -9.81]       # [m/s²], world; 2 components (planar) or 3
        threshold = 0.7              # optional required disturbance [N]
        [[waypoints]]                # at least two, visited in order at rest
        name = "O"                   # optional label
        position = [0.0, 0.0]        # [m], world; 2 or 3 components like gravity

    Args:
        path: the file, or the name of a shipped one (``"paper_task"``).

    Raises:
        ModelLoadError: the file is missing, too large or not valid TOML.
        UnknownNameError: an unknown key (the message lists the valid ones).
        InputError: a bad value (the field names the key).
    """
    return load_task_file(path).task


def load_task_file(path: str | os.PathLike[str]) -> TaskFile:
    """:func:`load_task` with the file's name and threshold.

    ``path`` may also name a task file shipped in ``pingrasp.examples`` (``"paper_task"``).
    """
    file = Path(path).expanduser()
    if not file.exists() and file.name == os.fspath(path) and file.suffix in ("", ".toml"):
        from importlib.resources import files

        shipped = Path(str(files("pingrasp.examples").joinpath(f"{file.stem}.toml")))
        if shipped.is_file():
            file = shipped
    # a regular file (not /dev/zero) of at most 1 MiB, read at most that far; UTF-8;
    # nesting checked before tomllib recurses (pingrasp.safety)
    data = read_toml_file(file, MAX_TASK_BYTES, "task file")
    try:
        return task_file_from_dict(data, default_name=file.stem, path=file)
    except UnknownNameError:
        raise
    except InputError as exc:
        raise InputError(exc.field, f"{str(exc).split(': ', 1)[-1]} (in {file})") from exc


def task_file_from_dict(
    data: Mapping[str, Any], default_name: str = "task", path: Path | None = None
) -> TaskFile:
    """Build a :class:`TaskFile` from a parsed task file (see :func:`load_task`)."""
    for key in data:
        if key not in _TASK_KEYS:
            raise UnknownNameError("task", str(key), _TASK_KEYS, what="key")
    for key in ("mass", "waypoints"):
        if key not in data:
            raise InputError(key, "required in a task file")
    name = data.get("name", default_name)
    if not isinstance(name, str):
        raise InputError("name", f"expected a string, got {name!r}")
    mass = data["mass"]
    if isinstance(mass, bool) or not isinstance(mass, int | float):
        raise InputError("mass", f"expected a mass [kg], got {describe_value(mass)}")
    mass = number(mass, "mass", positive=True, maximum=MAX_TASK_MASS)
    waypoints = data["waypoints"]
    if not isinstance(waypoints, list) or len(waypoints) < 2:
        raise InputError("waypoints", "expected at least two [[waypoints]] tables")
    positions, names = [], []
    for i, w in enumerate(waypoints):
        if not isinstance(w, Mapping):
            raise InputError(f"waypoints[{i}]", "expected a table {name, position}")
        for key in w:
            if key not in _WAYPOINT_KEYS:
                raise UnknownNameError(f"waypoints[{i}]", str(key), _WAYPOINT_KEYS, what="key")
        if "position" not in w:
            raise InputError(f"waypoints[{i}].position", "required [m]")
        positions.append(_numbers(w["position"], f"waypoints[{i}].position"))
        names.append(str(w.get("name", f"P{i}")))
    dims = {len(p) for p in positions}
    if len(dims) != 1:
        raise InputError("waypoints", "every position needs the same number of components")
    dim = dims.pop()
    kwargs: dict[str, Any] = {}
    if "gravity" in data:
        g = _numbers(data["gravity"], "gravity")
        if len(g) != dim:
            raise InputError("gravity", f"expected {dim} components like the waypoints [m/s²]")
        kwargs["gravity"] = g
    elif dim == 3:
        kwargs["gravity"] = [0.0, 0.0, -STANDARD_GRAVITY]
    threshold = data.get("threshold")
    if threshold is not None:
        if isinstance(threshold, bool) or not isinstance(threshold, int | float):
            raise InputError("threshold", f"expected a force [N], got {describe_value(threshold)}")
        threshold = number(threshold, "threshold", minimum=0.0)
    task = Task(np.array(positions), float(mass), tuple(names), **kwargs)
    return TaskFile(task, name, threshold, path)


def _numbers(value: Any, field: str, limit: float = MAX_TASK_COORDINATE) -> list[float]:
    """A list of finite numbers of magnitude at most ``limit`` (positions, gravity)."""
    if not isinstance(value, list) or not all(
        isinstance(x, int | float) and not isinstance(x, bool) for x in value
    ):
        raise InputError(field, f"expected a list of numbers, got {describe_value(value)}")
    out = [number(x, f"{field}[{i}]") for i, x in enumerate(value)]
    big = [i for i, x in enumerate(out) if abs(x) > limit]
    if big:
        raise InputError(
            f"{field}[{big[0]}]", f"expected a magnitude <= {limit:g}, got {out[big[0]]:g}"
        )
    return out
