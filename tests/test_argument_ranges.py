"""Numeric arguments out of range are bad input in all three command lines (reference/arguments.py).

The parsers are walked as argparse builds them (every subcommand, every option): each option that takes a
number must use one of the checked types, and Hypothesis feeds each one values that no count, length, rate or
seed of these commands can take — NaN, infinities, negatives, overflowing and non-numeric text — plus zero where
the option counts something that must exist (threads, steps, seeds, workers, frames per second, ...) and sizes
beyond the stated bounds. Every one must end in exit 2 with one ``error:`` line naming the option, before any
work starts (``parse_args`` only: nothing runs).
"""
from __future__ import annotations

import argparse
import contextlib
import io
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from compare import cli as compare_cli
from reference import arguments
from reference import cli as reference_cli
from yade_scenes import __main__ as yade_cli

PARSERS = {"reference": reference_cli.build_parser, "yade_scenes": yade_cli.parser, "compare": compare_cli.build_parser}
NUMERIC_NAMES = ("integer", "number", "seed_number")
# Options whose value counts something that must exist: zero is refused too.
AT_LEAST_ONE = {"--threads", "--steps", "--seeds", "--max-seeds", "--minutes", "--workers", "--batch-size", "--fps",
                "--every", "--dpi", "--jobs", "--repeat", "--scale"}
# ... except where 0 is a value: "the sweep's own length" (--steps of a sweep), seed 0 (--seeds as a seed list)
ZERO_VALID = {("yade_scenes", "batch-table", "--steps"), ("compare", "sweep", "--steps"),
              ("yade_scenes", "batch-table", "--seeds"), ("compare", "sweep", "--seeds")}
TOO_LARGE = {"--dpi": "20000", "--threads": "100000", "--jobs": "100000"}
SENSIBLE = {"--dpi": "100"}  # options whose default (None: chosen at run time) has no literal and 2 is out of range


def options(parser: argparse.ArgumentParser, path=()):
    """(subcommand path, action) for every optional argument of ``parser`` and its subcommands."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from options(sub, path + (name,))
        elif action.option_strings and action.nargs != 0:
            yield path, action


def numeric(action) -> bool:
    """Whether the option takes a number (by its type, or by the plain int/float of an unchecked option)."""
    return action.type in (int, float) or getattr(action.type, "__name__", "") in NUMERIC_NAMES


NUMERIC = [(cli, path, action) for cli, build in PARSERS.items() for path, action in options(build())
           if numeric(action)]
IDS = [f"{cli} {' '.join(path)} {action.option_strings[-1]}" for cli, path, action in NUMERIC]


def test_the_walk_finds_the_numeric_options():
    found = {(cli, path[-1], action.option_strings[-1]) for cli, path, action in NUMERIC}
    assert {("yade_scenes", "run", "--threads"), ("compare", "movie", "--fps"), ("compare", "movie", "--dpi"),
            ("compare", "runs", "--transient"), ("compare", "xval", "--max-seeds"),
            ("compare", "xval", "--minutes"), ("reference", "pack", "--seed")} <= found


@pytest.mark.parametrize("cli, path, action", NUMERIC, ids=IDS)
def test_every_numeric_option_has_a_checked_type(cli, path, action):
    """A plain ``type=int`` or ``float`` accepts -1, 0, NaN and inf alike."""
    assert action.type not in (int, float)


def parse_error(cli: str, argv: list[str]) -> str | None:
    """The one stderr line of ``parse_args(argv)`` when it exits 2, else None (it parsed)."""
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            PARSERS[cli]().parse_args(argv)
    except SystemExit as stop:
        assert stop.code == 2, stop.code
        lines = stderr.getvalue().strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:"), stderr.getvalue()
        return lines[0]
    return None


NEVER_VALID = st.one_of(st.sampled_from(["nan", "NaN", "inf", "-inf", "1e400", "-1", "-100", "abc", "", "1.5x"]),
                        st.integers(max_value=-1).map(str))


def invalid_values(cli: str, path: tuple, action) -> st.SearchStrategy:
    """Values the option must refuse."""
    name = action.option_strings[-1]
    values = NEVER_VALID
    if name in AT_LEAST_ONE and (cli, path[-1], name) not in ZERO_VALID:
        values = st.one_of(values, st.just("0"))
    if name in TOO_LARGE:
        values = st.one_of(values, st.just(TOO_LARGE[name]))
    return values


@pytest.mark.parametrize("cli, path, action", NUMERIC, ids=IDS)
@settings(max_examples=25, deadline=None, derandomize=True)
@given(data=st.data())
def test_out_of_range_values_are_one_line_exit_2(cli, path, action, data):
    value = data.draw(invalid_values(cli, path, action))
    option = action.option_strings[-1]
    line = parse_error(cli, [*path, f"{option}={value}"])
    assert line is not None, f"{cli} {' '.join(path)} {option}={value!r} was accepted"
    assert option in line


@pytest.mark.parametrize("cli, path, action", NUMERIC, ids=IDS)
def test_a_sensible_value_still_parses(cli, path, action):
    """The checked types refuse the bad values only: each option's own default (or 2, or its SENSIBLE value)
    converts."""
    text = str(action.default) if action.default not in (None, 0) else SENSIBLE.get(action.option_strings[-1], "2")
    assert action.type(text) is not None


def test_the_types_state_their_range():
    with pytest.raises(argparse.ArgumentTypeError, match=r"in 1\.\.4"):
        arguments.integer(1, 4)("5")
    with pytest.raises(argparse.ArgumentTypeError, match="finite"):
        arguments.number(0, above_minimum=True)("nan")
    with pytest.raises(argparse.ArgumentTypeError, match="> 0"):
        arguments.number(0, above_minimum=True)("0")
    assert arguments.number(0)("0") == 0.0 and arguments.integer(0)("7") == 7
    with pytest.raises(argparse.ArgumentTypeError, match="working directory"):
        arguments.output_path("  ")
    assert arguments.output_path("a/b") == Path("a/b")
