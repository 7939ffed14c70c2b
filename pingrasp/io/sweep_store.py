"""The files of a sweep: rows as CSV, the metadata that makes a sweep resumable.

A sweep with ``out=DIR`` appends its rows to ``DIR/rows.csv`` (:func:`write_rows`,
:func:`read_rows`: one :class:`SweepRow` per point and direction), describes itself in
``DIR/sweep.json`` (checked on resume: the same sweep, the same inputs) and ends with
``DIR/results.npz`` and ``DIR/results.json``. See ``docs/selection.md``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..constants import ERROR_MODES, FAILED_AT_REST
from ..exceptions import InputError
from .atomic import atomic_write_text, make_folder, open_append, output_error

Array = NDArray[np.float64]


#: Version of the files :func:`sweep` writes (``sweep.json``).
FILE_FORMAT = 1


#: File names inside a sweep's output folder.
ROWS_FILE = "rows.csv"


META_FILE = "sweep.json"


NPZ_FILE = "results.npz"


JSON_FILE = "results.json"


# ====================================================================== rows
def _num(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def _unnum(x: Any) -> float:
    return float("nan") if x is None or x == "" else float(x)


@dataclass(frozen=True)
class SweepRow:
    """One point and one direction.

    Attributes:
        point: index of the point in the design (C order over the grid axes).
        params: the point's parameters, ``(name, value)`` in design order.
        direction_index: index of the direction in the sweep's directions.
        direction: the direction as given (normalised by the solver), shape (w,).
        alpha_max: largest disturbance held [N]; 0 when the grasp fails before any
            disturbance (:data:`FAILED_AT_REST`), NaN when not analysed
            (:data:`ERROR_MODES`); a lower bound when the mode is ``"search_limit"``.
        mode: the solver's mode, or one of :data:`ERROR_MODES`.
        limiting_contact: finger of the limiting contact, if any.
        energy: energy stored at the limit [J] (NaN when not analysed).
        position: object origin at the limit, world axes [m] (NaN when not analysed).
        displacement: object displacement at the limit from the settled reference state,
            reduced components [m, rad] (empty when not analysed).
        energy_paper: Algorithm 1's line-16 energy [J] (NaN for the other methods).
        attempt: 0 when the primary options succeeded, ``i`` when the i-th fallback did.
        message: the error message for error modes, else ``""``.
        metrics: the point's quality metrics asked for (``sweep(..., metrics=...)``),
            ``(name, value)`` in :data:`pingrasp.quality.METRICS` order; the same in every
            direction's row of a point; None where not computed (see
            ``docs/selection.md``).
    """

    point: int
    params: tuple[tuple[str, Any], ...]
    direction_index: int
    direction: tuple[float, ...]
    alpha_max: float
    mode: str
    limiting_contact: str | None
    energy: float
    position: tuple[float, float, float]
    displacement: tuple[float, ...] = ()
    energy_paper: float = float("nan")
    attempt: int = 0
    message: str = ""
    metrics: tuple[tuple[str, float | bool | None], ...] = ()

    @property
    def param_dict(self) -> dict[str, Any]:
        """The parameters as a dict."""
        return dict(self.params)

    @property
    def analysed(self) -> bool:
        """True when the solver gave an answer for this row."""
        return self.mode not in ERROR_MODES

    def admissible(self, threshold: float) -> bool:
        """``alpha_max >= threshold`` with a grasp that holds at rest [N]."""
        return (
            self.analysed and self.mode not in FAILED_AT_REST and bool(self.alpha_max >= threshold)
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (NaN as None)."""
        return {
            "point": self.point,
            **{k: plain(v) for k, v in self.params},
            "direction_index": self.direction_index,
            "direction": [float(x) for x in self.direction],
            "alpha_max": _num(self.alpha_max),
            "mode": self.mode,
            "limiting_contact": self.limiting_contact,
            "energy": _num(self.energy),
            "position": [_num(x) for x in self.position],
            "displacement": [_num(x) for x in self.displacement],
            "energy_paper": _num(self.energy_paper),
            "attempt": self.attempt,
            "message": self.message,
            **{k: _metric_plain(v) for k, v in self.metrics},
        }

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], names: Sequence[str], metrics: Sequence[str] = ()
    ) -> SweepRow:
        """The row of :meth:`to_dict` (parameters: keys ``names``; metrics: ``metrics``)."""
        pos = [_unnum(x) for x in data["position"]]
        return cls(
            point=int(data["point"]),
            params=tuple((n, data[n]) for n in names),
            direction_index=int(data["direction_index"]),
            direction=tuple(float(x) for x in data["direction"]),
            alpha_max=_unnum(data["alpha_max"]),
            mode=str(data["mode"]),
            limiting_contact=data["limiting_contact"] or None,
            energy=_unnum(data["energy"]),
            position=(pos[0], pos[1], pos[2]),
            displacement=tuple(_unnum(x) for x in data["displacement"]),
            energy_paper=_unnum(data["energy_paper"]),
            attempt=int(data["attempt"]),
            message=str(data["message"] or ""),
            metrics=tuple((m, _metric_value(data[m])) for m in metrics),
        )


# ---------------------------------------------------------------- metric columns
def _metric_plain(v: float | bool | None) -> float | bool | None:
    """A metric value for JSON: NaN/inf as None (as the other numbers of a row)."""
    if isinstance(v, bool) or v is None:
        return v
    return _num(float(v))


def _metric_value(v: Any) -> float | bool | None:
    if v is None or isinstance(v, bool):
        return v
    return float(v)


def _metric_cell(v: float | bool | None) -> str:
    """A metric as a CSV cell: JSON (true/false, exact float repr), empty for None."""
    if v is None:
        return ""
    return json.dumps(v if isinstance(v, bool) else float(v))


def _metric_from_cell(cell: str) -> float | bool | None:
    return None if cell == "" else _metric_value(json.loads(cell))


_ROW_FIELDS = (
    "direction_index",
    "direction",
    "alpha_max",
    "mode",
    "limiting_contact",
    "energy",
    "position",
    "displacement",
    "energy_paper",
    "attempt",
    "message",
)


_JSON_FIELDS = ("direction", "position", "displacement")


def _csv_header(names: Sequence[str], metrics: Sequence[str] = ()) -> list[str]:
    return ["point", *names, *_ROW_FIELDS, *metrics]


def _csv_cells(row: SweepRow) -> list[str]:
    d = row.to_dict()
    cells = [str(row.point)] + [json.dumps(plain(v)) for _, v in row.params]
    for key in _ROW_FIELDS:
        v = d[key]
        if key in _JSON_FIELDS:
            cells.append(json.dumps(v))
        elif v is None:
            cells.append("")
        else:
            cells.append(repr(v) if isinstance(v, float) else str(v))
    cells += [_metric_cell(v) for _, v in row.metrics]
    return cells


def write_rows(
    path: str | os.PathLike[str],
    names: Sequence[str],
    rows: Iterable[SweepRow],
    metrics: Sequence[str] = (),
    option: str = "out",
) -> Path:
    """Write rows as CSV (one per point and direction; floats exact, NaN empty).

    Lists (direction, position, displacement) and parameter values are JSON; the quality
    metric columns ``metrics`` (after the fixed ones) are JSON numbers or booleans,
    empty when not computed. The file is replaced atomically
    (:func:`pingrasp.io.atomic.atomic_write_text`).

    Args:
        path: the CSV file.
        names: the parameter columns.
        rows: the rows.
        metrics: the quality metric columns.
        option: the option that named the folder, for error messages.

    Returns:
        The path written.

    Raises:
        OutputError: the file cannot be written (the message names ``option`` and it).
    """
    file = Path(path)
    make_folder(file.parent, option)
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow(_csv_header(names, metrics))
    for r in rows:
        writer.writerow(_csv_cells(r))
    return atomic_write_text(file, buffer.getvalue(), option)


def read_rows(
    path: str | os.PathLike[str],
    names: Sequence[str] | None = None,
    metrics: Sequence[str] | None = None,
) -> list[SweepRow]:
    """Read the rows of :func:`write_rows` (or of an interrupted sweep) back, exactly.

    Args:
        path: the CSV file.
        names: the expected parameter columns (default: those of the header).
        metrics: the expected quality metric columns (default: those of the header).

    Raises:
        InputError: the header does not match, or a row cannot be read (a row cut by an
            interrupt at the very end of the file is dropped).
    """
    file = Path(path)
    with file.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            return []
        split = header.index(_ROW_FIELDS[0]) if _ROW_FIELDS[0] in header else len(header)
        if names is None:
            names = header[1:split]
        if metrics is None:
            metrics = header[split + len(_ROW_FIELDS) :]
        if header != _csv_header(names, metrics):
            raise InputError(
                "rows",
                f"{file}: expected the columns {_csv_header(names, metrics)}, got {header}",
            )
        lines = list(reader)
    rows: list[SweepRow] = []
    for i, cells in enumerate(lines):
        try:
            if len(cells) != len(header):
                raise ValueError(f"{len(cells)} cells")
            data: dict[str, Any] = dict(zip(header, cells, strict=True))
            for n in names:
                data[n] = json.loads(data[n])
            for key in _JSON_FIELDS:
                data[key] = json.loads(data[key])
            for m in metrics:
                data[m] = _metric_from_cell(data[m])
            rows.append(SweepRow.from_dict(data, names, metrics))
        except (ValueError, KeyError, IndexError) as exc:
            if i == len(lines) - 1:  # the last line may be cut by the interrupt
                break
            raise InputError("rows", f"{file} line {i + 2}: cannot read the row ({exc})") from None
    return rows


class _RowWriter:
    """Appends rows to a CSV file as they come, flushing after each chunk.

    The file is opened without following a symlink (:func:`~pingrasp.io.atomic.open_append`);
    a failed write (a full disk) raises :class:`~pingrasp.exceptions.OutputError` naming
    ``option`` and the file.
    """

    def __init__(
        self, path: Path, names: Sequence[str], metrics: Sequence[str] = (), option: str = "out"
    ) -> None:
        self._path = path
        self._option = option
        self._fh = open_append(path, option)
        self._csv = csv.writer(self._fh)
        try:
            new = os.fstat(self._fh.fileno()).st_size == 0
            if new:
                self._csv.writerow(_csv_header(names, metrics))
                self._fh.flush()
        except OSError as exc:
            self._fh.close()
            raise output_error(option, path, exc) from None

    def write(self, rows: Iterable[SweepRow]) -> None:
        try:
            for r in rows:
                self._csv.writerow(_csv_cells(r))
            self._fh.flush()
        except OSError as exc:
            raise output_error(self._option, self._path, exc) from None

    def close(self) -> None:
        try:
            self._fh.close()
        except OSError:  # the failed write was reported already; the buffer is lost
            pass


def _comparable(meta: Mapping[str, Any]) -> dict[str, Any]:
    """The metadata that decides the rows (the status, counts and time do not)."""
    skip = ("status", "rows", "elapsed_s", "threshold")
    return {k: v for k, v in meta.items() if k not in skip}


def _write_meta(path: Path, meta: Mapping[str, Any], option: str = "out") -> None:
    atomic_write_text(path, json.dumps(meta, indent=1, allow_nan=False) + "\n", option)


def plain(v: Any) -> Any:
    """A numpy scalar or container as plain Python (for JSON and stable params)."""
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return [plain(x) for x in v.tolist()]
    if isinstance(v, list | tuple):
        return [plain(x) for x in v]
    if isinstance(v, dict):
        return {str(k): plain(x) for k, x in v.items()}
    return v
