"""Helpers shared by the command modules of the ``exostab`` command line."""

from __future__ import annotations

import argparse
import json
from typing import Any


def add_json(parser: argparse.ArgumentParser) -> None:
    """The ``--json`` flag: print one JSON object as the last line of output."""
    parser.add_argument("--json", action="store_true", help="print a JSON object as the last line")


def emit_json(payload: dict[str, Any]) -> None:
    """Print ``payload`` as one JSON line (keys sorted)."""
    print(json.dumps(payload, sort_keys=True))


def progress_bar(total: float, unit: str, description: str, initial: float = 0):
    """A tqdm bar on stderr (rate and ETA; hidden when stderr is not a terminal)."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit=unit,
        desc=description,
        leave=False,
        dynamic_ncols=True,
        disable=None,
    )
