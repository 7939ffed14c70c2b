"""Safe reading of files from untrusted sources: size caps and a strict URDF pre-check.

A URDF or a grasp file may come from anyone. Reading one must not execute code, reach the
network or exhaust memory, and a malformed one must fail with a one-line message naming
what is wrong, before the C++ parsers (urdfdom, TinyXML2) see it:

- :func:`read_capped` reads a file of at most ``limit`` bytes (checked before reading and
  while reading), so a huge or endless file (``/dev/zero``) is refused, not loaded;
- :func:`check_urdf_text` refuses any ``<!DOCTYPE>`` or ``<!ENTITY>`` declaration (a URDF
  needs none; they are what "billion laughs" entity expansion and external-entity reads
  are made of), parses the XML with expat, and checks the kinematic tree (unique link and
  joint names, joints naming existing links, one root, no cycle) and the numbers
  (finite ``xyz``/``rpy``/``axis`` triples, a non-zero axis, ``lower <= upper``, finite
  masses and inertias);
- :func:`check_urdf_file` does both for a file and returns the parsed root element;
  it also refuses what urdfdom would refuse by printing its own ``Error: ...`` lines on
  file descriptor 2 (an unknown or missing joint type, a revolute or prismatic joint
  without ``<limit>``), and :func:`captured_fd2` catches whatever else the C++ side prints
  while a parser runs, so the user sees one line;
- :func:`read_toml_file` reads a TOML file (a regular file, at most ``limit`` bytes, UTF-8,
  nested at most :data:`MAX_TOML_DEPTH` arrays/inline tables deep, checked before
  :mod:`tomllib` recurses into it).

Nothing here follows a ``package://`` or ``file://`` reference: meshes are looked up by
Pinocchio in local folders only, and a mesh that cannot be found is a warning, not an
error (see :meth:`pingrasp.Hand.from_urdf`). Grasp files are TOML, capped at 1 MiB by
:mod:`pingrasp.io.grasp_reader`; no user file is ever passed to ``eval``, ``exec``, ``pickle``
or a YAML loader (a test scans the package source for them).
"""

from __future__ import annotations

import contextlib
import math
import os
import stat
import sys
import tempfile
import tomllib
import xml.etree.ElementTree as ET
import xml.parsers.expat
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .exceptions import ModelLoadError

#: Largest URDF read [bytes] (16 MiB): the largest example-robot-data URDF is ~0.2 MiB.
MAX_URDF_BYTES = 16 << 20
_CHUNK = 1 << 16
_MOVING = ("revolute", "continuous", "prismatic")
#: Joint types urdfdom knows (anything else: urdfdom prints an error and fails).
_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Deepest nesting of arrays and inline tables read from a TOML file. A grasp or task file
#: needs 3 (``analysis.directions`` is a list of lists); :mod:`tomllib` recurses once per
#: level and overflows Python's stack (RecursionError) near a few hundred.
MAX_TOML_DEPTH = 32
#: Largest integer accepted where an integer is expected (a count, an index, an option).
MAX_INTEGER = 10**9
#: The error factory each check gets: a closure that names the file.
_Fail = Callable[[str], ModelLoadError]


def describe_big_integer(value: int) -> str:
    """A huge integer described by its size (printing it may exceed Python's digit limit)."""
    try:
        return f"an integer of {len(str(abs(value)))} digits"
    except ValueError:  # beyond Python's int-to-text digit limit (4300)
        return f"an integer of about {int(abs(value).bit_length() * math.log10(2)) + 1} digits"


def read_capped(path: str | os.PathLike[str], limit: int, field: str) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes.

    The size is checked before reading and again while reading (a file that grows, or a
    device such as ``/dev/zero`` that reports size 0, is still refused).

    Args:
        path: the file.
        limit: largest accepted size [bytes].
        field: what the file is, for messages (e.g. ``"hand.urdf"``).

    Raises:
        ModelLoadError: the file is missing, not a regular file, unreadable or too large.
    """
    file = Path(path)
    try:
        if not file.is_file():
            what = "is not a regular file" if file.exists() else "not found"
            raise ModelLoadError(f"{field}: '{file}' {what}")
        size = file.stat().st_size
        if size > limit:
            raise ModelLoadError(
                f"{field}: '{file}' is {size} bytes; the limit is {limit} bytes ({_human(limit)})"
            )
        chunks: list[bytes] = []
        total = 0
        # O_NONBLOCK: a FIFO swapped in after the check above must not block the open;
        # the type is checked again on the open file (fstat), before any read
        flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
        fd = os.open(file, flags)
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise ModelLoadError(f"{field}: '{file}' is not a regular file")
            while True:
                chunk = fh.read(min(_CHUNK, limit + 1 - total))
                if not chunk:
                    break
                total += len(chunk)
                if total > limit:
                    raise ModelLoadError(
                        f"{field}: '{file}' is larger than the limit of {limit} bytes "
                        f"({_human(limit)})"
                    )
                chunks.append(chunk)
    except OSError as exc:
        raise ModelLoadError(f"{field}: '{file}' cannot be read: {exc.strerror or exc}") from exc
    return b"".join(chunks)


def read_toml_file(
    path: str | os.PathLike[str], limit: int, what: str, max_depth: int = MAX_TOML_DEPTH
) -> dict[str, Any]:
    """Read a TOML file from an untrusted source.

    The file must be a regular file (``/dev/zero``, a FIFO or a folder is refused before
    any read) of at most ``limit`` bytes (read at most ``limit + 1`` bytes), UTF-8 text,
    with arrays and inline tables nested at most ``max_depth`` deep (checked on the text
    before :mod:`tomllib` parses it, as tomllib recurses once per level).

    Args:
        path: the file.
        limit: largest accepted size [bytes].
        what: what the file is, for messages (``"grasp file"``, ``"task file"``).
        max_depth: deepest accepted nesting.

    Returns:
        The parsed document.

    Raises:
        ModelLoadError: one line naming the file and what is wrong.
    """
    file = Path(path)
    raw = read_capped(file, limit, what)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ModelLoadError(f"{what} '{file}' line {line}: not UTF-8 text") from None
    depth, line = toml_nesting(text, max_depth)
    if depth > max_depth:
        raise ModelLoadError(
            f"{what} '{file}' line {line}: arrays or inline tables nested more than "
            f"{max_depth} deep; the limit is {max_depth}"
        )
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelLoadError(f"{what} '{file}' is not valid TOML: {exc}") from None
    except ValueError as exc:  # an integer literal over Python's 4300-digit limit
        detail = " ".join(str(exc).split(";")[0].split())
        raise ModelLoadError(f"{what} '{file}' is not valid TOML: {detail}") from None
    except RecursionError:  # pragma: no cover - the depth check refuses this first
        raise ModelLoadError(
            f"{what} '{file}': arrays or inline tables nested too deep to parse"
        ) from None


def toml_nesting(text: str, stop_above: int | None = None) -> tuple[int, int]:
    """Deepest nesting of ``[``/``{`` in TOML text, outside strings and comments.

    A scan of the characters (basic, literal and multi-line strings and comments
    skipped); table headers count as the brackets they are (``[[contacts]]`` is 2).

    Args:
        text: the document.
        stop_above: stop as soon as the depth exceeds this.

    Returns:
        ``(depth, line)``: the deepest nesting and the line (1-based) where it is reached.
    """
    depth = best = 0
    best_line = line = 1
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch == "\n":
            line += 1
        elif ch == "#":
            end = text.find("\n", i)
            i = n if end < 0 else end
            continue
        elif ch in "\"'":
            triple = text.startswith(ch * 3, i)
            quote = ch * 3 if triple else ch
            j = i + len(quote)
            while j < n:
                if ch == '"' and text[j] == "\\":
                    j += 2
                    continue
                if text.startswith(quote, j):
                    break
                if not triple and text[j] == "\n":
                    break
                j += 1
            line += text.count("\n", i, j)
            i = j + len(quote) if j < n and text.startswith(quote, j) else j
            continue
        elif ch in "[{":
            depth += 1
            if depth > best:
                best, best_line = depth, line
                if stop_above is not None and best > stop_above:
                    return best, best_line
        elif ch in "]}":
            depth = max(depth - 1, 0)
        i += 1
    return best, best_line


# --------------------------------------------------------------------------- C++ output


@contextlib.contextmanager
def captured_fd2() -> Iterator[list[str]]:
    """Capture what C++ code prints on file descriptor 2 (stderr) inside the block.

    Pinocchio's URDF parser (urdfdom) and mesh loaders print ``Error: ...`` lines
    straight to fd 2, bypassing Python. Inside the block fd 2 is a temporary file; on
    exit it is restored and the list yielded is filled with the captured lines (at most
    64 KiB read), so the caller can put the reason into its one-line message. Python's
    own ``sys.stderr`` writes made inside the block are captured too (flushed first).
    Without a usable fd 2 (closed) nothing is captured.

    Yields:
        A list, filled on exit with the captured non-empty lines.
    """
    lines: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):
        yield lines
        return
    try:
        with tempfile.TemporaryFile() as tmp:
            os.dup2(tmp.fileno(), 2)
            try:
                yield lines
            finally:
                try:
                    sys.stderr.flush()
                except (OSError, ValueError):
                    pass
                os.dup2(saved, 2)
                tmp.seek(0)
                text = tmp.read(1 << 16).decode("utf-8", errors="replace")
                lines.extend(s for s in (x.strip() for x in text.splitlines()) if s)
    finally:
        os.close(saved)


def cpp_reason(text: str | list[str]) -> str:
    """The reason in a C++ error report, without its source location.

    Drops urdfdom's ``at line 607 in /project/urdfdom/...`` lines, coal/hpp-fcl's
    ``From file: ...``, ``in function: ...`` and ``at line: ...`` lines, and the
    ``Error:`` / ``message:`` prefixes; keeps the rest, joined with ``; ``.

    Args:
        text: the report (a string or its lines).

    Returns:
        One line ('' when nothing is left).
    """
    lines = text.splitlines() if isinstance(text, str) else list(text)
    out: list[str] = []
    for raw in lines:
        s = raw.strip()
        low = s.lower()
        if not s or low.startswith(("from file:", "in function:", "at line:")):
            continue
        if low.startswith("at line ") and " in " in low:
            continue
        for prefix in ("error:", "message:", "warning:"):
            if low.startswith(prefix):
                s = s[len(prefix) :].strip()
                break
        if s and s not in out:
            out.append(s)
    return "; ".join(out)


def check_urdf_file(
    path: str | os.PathLike[str], limit: int = MAX_URDF_BYTES, field: str = "hand"
) -> ET.Element:
    """Read and check a URDF file (see :func:`check_urdf_text`).

    Args:
        path: the URDF file.
        limit: largest accepted size [bytes] (default :data:`MAX_URDF_BYTES`).
        field: the field named in messages.

    Returns:
        The parsed ``<robot>`` element.

    Raises:
        ModelLoadError: the file is missing, unreadable, too large, declares a DOCTYPE
            or an entity, is not well-formed XML, or is not a valid kinematic tree.
    """
    return check_urdf_text(read_capped(path, limit, field), path, field)


def check_urdf_text(
    text: str | bytes, path: str | os.PathLike[str] | None = None, field: str = "hand"
) -> ET.Element:
    """Check URDF text before any other parser reads it.

    Args:
        text: the document (bytes are decoded by expat from their XML declaration).
        path: where it came from, for messages.
        field: the field named in messages.

    Returns:
        The parsed ``<robot>`` element.

    Raises:
        ModelLoadError: the text is larger than :data:`MAX_URDF_BYTES`, declares a
            DOCTYPE or an entity, is not well-formed XML, its root is not ``<robot>``, or
            its links and joints do not form a valid tree with finite numbers.
    """
    where = f"URDF '{path}'" if path is not None else "URDF text"
    size = len(text.encode("utf-8")) if isinstance(text, str) else len(text)
    if size > MAX_URDF_BYTES:
        raise ModelLoadError(
            f"{field}: {where} is {size} bytes; the limit is {MAX_URDF_BYTES} bytes "
            f"({_human(MAX_URDF_BYTES)})"
        )
    _refuse_declarations(text, where, field)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:  # pragma: no cover - expat already accepted the text
        raise ModelLoadError(f"{field}: {where} is not well-formed XML: {exc}") from exc
    if root.tag != "robot":
        raise ModelLoadError(f"{field}: {where}: expected a <robot> root element, got <{root.tag}>")
    _check_tree(root, where, field)
    return root


# --------------------------------------------------------------------------- XML level


def _refuse_declarations(text: str | bytes, where: str, field: str) -> None:
    """Parse with expat, refusing DOCTYPE and ENTITY declarations before they take effect."""
    parser = xml.parsers.expat.ParserCreate()

    def refuse(kind: str) -> None:
        raise ModelLoadError(
            f"{field}: {where} line {parser.CurrentLineNumber}: declares {kind}; URDF files "
            "need none and pingrasp refuses them (entity expansion, external entities)"
        )

    def external(*args: object) -> int:
        refuse("an external entity")
        return 0  # pragma: no cover - refuse raises

    parser.StartDoctypeDeclHandler = lambda *args: refuse("a <!DOCTYPE>")
    parser.EntityDeclHandler = lambda *args: refuse("an <!ENTITY>")
    parser.ExternalEntityRefHandler = external
    try:
        parser.Parse(text, True)
    except xml.parsers.expat.ExpatError as exc:
        message = xml.parsers.expat.ErrorString(exc.code)
        raise ModelLoadError(
            f"{field}: {where} is not well-formed XML: {message} (line {exc.lineno}, "
            f"column {exc.offset + 1})"
        ) from None


# --------------------------------------------------------------------------- URDF level


def _check_tree(root: ET.Element, where: str, field: str) -> None:
    def fail(message: str) -> ModelLoadError:
        return ModelLoadError(f"{field}: {where}: {message}")

    links: list[str] = []
    for k, link_el in enumerate(root.findall("link")):
        name = link_el.get("name")
        if not name:
            raise fail(f"<link> number {k + 1} has no name")
        if name in links:
            raise fail(f"link '{name}' is defined twice")
        links.append(name)
        _check_inertial(link_el, f"link '{name}'", fail)
        for tag in ("visual", "collision", "inertial"):
            for el in link_el.findall(tag):
                _check_origin(el, f"link '{name}' <{tag}>", fail)
    if not links:
        raise fail("no <link> elements")
    known = set(links)
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {name: [] for name in links}
    joints: set[str] = set()
    for k, joint in enumerate(root.findall("joint")):
        name = joint.get("name")
        if not name:
            raise fail(f"<joint> number {k + 1} has no name")
        if name in joints:
            raise fail(f"joint '{name}' is defined twice")
        joints.add(name)
        what = f"joint '{name}'"
        ends = []
        for tag in ("parent", "child"):
            end_el = joint.find(tag)
            link = end_el.get("link") if end_el is not None else None
            if not link:
                raise fail(f"{what} has no <{tag} link=...>")
            if link not in known:
                raise fail(f"{what}: {tag} link '{link}' is not defined")
            ends.append(link)
        parent, child = ends
        if child in parent_of:
            raise fail(f"link '{child}' has two parent joints")
        parent_of[child] = parent
        children[parent].append(child)
        _check_origin(joint, what, fail)
        _check_joint_numbers(joint, what, fail)
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        detail = ", ".join(roots[:5]) if roots else "every link has a parent (a cycle)"
        raise fail(f"expected one root link, got {len(roots)} ({detail})")
    reached = {roots[0]}
    stack = [roots[0]]
    while stack:
        for child in children[stack.pop()]:
            if child not in reached:
                reached.add(child)
                stack.append(child)
    if len(reached) != len(links):
        stray = sorted(known - reached)
        raise fail(f"links {stray[:5]} are not connected to the root '{roots[0]}' (a cycle)")


def _floats(
    el: ET.Element, attr: str, count: int, what: str, fail: _Fail, default: str | None = None
) -> list[float] | None:
    raw = el.get(attr, default)
    if raw is None:
        return None
    parts = raw.split()
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise fail(f'{what}: {attr}="{raw}": expected {count} finite number(s)')
    return values


def _check_origin(el: ET.Element, what: str, fail: _Fail) -> None:
    origin = el.find("origin")
    if origin is not None:
        _floats(origin, "xyz", 3, f"{what} <origin>", fail)
        _floats(origin, "rpy", 3, f"{what} <origin>", fail)


def _check_joint_numbers(joint: ET.Element, what: str, fail: _Fail) -> None:
    kind = joint.get("type")
    # urdfdom refuses these by printing to fd 2: refuse them first, in one line
    if kind is None or not kind.strip():
        raise fail(f"{what} has no type; expected one of {', '.join(_JOINT_TYPES)}")
    if kind not in _JOINT_TYPES:
        raise fail(f"{what}: unknown type '{kind}'; expected one of {', '.join(_JOINT_TYPES)}")
    if kind in ("revolute", "prismatic") and joint.find("limit") is None:
        raise fail(
            f"{what} is {kind} but has no <limit> (URDF requires lower, upper, effort and "
            "velocity; a joint without limits is 'continuous')"
        )
    axis = joint.find("axis")
    if axis is not None:
        xyz = _floats(axis, "xyz", 3, f"{what} <axis>", fail)
        if kind in _MOVING and xyz is not None and math.hypot(*xyz) < 1e-12:
            raise fail(f'{what} <axis>: expected a non-zero axis, got xyz="{axis.get("xyz")}"')
    limit = joint.find("limit")
    if limit is not None:
        for attr in ("effort", "velocity"):
            if limit.get(attr) is None:
                raise fail(f"{what} <limit>: missing {attr}= (URDF requires it)")
        bounds = []
        for attr in ("lower", "upper", "effort", "velocity"):
            got = _floats(limit, attr, 1, f"{what} <limit>", fail)
            bounds.append(None if got is None else got[0])
        lower, upper = bounds[0], bounds[1]
        if kind in ("revolute", "prismatic"):
            lo = 0.0 if lower is None else lower
            hi = 0.0 if upper is None else upper
            if lo > hi:
                raise fail(f"{what} <limit>: expected lower <= upper, got {lo:g} > {hi:g}")
    mimic = joint.find("mimic")
    if mimic is not None:
        _floats(mimic, "multiplier", 1, f"{what} <mimic>", fail)
        _floats(mimic, "offset", 1, f"{what} <mimic>", fail)


def _check_inertial(link: ET.Element, what: str, fail: _Fail) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    mass = inertial.find("mass")
    if mass is not None:
        value = _floats(mass, "value", 1, f"{what} <mass>", fail)
        if value is not None and value[0] < 0:
            raise fail(f"{what} <mass>: expected a mass >= 0 kg, got {value[0]:g}")
    inertia = inertial.find("inertia")
    if inertia is not None:
        for attr in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            _floats(inertia, attr, 1, f"{what} <inertia>", fail)


def _human(n: int) -> str:
    return f"{n / (1 << 20):g} MiB" if n >= 1 << 20 else f"{n / 1024:g} KiB"
