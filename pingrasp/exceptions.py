"""Exceptions raised by pingrasp.

Every error pingrasp raises on purpose derives from :class:`PinGraspError`. Each subclass
carries a one-line message that names the offending field and says what was expected, so
the command-line interface can print it as is (exit code 2).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class PinGraspError(Exception):
    """Root of all pingrasp errors."""


class InputError(PinGraspError, ValueError):
    """A value given by the user is invalid (wrong type, shape, sign, NaN...).

    Attributes:
        field: name of the offending field, e.g. ``"gains"`` or ``"contacts[1].mu"``.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


class UnknownNameError(InputError, KeyError):
    """A name (frame, link, joint, finger, key) that does not exist.

    The message lists the valid names and suggests the closest one.

    Attributes:
        name: the name that was asked for.
        valid: the names that would have been accepted.
    """

    def __init__(self, field: str, name: str, valid: Iterable[str], what: str = "name") -> None:
        self.name = name
        self.valid = tuple(valid)
        close = difflib.get_close_matches(name, self.valid, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        shown = ", ".join(self.valid[:40]) + (", ..." if len(self.valid) > 40 else "")
        super().__init__(field, f"{what} '{name}' not found{hint}; valid: {shown or 'none'}")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class ModelLoadError(PinGraspError):
    """A URDF (or an example-robot-data robot) cannot be read or has no usable hand."""


class FingerDetectionError(ModelLoadError):
    """No finger chains could be found in a hand model."""


class ContactError(InputError):
    """The contacts are inconsistent with the hand or the object (e.g. a fingertip misses)."""


class InternalForceError(InputError):
    """A requested internal force is not in null(G) or is outside the friction cones."""


class GraspCheckError(InputError):
    """An authored grasp fails before any disturbance (unstable at rest, weight not held)."""


class IKError(PinGraspError):
    """Inverse kinematics did not reach the targets.

    Attributes:
        residual: largest remaining distance between a contact point and its target [m].
        q: the best configuration found, shape (nq,).
    """

    def __init__(self, message: str, residual: float, q: object = None) -> None:
        self.residual = residual
        self.q = q
        super().__init__(message)


class DegenerateGraspError(PinGraspError):
    """The grasp cannot resist some object motions, or a stiffness matrix is singular.

    Attributes:
        motions: unresisted object twists, one per row, world axes (linear first), or None.
    """

    def __init__(self, message: str, motions: object = None) -> None:
        self.motions = motions
        super().__init__(message)


class SolverError(PinGraspError):
    """A solver could not converge; the message says where (α) and why."""


class OutputError(PinGraspError):
    """A file pingrasp writes cannot be written (full disk, missing folder, not a regular file).

    The message names the option the path came from and the file, e.g. ``--json: cannot
    write '/dev/full': ...``.

    Attributes:
        field: the option or argument that named the file (``"--json"``, ``"out"``).
        path: the file.
    """

    def __init__(self, field: str, path: object, message: str) -> None:
        self.field = field
        self.path = path
        super().__init__(f"{field}: {message}")


class ViewerUnavailableError(PinGraspError, ImportError):
    """The viewer's optional dependency (meshcat) is not installed."""
