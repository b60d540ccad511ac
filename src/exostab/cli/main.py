"""The ``exostab`` command line: argument parsing, file loading and printing only.

Every command that reports results takes ``--json`` and then prints one JSON object as its last
line of output.

Each command group is a module whose ``register(commands)`` adds it to the parser:
:mod:`~exostab.cli.model`, :mod:`~exostab.cli.gait`, :mod:`~exostab.cli.walk` (walk, compare),
:mod:`~exostab.cli.replay`, :mod:`~exostab.cli.experiment` (experiment, reproduce),
:mod:`~exostab.cli.campaign`, :mod:`~exostab.cli.figure` and :mod:`~exostab.cli.kernels`
(compile-kernels); the helpers they share are in :mod:`~exostab.cli.common`. This module keeps
the parser and the entry point :func:`main`.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from exostab import __version__
from exostab.cli import campaign, experiment, figure, gait, kernels, model, replay, walk
from exostab.cli.walk import PROFILE_CHOICES
from exostab.errors import ExostabError

__all__ = ["PROFILE_CHOICES", "build_parser", "main"]  # PROFILE_CHOICES: tests import it from here


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``exostab`` command."""
    parser = argparse.ArgumentParser(
        prog="exostab",
        description="Stabilization of exoskeletons through active ankle compensation (ATALANTE): model, HZD "
        "gaits, ankle controller and the paper's experiments in MuJoCo.",
    )
    parser.add_argument("--version", action="version", version=f"exostab {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    commands = parser.add_subparsers(dest="command", required=True)

    for group in (model, gait, walk, replay, experiment, campaign, figure, kernels):
        group.register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``exostab`` command; returns the exit code."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s"
    )
    try:
        return args.handler(args)
    except ExostabError as error:
        print(f"exostab: error: {one_line(str(error))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        sys.stderr.close()
        return 0


MAX_MESSAGE = 400
"""Longest error message printed [characters] (a message quoting a huge value is cut)."""


def one_line(message: str) -> str:
    """``message`` on one line (line breaks from quoted user text escaped), at most
    :data:`MAX_MESSAGE` characters."""
    text = message.replace("\r", "\\r").replace("\n", "\\n")
    return text if len(text) <= MAX_MESSAGE else text[: MAX_MESSAGE - 3] + "..."


if __name__ == "__main__":
    sys.exit(main())
