"""The README's minimal example and its printed output stay true."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def test_minimal_example_prints_what_the_readme_shows() -> None:
    text = README.read_text(encoding="utf-8")
    code = _blocks(text, "python")[0]
    expected = _blocks(text, "text")[0]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})  # the README's own code, not user input
    assert out.getvalue() == expected


def test_readme_opens_with_the_two_commands_and_ci_runs_the_test_one() -> None:
    text = README.read_text(encoding="utf-8")
    first = _blocks(text, "bash")[0].strip().splitlines()
    assert len(first) == 2
    assert "pingrasp paper" in first[0]
    ci = (README.parent / ".ci" / "run").read_text(encoding="utf-8")
    assert first[1] in ci.splitlines()
