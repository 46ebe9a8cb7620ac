"""Argument types of the three command lines (``reference``, ``yade_scenes``, ``compare``): each turns one
command-line text into a checked value or raises ``argparse.ArgumentTypeError``, which argparse reports in one
line with exit status 2 — so an out-of-range value never reaches a run. Standard library only, so that YADE's
Python imports it too.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

MAX_WORKERS = 1024  # threads, jobs or workers: far above any machine's cores, a bound against typos


def output_path(text: str) -> Path:
    """An output path (``--out``, ``--report-dir``, ...): an empty or blank text is refused, since it would
    mean the working directory."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path would mean the working directory; name the output")
    return Path(text)


def seed_number(text: str) -> int:
    """A packing seed: an integer >= 0 (numpy's generators take no negative seed)."""
    return integer(0)(text)


def integer(minimum: int, maximum: int | None = None):
    """The type of an integer argument in [minimum, maximum] (no upper bound when ``maximum`` is None)."""
    span = f">= {minimum}" if maximum is None else f"in {minimum}..{maximum}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer {span}, not {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f"expected an integer {span}, not {value}")
        return value

    parse.__name__ = "integer"
    return parse


def number(minimum: float, maximum: float = math.inf, above_minimum: bool = False):
    """The type of a finite real argument in [minimum, maximum] (``above_minimum``: minimum excluded)."""
    span = f"{'>' if above_minimum else '>='} {minimum:g}" + (f" and <= {maximum:g}" if maximum < math.inf else "")

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number {span}, not {text!r}") from None
        low = value <= minimum if above_minimum else value < minimum
        if not math.isfinite(value) or low or value > maximum:
            raise argparse.ArgumentTypeError(f"expected a finite number {span}, not {text}")
        return value

    parse.__name__ = "number"
    return parse
