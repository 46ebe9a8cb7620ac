"""Progress of a long loop on stderr, the one helper of both engines' command lines.

On a terminal: a tqdm bar (when tqdm is installed). Otherwise — a log file, a pipe, a terminal without tqdm —
one plain line each time another tenth of the total is done, with the percentage, the rate and the estimated
time left, and never a carriage return, so that a log of an unattended run reads line by line. Standard
library only (tqdm optional), so that YADE's Python can import it.
"""
from __future__ import annotations

import sys
import time

REPORT_FRACTION = 0.1  # plain lines: one per tenth of the total


class Progress:
    """``update(done)`` with the count done so far (extra arguments are ignored, so ``update`` can be passed as
    an engine's ``progress(done, total)`` callback); ``close()`` at the end. ``unit``: what is counted."""

    def __init__(self, total: int, label: str, enabled: bool = True, unit: str = "step", stream=None):
        self.total, self.label, self.enabled, self.unit = max(int(total), 1), label, enabled, unit
        self.stream = sys.stderr if stream is None else stream
        self.started, self.reported = time.perf_counter(), 0
        self.bar = self.terminal_bar() if enabled and self.stream.isatty() else None

    def terminal_bar(self):
        """A tqdm bar on the stream, or None without tqdm (plain lines then)."""
        try:
            from tqdm import tqdm
        except ImportError:
            return None
        return tqdm(total=self.total, desc=self.label, unit=self.unit, unit_scale=True, file=self.stream,
                    mininterval=0.5, dynamic_ncols=True)

    def update(self, done: int, *_) -> None:
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(done - self.bar.n)
            return
        tenth = int(done / self.total / REPORT_FRACTION + 1e-9)
        if tenth > self.reported:
            self.reported = tenth
            print(self.line(done, time.perf_counter() - self.started), file=self.stream, flush=True)

    def line(self, done: int, elapsed: float) -> str:
        """'LABEL: 40% (400/1000 steps), 250 steps/s, ETA 2.4 s' after ``elapsed`` seconds."""
        rate = done / elapsed if elapsed > 0 else float("inf")
        left = (self.total - done) / rate if done else float("nan")
        return (f"{self.label}: {100.0 * done / self.total:.0f}% ({done}/{self.total} {self.unit}s), "
                f"{rate:.0f} {self.unit}s/s, ETA {format_seconds(left)}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def settling_reporter(label: str, every: int = 10000, stream=None):
    """progress(steps, ke) for settling: one plain line every ``every`` settling steps (kinetic energy per disc,
    erg), never a carriage return."""
    def report(steps: int, ke: float) -> None:
        if steps % every == 0:
            print(f"{label}: {steps} steps, KE/disc {ke:.2e} erg", file=stream or sys.stderr, flush=True)
    return report


def format_seconds(seconds: float) -> str:
    """'42 s', '3.5 min', '2.1 h' ('?' when not known)."""
    if seconds != seconds or seconds == float("inf"):
        return "?"
    if seconds < 100:
        return f"{seconds:.1f} s" if seconds < 10 else f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min" if seconds < 6000 else f"{seconds / 3600:.1f} h"
