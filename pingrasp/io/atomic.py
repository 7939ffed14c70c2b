"""Safe writing of output files: atomic replacement, no symlink following, clear errors.

Every file pingrasp writes (sweep folders, ``--json``, ``--save-grasp``, ``-o``, ``paper
--out``, figures; the viewer's ``--html`` may use it too) goes through this module:

- :func:`atomic_write_bytes` / :func:`atomic_write_text` write the whole content to a new
  temporary file created by :func:`tempfile.mkstemp` *in the target's folder* (a random
  name opened with ``O_CREAT | O_EXCL`` and, where the platform has it, ``O_NOFOLLOW``,
  mode 0600), ``fsync`` it, give it the mode the file would have had, and move it over
  the target with :func:`os.replace` (atomic on POSIX). A reader sees the old file or the
  new one, never half of one; an interrupted write leaves the old file; a symlink
  planted at a fixed temporary name cannot redirect the write (there is no fixed name);
  a symlink *at the target* is replaced by the new file (the file it points to is not
  touched).
- :func:`open_append` opens a file for appending (a sweep's ``rows.csv``) with
  ``O_NOFOLLOW``: a symlink there is refused, not followed.
- The target must be a regular file or not exist: ``/dev/full``, a folder or a FIFO is
  refused (replacing ``/dev/full`` by a regular file as root would be worse than failing).

Any failure raises :class:`~pingrasp.exceptions.OutputError` whose one-line message names
the option the path came from and the file, e.g. ``--json: cannot write '/dev/full': it
is not a regular file`` or ``out: cannot write 'DIR/rows.csv': No space left on device``.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from pathlib import Path
from typing import TextIO

from ..exceptions import OutputError

__all__ = ["atomic_write_bytes", "atomic_write_text", "make_folder", "open_append", "output_error"]

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


def output_error(
    option: str | None, path: str | os.PathLike[str], exc: BaseException | str
) -> OutputError:
    """The :class:`OutputError` for a failed write of ``path`` (from ``option``)."""
    if isinstance(exc, OSError):
        reason = exc.strerror or str(exc)
        if exc.errno == errno.ELOOP:
            reason = "it is a symbolic link (pingrasp does not follow links it writes through)"
    else:
        reason = str(exc)
    return OutputError(option or "output", path, f"cannot write '{os.fspath(path)}': {reason}")


def _check_target(target: Path, option: str | None) -> int | None:
    """The mode of an existing regular target (None when absent); refuse other kinds."""
    try:
        st = os.lstat(target)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise output_error(option, target, exc) from None
    if stat.S_ISLNK(st.st_mode):
        return None  # os.replace replaces the link itself, never the file it points to
    if not stat.S_ISREG(st.st_mode):
        raise output_error(option, target, "it is not a regular file")
    return stat.S_IMODE(st.st_mode)


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def atomic_write_bytes(
    path: str | os.PathLike[str], data: bytes, option: str | None = None
) -> Path:
    """Write ``data`` to ``path`` atomically (see the module docstring).

    Args:
        path: the file to write (its folder must exist).
        data: the whole content.
        option: the option or argument the path came from (``"--json"``), for messages.

    Returns:
        The path written.

    Raises:
        OutputError: the folder is missing, the target is not a regular file, or the
            write fails (full disk, permissions, a file-size limit).
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    mode = _check_target(target, option)
    if not folder.is_dir():
        raise output_error(option, target, f"the folder '{folder}' does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise output_error(option, target, exc) from None
    try:
        try:
            view = memoryview(data)
            while view:
                written = os.write(fd, view)
                view = view[written:]
            os.fsync(fd)
            if hasattr(os, "fchmod"):  # mkstemp made it 0600: the mode the file would get
                os.fchmod(fd, _default_mode() if mode is None else mode)
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise output_error(option, target, exc) from None
    _fsync_folder(folder)
    return target


def atomic_write_text(
    path: str | os.PathLike[str],
    text: str,
    option: str | None = None,
    encoding: str = "utf-8",
) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode(encoding), option)


def open_append(path: str | os.PathLike[str], option: str | None = None) -> TextIO:
    """Open a regular file for appending text (created if absent), never through a symlink.

    Raises:
        OutputError: the path is a symbolic link or not a regular file, or cannot be
            opened.
    """
    target = Path(path)
    try:
        fd = os.open(target, os.O_WRONLY | os.O_APPEND | os.O_CREAT | _NOFOLLOW | _CLOEXEC, 0o666)
    except OSError as exc:
        raise output_error(option, target, exc) from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise output_error(option, target, "it is not a regular file")
        return open(fd, "a", newline="", encoding="utf-8", closefd=True)
    except BaseException:
        os.close(fd)
        raise


def make_folder(path: str | os.PathLike[str], option: str | None = None) -> Path:
    """Create a folder (and its parents) if needed.

    Raises:
        OutputError: it exists and is not a folder (``/dev/full``), or cannot be created.
    """
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise output_error(option, folder, "it exists and is not a folder") from None
    except OSError as exc:
        raise output_error(option, folder, exc) from None
    return folder


def _fsync_folder(folder: Path) -> None:
    """Make the rename durable (best effort: not every platform opens folders)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
