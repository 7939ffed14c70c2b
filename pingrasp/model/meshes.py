"""Mesh files of a URDF: resolved, confined to the hand's folders, loaded before Pinocchio.

A URDF may come from anyone, and its ``<mesh filename="...">`` may point anywhere:
``package://../../elsewhere/x.obj``, ``file:///home/me/secret.stl``, ``/etc/x.obj``. Every
mesh URI is resolved here to a real path (:func:`os.path.realpath`, symbolic links
followed) and accepted only inside the **mesh roots**:

- the URDF's own folder (its whole tree),
- the folders ``package://`` URIs resolve in (``package_dirs``),
- the folders the user allowed: ``Hand.from_urdf(..., mesh_dirs=[...])``,
  ``pingrasp ... --mesh-dir DIR`` (repeatable), or :func:`allow_mesh_dirs` around any
  loading code.

A mesh outside them, missing, not a regular file, larger than :data:`MAX_MESH_BYTES`, or
that the mesh loader cannot read, is skipped with one warning (``hand: mesh ... skipped:
<reason>``; the reason is the loader's message without its C++ source location) and
the rest of the hand is loaded. The accepted meshes are rewritten to their real paths,
so Pinocchio reads exactly the files checked here, and the viewer
(:mod:`pingrasp.viz.meshcat`) checks them again with :func:`inside_roots` before drawing.
"""

from __future__ import annotations

import contextlib
import contextvars
import copy
import os
import stat
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

#: Largest mesh file read [bytes] (128 MiB; the heaviest public hand mesh seen is ~3 MiB).
MAX_MESH_BYTES = 128 << 20

_ALLOWED: contextvars.ContextVar[tuple[str, ...]] = contextvars.ContextVar(
    "pingrasp_mesh_dirs", default=()
)


@contextlib.contextmanager
def allow_mesh_dirs(dirs: Sequence[str | os.PathLike[str]]) -> Iterator[None]:
    """Allow meshes from these folders too, while the block runs (``--mesh-dir``)."""
    token = _ALLOWED.set(_ALLOWED.get() + tuple(str(d) for d in dirs))
    try:
        yield
    finally:
        _ALLOWED.reset(token)


def allowed_mesh_dirs() -> tuple[str, ...]:
    """The folders allowed by the enclosing :func:`allow_mesh_dirs` blocks."""
    return _ALLOWED.get()


def mesh_roots(
    urdf_path: str | os.PathLike[str] | None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    mesh_dirs: Sequence[str | os.PathLike[str]] = (),
) -> tuple[str, ...]:
    """The real paths of the folders meshes may come from (see the module docstring)."""
    dirs: list[str | os.PathLike[str]] = []
    if urdf_path is not None:
        dirs.append(Path(urdf_path).parent)
    dirs += list(package_dirs) + list(mesh_dirs) + list(allowed_mesh_dirs())
    out: list[str] = []
    for d in dirs:
        real = os.path.realpath(os.path.expanduser(os.fspath(d)))
        if real not in out:
            out.append(real)
    return tuple(out)


def inside_roots(path: str | os.PathLike[str], roots: Sequence[str]) -> bool:
    """Whether the real path of ``path`` lies in one of ``roots`` (real paths)."""
    real = os.path.realpath(os.fspath(path))
    return any(real == r or real.startswith(r.rstrip(os.sep) + os.sep) for r in roots)


def resolve_mesh_uri(uri: str, urdf_dir: Path, package_dirs: Sequence[str]) -> str:
    """The real path a mesh URI names (the file need not exist).

    ``package://REST`` is looked up in each package folder (the first where it exists;
    else the first folder); ``file://PATH`` and absolute paths are taken as they are;
    a relative path is relative to the URDF's folder (else to a package folder where it
    exists).

    Raises:
        ValueError: another URI scheme (``http://``...).
    """
    text = uri.strip()
    if text.startswith("package://"):
        rest = text[len("package://") :]
        candidates = [Path(d) / rest for d in package_dirs] or [urdf_dir / rest]
    elif text.startswith("file://"):
        rest = text[len("file://") :]
        candidates = [Path(rest) if os.path.isabs(rest) else urdf_dir / rest]
    elif "://" in text:
        raise ValueError(f"unsupported URI scheme '{text.split('://', 1)[0]}://'")
    elif os.path.isabs(text):
        candidates = [Path(text)]
    else:
        candidates = [urdf_dir / text] + [Path(d) / text for d in package_dirs]
    chosen = next((c for c in candidates if c.exists()), candidates[0])
    return os.path.realpath(os.path.expanduser(str(chosen)))


def loader_reason(exc: BaseException) -> str:
    """The reason in a mesh loader's error, without its C++ source location and hints.

    coal's messages read ``From file: .../assimp.cpp / in function: ... / at line: 91 /
    message: Could not load resource X / <assimp's reason> / Hint: ...``.
    """
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    kept = []
    for ln in lines:
        if ln.startswith(("From file:", "in function:", "at line:", "Hint:")):
            continue
        kept.append(ln.removeprefix("message:").strip())
    return "; ".join(k for k in kept if k) or type(exc).__name__


def _scale(text: str | None) -> np.ndarray:
    try:
        values = [float(x) for x in (text or "1 1 1").split()]
    except ValueError:
        return np.ones(3)
    if len(values) == 1:
        values *= 3
    return np.array(values, dtype=float) if len(values) == 3 else np.ones(3)


def _check_file(real: str, roots: Sequence[str]) -> str | None:
    """Why a resolved mesh path is refused, or None when it may be read."""
    if not inside_roots(real, roots):
        return (
            f"'{real}' is outside the hand's folders ({', '.join(roots) or 'none'}); "
            "allow its folder with --mesh-dir DIR (Python: mesh_dirs=[...])"
        )
    try:
        st = os.stat(real)
    except OSError:
        return f"file '{real}' not found"
    if not stat.S_ISREG(st.st_mode):
        return f"'{real}' is not a regular file"
    if st.st_size > MAX_MESH_BYTES:
        return f"'{real}' is larger than {MAX_MESH_BYTES >> 20} MiB"
    return None


def vet_urdf_meshes(
    xml_root: ET.Element,
    urdf_path: Path,
    package_dirs: Sequence[str],
    mesh_dirs: Sequence[str | os.PathLike[str]] = (),
    keep_links: set[str] | None = None,
    loader: object | None = None,
) -> str:
    """The URDF text with its meshes checked: refused ones removed, accepted ones absolute.

    Every ``<visual>``/``<collision>`` whose ``<mesh>`` is refused (outside the mesh roots,
    missing, not a regular file, too large, unreadable by ``loader``) is removed, with one
    warning per mesh URI; every accepted mesh's ``filename`` becomes its real path. With
    ``keep_links``, the other links' geometry is removed unread. ``loader`` (a
    ``coal.CachedMeshLoader``) pre-loads each accepted mesh, so a file it cannot read is a
    warning with its reason, and Pinocchio then reuses the loaded mesh from its cache.

    Returns:
        The URDF as text, for ``pin.buildGeomFromUrdfString``.
    """
    roots = mesh_roots(urdf_path, package_dirs, mesh_dirs)
    tree = copy.deepcopy(xml_root)
    verdicts: dict[tuple[str, str], str | None] = {}  # (uri, scale) -> refusal or None
    for link in tree.iter("link"):
        name = link.get("name", "")
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                if keep_links is not None and name not in keep_links:
                    link.remove(el)
                    continue
                mesh = el.find("geometry/mesh")
                if mesh is None:
                    continue
                uri = mesh.get("filename", "")
                key = (uri, mesh.get("scale") or "")
                if key not in verdicts:
                    verdicts[key] = _vet_one(uri, key[1], urdf_path, package_dirs, roots, loader)
                    if verdicts[key] is not None:
                        warnings.warn(
                            f"hand: mesh '{uri}' of link '{name}' skipped: {verdicts[key]}",
                            stacklevel=4,
                        )
                if verdicts[key] is None:
                    mesh.set("filename", resolve_mesh_uri(uri, urdf_path.parent, package_dirs))
                else:
                    link.remove(el)
    return ET.tostring(tree, encoding="unicode")


def _vet_one(
    uri: str,
    scale: str,
    urdf_path: Path,
    package_dirs: Sequence[str],
    roots: Sequence[str],
    loader: object | None,
) -> str | None:
    if not uri.strip():
        return "empty filename"
    try:
        real = resolve_mesh_uri(uri, urdf_path.parent, package_dirs)
    except ValueError as exc:
        return str(exc)
    why = _check_file(real, roots)
    if why is not None or loader is None:
        return why
    try:
        loader.load(real, _scale(scale))  # type: ignore[attr-defined]
    except Exception as exc:  # coal raises ValueError/RuntimeError with C++ context
        return f"cannot load '{real}': {loader_reason(exc)}"
    return None
