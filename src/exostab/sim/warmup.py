"""Compile the walk's numba kernels ahead of the first walk (``exostab compile-kernels``).

A process's first walk compiles the controller kernel, the sensor read, the sole wrenches and
the fall checks (≈ 15 s on a 2-core machine, most of it the controller kernel) and caches the
machine code on disk (:mod:`exostab.jit`); a later process loads it in under a second. Every
process that starts on an empty cache compiles on its own, side by side with the others: warm
the cache once first, in a container image, on each cluster node before a campaign, or before
parallel test workers start (``tests/conftest.py`` does that), and the compile is paid once.

:func:`warm_kernels` walks a few control ticks of the default gait with ankle compensation, with
the readable controller and then the compiled one: the kernels get the argument types of a real
walk, so the cached code is the code a walk then loads. Two small kernels outside a walk, the
Gymnasium action's and the campaign COP monitor's, are not warmed: they compile on their first
call.
"""

from __future__ import annotations

import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

# Not `from exostab.jit import ...`: that line marks a module with compiled code, whose edits
# would then recompile every kernel (exostab.jit.kernel_sources).
from exostab import jit

_log = logging.getLogger(__name__)

WARMUP_TIME = 0.005
"""Simulated seconds walked per profile [s]: a few control ticks, enough to call every kernel."""


@dataclass(frozen=True)
class KernelWarmup:
    """What :func:`warm_kernels` did: ``seconds`` of wall time; per compiled function
    (``module.name``) that now has machine code, whether it was ``loaded`` from the disk cache
    or ``compiled`` (and written to it); ``numba`` False when numba is not installed (nothing to
    compile: the kernels run as plain Python)."""

    seconds: float
    compiled: tuple[str, ...]
    loaded: tuple[str, ...]
    numba: bool = True

    def summary(self) -> dict:
        """The result as a JSON-ready dict."""
        return {
            "seconds": self.seconds,
            "numba": self.numba,
            "compiled": list(self.compiled),
            "loaded": list(self.loaded),
        }


def _dispatchers() -> dict[str, object]:
    """Every compiled function, by ``module.name``, of the exostab modules with compiled code
    that are imported. Only those: importing the others would need their optional extras
    (``exostab.envs`` needs gymnasium), and they compiled nothing."""
    from numba.core.dispatcher import Dispatcher

    sources = set(jit.kernel_sources())
    found: dict[str, object] = {}
    for name, module in list(sys.modules.items()):
        path = getattr(module, "__file__", None)
        if not name.startswith("exostab.") or path is None or Path(path).resolve() not in sources:
            continue
        for attribute, value in vars(module).items():
            if isinstance(value, Dispatcher) and value.py_func.__module__ == name:
                found[f"{name}.{attribute}"] = value
    return found


def warm_kernels(hips: str = "off") -> KernelWarmup:
    """Walk :data:`WARMUP_TIME` of the default gait on the ``hardware`` profile with the readable
    controller, then on the ``ideal`` and ``hardware`` profiles with the compiled one (seed 0,
    ankle compensation on), so that every kernel a walk calls is compiled and cached (or loaded
    from the cache when it is already there).

    ``hips`` (the ``--hips`` components, 'off' by default): also walk the compiled controller
    with them on ``hardware``. A controller with the phase lock or the foot placement runs
    another specialisation of the controller kernel (its scratch arrays are arguments, ``None``
    when those are off, so that the default kernel compiles without their code), which costs
    another ≈ 16–24 s on an empty cache: warm it where walks with those components will run.
    Raises :class:`~exostab.errors.ConfigError` for an unknown component."""
    from exostab.control.controller import ControllerConfig
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import default_gait_path
    from exostab.model.description import load_description
    from exostab.sim.reality_gap import load_reality_gap, sample_gap
    from exostab.sim.walker import WalkSettings, simulate_walk

    config = ControllerConfig.from_components("on")
    with_hips = ControllerConfig.from_components("on", hips)  # refuses a bad name before any work
    start = time.perf_counter()
    description = load_description("atalante_loaded")
    gait = load_gait(default_gait_path(), description.joint_names)
    hardware = sample_gap(load_reality_gap("hardware"), 0)
    # The readable controller first: its walk compiles the sensor read, the sole wrenches and
    # the fall checks in ≈ 3 s, so that processes walking meanwhile find those cached before
    # the controller kernel's ≈ 14 s compile is done.
    reference = WalkSettings(steps=1, max_time=WARMUP_TIME, compiled=False)
    simulate_walk(description, gait, config, hardware, reference)
    settings = WalkSettings(steps=1, max_time=WARMUP_TIME, compiled=True)
    for realisation in (sample_gap(load_reality_gap("ideal"), 0), hardware):
        simulate_walk(description, gait, config, realisation, settings)
    if with_hips != config:
        simulate_walk(description, gait, with_hips, hardware, settings)
    seconds = time.perf_counter() - start
    if not jit.HAVE_NUMBA:  # pragma: no cover - only where numba is missing
        return KernelWarmup(seconds, (), (), numba=False)
    compiled, loaded = [], []
    for name, dispatcher in sorted(_dispatchers().items()):
        stats = dispatcher.stats
        if stats.cache_misses:
            compiled.append(name)
        elif stats.cache_hits:
            loaded.append(name)
    _log.info("kernels: %d compiled, %d loaded from the cache in %.1f s", len(compiled), len(loaded), seconds)
    return KernelWarmup(seconds, tuple(compiled), tuple(loaded))
