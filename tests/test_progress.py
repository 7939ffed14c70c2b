"""Progress reports: plain periodic lines when stderr is not a terminal."""

from __future__ import annotations

import io

import pytest

from pingrasp.design import progress as prog


def test_plain_lines_when_not_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    err = io.StringIO()  # not a terminal
    monkeypatch.setattr(prog.sys, "stderr", err)
    bar = prog.progress(10, "sweep", True)
    assert isinstance(bar, prog.PlainProgress)
    bar.interval = 0.0  # a line at every update
    bar.update(3)
    bar.set_postfix(best="0.5")
    bar.update(7)
    bar.close()
    bar.close()  # once
    lines = err.getvalue().splitlines()
    assert lines[0].startswith("sweep: 3/10 (30%), ")
    assert lines[1].startswith("sweep: 10/10 (100%), ") and lines[1].endswith("best=0.5")
    assert len(lines) == 3 and "\r" not in err.getvalue()


def test_plain_lines_are_periodic() -> None:
    out = io.StringIO()
    bar = prog.PlainProgress(1000, "x", stream=out, interval=3600.0)
    for _ in range(1000):
        bar.update()
    bar.close()
    assert out.getvalue().count("\n") == 1  # only the final line within the interval


def test_disabled_is_none() -> None:
    assert prog.progress(5, "x", False) is None
