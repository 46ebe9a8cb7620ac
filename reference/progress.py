"""Progress reporting on stderr for long runs: a tqdm bar when available and stderr is a terminal,
otherwise a plain line every ~10 % (so logs of unattended runs still show progress)."""
from __future__ import annotations

import sys
import time


class Progress:
    """Call ``update(done)`` with the number of steps done; ``close()`` at the end."""

    def __init__(self, total: int, label: str, enabled: bool = True):
        self.total, self.label, self.enabled = total, label, enabled
        self.bar, self.next_report, self.started = None, 0.1, time.perf_counter()
        if enabled and sys.stderr.isatty():
            try:
                from tqdm import tqdm
                self.bar = tqdm(total=total, desc=label, unit="step", unit_scale=True, file=sys.stderr,
                                mininterval=0.5)
            except ImportError:
                pass

    def update(self, done: int, *_) -> None:
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(done - self.bar.n)
        elif done >= self.next_report * self.total:
            rate = done / max(time.perf_counter() - self.started, 1e-9)
            print(f"{self.label}: {done}/{self.total} steps ({rate:.0f} steps/s)", file=sys.stderr, flush=True)
            self.next_report += 0.1

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
