"""Progress reports: a tqdm bar on a terminal, plain periodic lines otherwise.

A bar redraws itself with carriage returns, which fills a redirected log (``> log 2>&1``)
with hundreds of partial lines. :func:`progress` returns a tqdm bar when stderr is a
terminal and tqdm is installed, else a :class:`PlainProgress` that writes one line
``desc: k/total (p%), t s elapsed`` at most every :data:`PLAIN_INTERVAL` seconds and one
when it closes.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

#: Seconds between two plain progress lines.
PLAIN_INTERVAL = 30.0


class PlainProgress:
    """A progress report as plain lines (the part of tqdm's interface pingrasp uses).

    Args:
        total: number of items.
        desc: label.
        initial: items already done.
        stream: where to write (default: stderr).
        interval: seconds between lines.
    """

    def __init__(
        self,
        total: int,
        desc: str,
        initial: int = 0,
        stream: TextIO | None = None,
        interval: float = PLAIN_INTERVAL,
    ) -> None:
        self.total, self.desc, self.n = int(total), desc, int(initial)
        self.stream = stream or sys.stderr
        self.interval = float(interval)
        self._start = self._last = time.monotonic()
        self._postfix = ""
        self._closed = False

    def update(self, n: int = 1) -> None:
        """Count ``n`` more items; write a line if the interval has passed."""
        self.n += int(n)
        now = time.monotonic()
        if now - self._last >= self.interval:
            self._last = now
            self._write(now)

    def set_postfix(self, **values: Any) -> None:
        """Values shown at the end of the next line (``best=0.31``)."""
        self._postfix = ", ".join(f"{k}={v}" for k, v in values.items())

    def close(self) -> None:
        """Write the final line (once)."""
        if not self._closed:
            self._closed = True
            self._write(time.monotonic())

    def _write(self, now: float) -> None:
        pct = f" ({100.0 * self.n / self.total:.0f}%)" if self.total else ""
        extra = f", {self._postfix}" if self._postfix else ""
        self.stream.write(
            f"{self.desc}: {self.n}/{self.total}{pct}, {now - self._start:.0f} s elapsed{extra}\n"
        )
        self.stream.flush()


def progress(total: int, desc: str, enabled: bool, initial: int = 0, unit: str = "grasp") -> Any:
    """A progress reporter (tqdm on a terminal, :class:`PlainProgress` otherwise), or None.

    Args:
        total: number of items.
        desc: label.
        enabled: False returns None (no report).
        initial: items already done (a resumed sweep).
        unit: the item's name (tqdm only).
    """
    if not enabled:
        return None
    isatty = getattr(sys.stderr, "isatty", None)
    if callable(isatty) and isatty():
        try:
            from tqdm import tqdm
        except ImportError:  # progress bars are optional
            return PlainProgress(total, desc, initial)
        return tqdm(total=total, initial=initial, desc=desc, unit=unit, smoothing=0.1)
    return PlainProgress(total, desc, initial)
