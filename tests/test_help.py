"""Every command's --help, as a new user first meets it: in a real process, exit 0, each default shown
once."""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys

import pytest

from hmarl.cli import build_parser
from hmarl.paths import ROOT


def _commands() -> list[tuple[str, ...]]:
    """Every command path of the parser: (), ("train",), ("domain",), ("domain", "stats"), ..."""
    found: list[tuple[str, ...]] = []

    def walk(parser: argparse.ArgumentParser, path: tuple[str, ...]) -> None:
        found.append(path)
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, (*path, name))

    walk(build_parser(), ())
    return found


def _parser(path: tuple[str, ...]) -> argparse.ArgumentParser:
    parser = build_parser()
    for name in path:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[name]
    return parser


def _defaults(path: tuple[str, ...]) -> list[str]:
    """The defaults that the help of `path` must show: every option's that takes a value and has one that is
    not None, False or empty (a flag's True or False says nothing: `--no-oracle (default: True)` read as its
    opposite)."""
    parser = _parser(path)
    shown = []
    for action in parser._actions:
        quiet = isinstance(action, argparse._HelpAction | argparse._VersionAction) or action.nargs == 0
        if action.option_strings and not quiet and action.default not in (None, False, [], argparse.SUPPRESS):
            shown.append(str(action.default))
    return shown


def _flags(path: tuple[str, ...]) -> set[str]:
    """The options of `path` that take no value, each as `flat.split(" -")` begins it ("-no-oracle")."""
    parser = _parser(path)
    return {o[1:] for a in parser._actions if a.nargs == 0 for o in a.option_strings if o.startswith("--")}


@pytest.mark.parametrize("path", _commands(), ids=lambda p: " ".join(p) or "hmarl")
def test_help_of_every_command_works_and_shows_each_default(path: tuple[str, ...]) -> None:
    helped = subprocess.run(
        [sys.executable, "-m", "hmarl", *path, "--help"], capture_output=True, text=True, timeout=60
    )
    assert helped.returncode == 0, helped.stderr
    text = helped.stdout
    assert text.startswith("usage: hmarl"), text
    assert "%%" not in text and "Traceback" not in helped.stderr
    flat = " ".join(text.split())
    for default in _defaults(path):
        assert f"(default: {default})" in flat, (default, text)
    for line in flat.split(" -"):
        assert line.count("(default:") <= 1, line
        if line.split(" ")[0] in _flags(path):  # --no-oracle's "(default: True)" would read as its opposite
            assert "(default:" not in line, line


def test_the_top_level_help_names_every_command() -> None:
    text = subprocess.run(
        [sys.executable, "-m", "hmarl", "--help"], capture_output=True, text=True, timeout=60, check=True
    ).stdout
    for command in ("domain", "simulate", "train", "evaluate", "play", "compare", "reproduce", "study"):
        assert command in text
    assert "+27 % / +8 %" in " ".join(text.split())


def test_every_commands_help_ends_with_examples_that_parse() -> None:
    """Each command's help closes with examples; each is a command line its parser takes as written, naming
    files that exist (but for the runs an example makes itself)."""
    for path in _commands():
        parser = build_parser()
        for name in path:
            parser = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[
                name
            ]
        leaves = not any(isinstance(a, argparse._SubParsersAction) for a in parser._actions)
        if not path or not leaves:
            continue
        text = parser.format_help()
        assert "Examples:\n" in text, path
        examples = [line.strip() for line in text.split("Examples:\n")[1].splitlines() if line.strip()]
        assert examples, path
        for example in examples:
            words = shlex.split(example)
            assert words[: 1 + len(path)] == ["hmarl", *path], example
            build_parser().parse_args(words[1:])  # a usage mistake would exit
            for word in words:
                if word.startswith("configs/"):
                    assert (ROOT / word).is_file(), example
