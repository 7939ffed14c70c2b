"""The docs match the code: every reference in docstrings and docs resolves.

Three kinds of references are checked in the package's source (docstrings and comments),
the README, ``docs/*.md``, ``benchmarks/``, ``examples/`` and the tests:

- dotted names ``pingrasp.<module>.<name>`` (a module, or an attribute of one) must
  import;
- repository paths (``docs/model.md``, ``examples/paper_task.toml``,
  ``pingrasp/model/hand.py``...) must exist;
- Markdown links ``[text](target)`` to local files must exist (relative to the file).

And the README lists every failure mode a result can report.
"""

from __future__ import annotations

import importlib
import re
import typing
from pathlib import Path

import pytest

from pingrasp.stability.result import Mode

ROOT = Path(__file__).resolve().parents[1]
TOP_DIRS = ("docs", "examples", "benchmarks", "tests", "pingrasp", "urdf")

FILES = sorted(
    [
        *(ROOT / "pingrasp").rglob("*.py"),
        *(ROOT / "docs").glob("*.md"),
        ROOT / "README.md",
        *(ROOT / "benchmarks").glob("*.*"),
        *(p for p in (ROOT / "examples").glob("*.*") if p.suffix != ".stl"),  # binary meshes
        *(ROOT / "tests").glob("*.py"),
    ]
)

DOTTED = re.compile(r"(?<![\w/.])pingrasp(?:\.[A-Za-z_]\w*)+")
PATH = re.compile(r"(?<![\w/.$-])((?:" + "|".join(TOP_DIRS) + r")/[\w./-]*\w)")
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")


def _resolves(name: str) -> bool:
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def _lines(path: Path) -> list[tuple[int, str]]:
    return list(enumerate(path.read_text(encoding="utf-8").splitlines(), start=1))


def test_the_files_are_read() -> None:
    names = {p.relative_to(ROOT).as_posix() for p in FILES}
    assert {"README.md", "docs/model.md", "docs/architecture.md"} <= names
    assert len(FILES) > 80


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_references_resolve(path: Path) -> None:
    bad = []
    for number, line in _lines(path):
        for m in DOTTED.finditer(line):
            name = m.group(0)
            if not _resolves(name):
                bad.append(f"line {number}: {name} does not import")
        for m in PATH.finditer(line):
            target = m.group(1).rstrip(".")
            if any(c in target for c in "*<>{}") or target.endswith("/"):
                continue
            if not (ROOT / target).exists():
                bad.append(f"line {number}: no file {target}")
        if path.suffix == ".md":
            for m in LINK.finditer(line):
                target = m.group(1)
                if "://" in target or target.startswith("mailto:"):
                    continue
                if not (path.parent / target).exists():
                    bad.append(f"line {number}: link to missing {target}")
    assert bad == [], f"{path.relative_to(ROOT)}: " + "; ".join(bad)


def test_the_readme_names_every_failure_mode() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    problem = text.split("## The problem", 1)[1].split("\n## ", 1)[0]
    missing = [m for m in typing.get_args(Mode) if f"`{m}`" not in problem]
    assert missing == []


def test_the_architecture_map_names_existing_modules_for_every_model_section() -> None:
    arch = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    model = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    sections = re.findall(r"^#+ (.+)$", model, flags=re.M)[1:]  # below the title
    assert len(sections) >= 6
    modules = re.findall(r"`(pingrasp/[\w/]+\.py)`", arch)
    assert modules and all((ROOT / m).is_file() for m in modules)
    # every module of the package appears in the map
    package = {p.relative_to(ROOT).as_posix() for p in (ROOT / "pingrasp").rglob("*.py")}
    listed = (
        set(modules)
        | {f"pingrasp/viz/meshcat/{m}" for m in re.findall(r"`(\w+\.py)`", arch)}
        | {f"pingrasp/paper/{m}" for m in re.findall(r"`(\w+\.py)`", arch)}
    )
    missing = sorted(p for p in package if not p.endswith("__init__.py") and p not in listed)
    assert missing == [], f"docs/architecture.md does not place {missing}"
