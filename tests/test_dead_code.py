"""No dead code in the package: vulture finds nothing at 80 % confidence.

At 80 % and above vulture reports unused imports, variables, arguments and unreachable
code (a name below 80 % is a public function or attribute that only users call). Three
names are part of an interface whose signature is fixed by the caller, not by us:
``warnings.showwarning(message, category, ...)``, ``Executor.shutdown(...,
cancel_futures=...)`` and meshcat's ``lower(object_data)``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import vulture

import pingrasp

INTERFACE_ARGUMENTS = ["category", "cancel_futures", "object_data"]
MIN_CONFIDENCE = 80


@pytest.mark.slow
def test_vulture_finds_no_dead_code() -> None:
    finder = vulture.Vulture(ignore_names=INTERFACE_ARGUMENTS)
    finder.scavenge([str(Path(pingrasp.__file__).parent)])
    unused = [item.get_report() for item in finder.get_unused_code(min_confidence=MIN_CONFIDENCE)]
    assert unused == []


def test_vulture_sees_dead_code(tmp_path: Path) -> None:
    (tmp_path / "m.py").write_text("import os\n\n\ndef f(x):\n    return 1\n    print(x)\n")
    finder = vulture.Vulture()
    finder.scavenge([str(tmp_path)])
    found = finder.get_unused_code(min_confidence=MIN_CONFIDENCE)
    assert {item.typ for item in found} >= {"import", "unreachable_code"}
