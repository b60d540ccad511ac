"""Disk cache of the gait NLP's structured derivative functions (:mod:`.derivatives`).

Deriving the per-point Jacobian and Hessian symbolically and assembling the NLP's ``jac_g`` and
``hess_lag`` takes ~15–30 s on 2 shared cores; loading them back takes ~1–2 s. They are saved
with CasADi's own serialization (``Function.save``: no C compiler needed, the functions run in
CasADi's SX virtual machine) under a key that is the SHA-256 of the serialized NLP itself
(``(x, p) → (f, g)``: model, constraints, transcription, everything that shapes the problem),
the CasADi version and :data:`FORMAT`. A different problem has a different key, so a stale
entry is never used; entries are written to a temporary name and renamed, so concurrent runs
never read half a file.

Where: ``$EXOSTAB_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/exostab``, else
``~/.cache/exostab``; entries go to its ``gait-derivatives/<key>/``. Delete the directory to
clear the cache.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as cs

from exostab.gait.collocation.derivatives import (
    PointDerivatives,
    derive_point_derivatives,
    structured_nlp_functions,
)
from exostab.gait.collocation.problem import GaitProblem

logger = logging.getLogger(__name__)

FORMAT = "structured-derivatives-1"
"""Version of what an entry holds; bump it when :mod:`.derivatives` changes what it builds."""

CACHE_ENV = "EXOSTAB_CACHE_DIR"


def cache_root() -> Path:
    """The exostab cache directory (``$EXOSTAB_CACHE_DIR``, ``$XDG_CACHE_HOME/exostab`` or
    ``~/.cache/exostab``)."""
    override = os.environ.get(CACHE_ENV)
    if override:
        return Path(override)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "exostab"


def problem_key(problem: GaitProblem) -> str:
    """SHA-256 of the serialized NLP function, the CasADi version and :data:`FORMAT`."""
    nlp = problem.nlp
    function = cs.Function("gait_nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])
    digest = hashlib.sha256()
    digest.update(FORMAT.encode())
    digest.update(cs.__version__.encode())
    digest.update(function.serialize().encode())
    return digest.hexdigest()[:32]


@dataclass(frozen=True)
class DerivativeRecord:
    """Where a problem's derivative functions came from.

    origin: 'cached' (loaded from the disk cache), 'derived' (built now and saved) or
    'derived, not saved' (the cache directory was not writable); key: the problem's
    :func:`problem_key`; path: the cache entry; seconds: time spent getting them [s].
    """

    origin: str
    key: str
    path: str
    seconds: float


def _names(hessian: bool) -> tuple[str, ...]:
    return ("jac_g", "hess_lag") if hessian else ("jac_g",)


def _save(functions: dict[str, cs.Function], entry: Path) -> None:
    entry.mkdir(parents=True, exist_ok=True)
    for name, function in functions.items():
        handle, temporary = tempfile.mkstemp(dir=entry, prefix=f".{name}.", suffix=".tmp")
        os.close(handle)
        try:
            function.save(temporary)
            os.replace(temporary, entry / f"{name}.casadi")
        finally:
            if os.path.exists(temporary):
                os.unlink(temporary)


def structured_derivatives(
    problem: GaitProblem, hessian: bool = True, use_cache: bool = True
) -> tuple[dict[str, cs.Function], DerivativeRecord]:
    """nlpsol's ``jac_g`` (and ``hess_lag``) for ``problem``: from the disk cache if there,
    else derived (:mod:`.derivatives`) and saved; ``use_cache=False`` always derives and
    saves nothing."""
    start = time.perf_counter()
    key = problem_key(problem) if use_cache else ""
    logger.debug("gait derivative cache key %s in %.2f s", key, time.perf_counter() - start)
    entry = cache_root() / "gait-derivatives" / key if use_cache else Path()
    names = _names(hessian)
    if use_cache and all((entry / f"{name}.casadi").is_file() for name in names):
        try:
            functions = {name: cs.Function.load(str(entry / f"{name}.casadi")) for name in names}
        except RuntimeError as error:  # a damaged entry: rebuild it
            logger.warning("gait derivative cache entry %s unreadable (%s): rebuilding", entry, error)
        else:
            seconds = time.perf_counter() - start
            logger.info("gait derivatives loaded from %s in %.1f s", entry, seconds)
            return functions, DerivativeRecord("cached", key, str(entry), seconds)
    points = [
        PointDerivatives(*derive_point_derivatives(block.function), "derived")
        for block in problem.point_blocks
    ]
    functions = structured_nlp_functions(problem, points, hessian=hessian)
    origin = "derived"
    if use_cache:
        try:
            _save(functions, entry)
        except OSError as error:
            logger.warning("gait derivative cache %s not writable (%s): not saved", entry, error)
            origin = "derived, not saved"
    seconds = time.perf_counter() - start
    logger.info("gait derivatives %s in %.1f s (%s)", origin, seconds, entry if use_cache else "no cache")
    return functions, DerivativeRecord(origin, key, str(entry) if use_cache else "", seconds)


__all__ = ["CACHE_ENV", "FORMAT", "DerivativeRecord", "cache_root", "problem_key", "structured_derivatives"]
