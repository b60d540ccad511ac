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

import concurrent.futures
import dataclasses
import hashlib
import json
import logging
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as cs

from exostab.atomic_io import write_text_atomic
from exostab.errors import ExostabError
from exostab.gait.collocation.derivatives import (
    PointDerivatives,
    derive_point_derivatives,
    rest_derivatives,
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


# --------------------------------------------------------------------------- compiled

COMPILE_FLAGS: tuple[str, ...] = ("-O1",)
"""C compiler flags of the compiled point derivatives. -O1: the Hessian of one point (12.6 MB
of generated C for the default model) compiles in ~2 min on one core and then runs 9.5× faster
than CasADi's SX virtual machine (0.30 vs 2.86 ms per point); -O0 compiles in ~20 s for 3.5×."""

COMPILED_FORMAT = "compiled-point-derivatives-1"


def c_compiler() -> str | None:
    """The C compiler: ``$CC`` if set, else ``cc``, when it is on the PATH; None otherwise."""
    return shutil.which(os.environ.get("CC", "cc"))


def _compile(source: Path, library: Path, compiler: str, flags: Sequence[str]) -> None:
    """``source`` → shared ``library`` (written to a temporary name in its folder, then renamed)."""
    temporary = library.with_name(f".{library.name}.{os.getpid()}.tmp")
    try:
        subprocess.run(
            [compiler, "-shared", "-fPIC", *flags, str(source), "-o", str(temporary)],
            check=True,
            capture_output=True,
            text=True,
        )
        os.replace(temporary, library)
    except subprocess.CalledProcessError as error:
        raise ExostabError(
            f"derivatives: compiling {source.name} failed: {error.stderr.strip()[:300]}"
        ) from None
    finally:
        if temporary.exists():
            temporary.unlink()


def compiled_derivatives(
    problem: GaitProblem,
    hessian: bool = True,
    *,
    flags: Sequence[str] = COMPILE_FLAGS,
) -> tuple[dict[str, cs.Function], DerivativeRecord]:
    """nlpsol's ``jac_g`` (and ``hess_lag``) for ``problem`` with each point function's
    Jacobian and Hessian generated as C by CasADi and compiled once into shared libraries,
    cached on disk under the problem's key (and the flags); the scatter around them is rebuilt
    each time (~1 s). Without a C compiler (:func:`c_compiler`), the structured SX derivatives
    of :func:`structured_derivatives` (same numbers, slower) with a warning."""
    compiler = c_compiler()
    if compiler is None:
        logger.warning("no C compiler (set CC or install cc): using the uncompiled structured derivatives")
        functions, record = structured_derivatives(problem, hessian)
        return functions, dataclasses.replace(record, origin=f"{record.origin} (no C compiler)")
    start = time.perf_counter()
    key = problem_key(problem)
    suffix = hashlib.sha256(" ".join([COMPILED_FORMAT, *flags]).encode()).hexdigest()[:8]
    entry = cache_root() / "gait-derivatives" / f"{key}-c{suffix}"
    manifest_path = entry / "manifest.json"
    kinds = ("jacobian", "hessian") if hessian else ("jacobian",)
    origin = "compiled, cached"
    manifest = _read_manifest(manifest_path, len(problem.point_blocks), kinds)
    rest_files = {"jacobian": entry / "rest_jacobian.casadi", "hessian": entry / "rest_hessian.casadi"}
    if manifest is None:
        origin = "compiled now"
        entry.mkdir(parents=True, exist_ok=True)
        jobs, names = [], []
        # The C sources go to a private temporary folder (removed after the compiles), so two
        # processes compiling the same entry never share or delete each other's sources.
        with tempfile.TemporaryDirectory(dir=entry, prefix=".sources-") as sources:
            for index, block in enumerate(problem.point_blocks):
                derived = dict(
                    zip(("jacobian", "hessian"), derive_point_derivatives(block.function), strict=True)
                )
                for kind in kinds:
                    stem = f"point{index}_{kind}"
                    generator = cs.CodeGenerator(f"{stem}.c")
                    generator.add(derived[kind])
                    source = Path(generator.generate(sources + os.sep))
                    jobs.append((source, entry / f"{stem}.so"))
                    names.append(
                        {"block": index, "kind": kind, "name": derived[kind].name(), "file": f"{stem}.so"}
                    )
            # One compile per core: the Hessian is the long one.
            workers = max(1, min(len(jobs), os.cpu_count() or 1))
            with concurrent.futures.ThreadPoolExecutor(workers) as pool:
                futures = [
                    pool.submit(_compile, source, library, compiler, flags) for source, library in jobs
                ]
                for future in futures:
                    future.result()
        manifest = {"format": COMPILED_FORMAT, "flags": list(flags), "functions": names}
        write_text_atomic(manifest_path, json.dumps(manifest, indent=1))
    loaded: dict[tuple[int, str], cs.Function] = {
        (item["block"], item["kind"]): cs.external(item["name"], str(entry / item["file"]))
        for item in manifest["functions"]
    }
    points = [
        PointDerivatives(loaded[(index, "jacobian")], loaded.get((index, "hessian")), "compiled")
        for index in range(len(problem.point_blocks))
    ]
    # The rest of the NLP (cost, impact and swing-target rows): small SX functions, saved
    # beside the libraries (deriving them takes ~4 s, loading them ~0.1 s).
    if all(rest_files[kind].is_file() for kind in kinds):
        rest = (
            cs.Function.load(str(rest_files["jacobian"])),
            cs.Function.load(str(rest_files["hessian"])) if hessian else None,
        )
    else:
        rest = rest_derivatives(problem, hessian)
        _save({f"rest_{kind}": function for kind, function in zip(kinds, rest, strict=False)}, entry)
    functions = structured_nlp_functions(problem, points, hessian=hessian, rest=rest)
    seconds = time.perf_counter() - start
    logger.info("gait derivatives %s in %.1f s (%s)", origin, seconds, entry)
    return functions, DerivativeRecord(origin, key, str(entry), seconds)


def _read_manifest(path: Path, blocks: int, kinds: Sequence[str]) -> dict | None:
    """The entry's manifest if it lists a library of every (block, kind) that exists; else None."""
    try:
        manifest = json.loads(path.read_text())
        present = {
            (item["block"], item["kind"])
            for item in manifest["functions"]
            if (path.parent / item["file"]).is_file()
        }
    except (OSError, ValueError, KeyError, TypeError):
        return None
    wanted = {(block, kind) for block in range(blocks) for kind in kinds}
    return manifest if manifest.get("format") == COMPILED_FORMAT and wanted <= present else None


__all__ = [
    "CACHE_ENV",
    "COMPILE_FLAGS",
    "FORMAT",
    "DerivativeRecord",
    "c_compiler",
    "cache_root",
    "compiled_derivatives",
    "problem_key",
    "structured_derivatives",
]
