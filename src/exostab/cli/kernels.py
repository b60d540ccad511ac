"""``exostab compile-kernels``: compile the walk's numba kernels into the on-disk cache.

Run it once where many processes would otherwise start on an empty cache and each compile
(≈ 15 s): in a container image, on each cluster node before a campaign, before parallel test
workers (:mod:`exostab.sim.warmup`); ``--hips`` for walks with the phase lock or the foot
placement, whose controller kernel is a specialisation of its own.
:func:`register` adds the command to the ``exostab`` parser (:mod:`exostab.cli.main`).
"""

from __future__ import annotations

import argparse

from exostab.cli.common import HIP_CHOICES, add_json, emit_json


def _cmd_compile_kernels(args: argparse.Namespace) -> int:
    from exostab.sim.warmup import warm_kernels

    result = warm_kernels(args.hips)
    if not result.numba:
        print("compile-kernels: numba is not installed; the kernels run as plain Python")
    else:
        print(
            f"compile-kernels: {len(result.compiled)} functions compiled and cached, "
            f"{len(result.loaded)} loaded from the cache, in {result.seconds:.1f} s"
        )
    if args.json:
        emit_json(result.summary())
    return 0


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``compile-kernels`` to the subparsers object ``commands`` of the main parser."""
    parser = commands.add_parser(
        "compile-kernels",
        help="compile the walk's numba kernels into the disk cache (once, before many cold processes)",
    )
    parser.add_argument(
        "--hips",
        default="off",
        help="also compile the controller with these components beyond the ankles (on, or a comma list "
        f"of {HIP_CHOICES}); with phase_lock or foot_placement that is another ≈ 16–24 s",
    )
    add_json(parser)
    parser.set_defaults(handler=_cmd_compile_kernels)
