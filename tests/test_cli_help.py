"""Every option of the three command lines has a help text, and every default that is not 'none' is stated in it."""
import argparse

import pytest

from compare.cli import build_parser as compare_parser
from reference.cli import build_parser as reference_parser
from yade_scenes.__main__ import parser as yade_parser

UNSTATED = (None, False, [], argparse.SUPPRESS)  # defaults that need no mention: none, off, empty


def gaps(name: str, parser: argparse.ArgumentParser) -> list[str]:
    """'command option: what is missing' for every option of ``parser`` and its subcommands."""
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, subparser in action.choices.items():
                out += gaps(f"{name} {sub}", subparser)
            continue
        if isinstance(action, argparse._HelpAction):
            continue
        label = f"{name} {'/'.join(action.option_strings) or action.dest}"
        if not action.help:
            out.append(f"{label}: no help")
        elif action.default not in UNSTATED and "default" not in action.help:
            out.append(f"{label}: default {action.default!r} not stated")
    return out


@pytest.mark.parametrize("name, build", [("compare", compare_parser), ("reference", reference_parser),
                                         ("yade_scenes", yade_parser)])
def test_every_option_has_help_and_its_default(name, build):
    assert gaps(name, build()) == []


def test_the_check_finds_a_missing_help_and_an_unstated_default():
    planted = argparse.ArgumentParser()
    planted.add_argument("--steps", type=int, default=100, help="driven steps")
    planted.add_argument("--quiet", action="store_true")
    assert gaps("x", planted) == ["x --steps: default 100 not stated", "x --quiet: no help"]
