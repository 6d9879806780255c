"""atl_ocp: mechanics of adhesive tape loops by multi-phase direct collocation.

Implements Suryanarayanan, Croll & Singh, "Adhesive tape loops",
arXiv:2512.15203. The package is laid out by layer:

=================  ===========================================================
``physics``        pure functions of the model (no grid): the loop, the racquet
``ocp``            the free-boundary problem layer: mesh, phases, NLP, reduced
                   Newton system, certificate, continuation
``problems``       declarations on that layer (the loop, the racquet, ...)
``solving``        solving one loop and tracing curves of limiting equilibria
``analysis``       what is computed from a solution: energy minimiser, energy
                   release, stability, self-contact, cross-check
``statespace``     opening paths, gamma_c tables, adhesion energy, experiments
``images``         reading photographs and rendering synthetic ones
``plotting``       figures (matplotlib; the core never imports it)
``cli``            the ``atl`` command line
=================  ===========================================================

The names below are imported on first use, so ``import atl_ocp`` is cheap.
"""

from __future__ import annotations

import os as _os
import sys as _sys

if _sys.argv and (_os.path.basename(_sys.argv[0]) == "atl"
                  or (_sys.argv[0] == "-m" and "atl_ocp.cli" in getattr(_sys, "orig_argv", ()))):
    # The ``atl`` command (the test of atl_ocp.cli.interrupt.running_as_command): from the package's first
    # statement on, a Ctrl-C exits 130 with one line and no traceback (the command's own handler replaces
    # this one); only the interpreter's start-up and the console script's first lines come before.
    import signal as _signal

    def _interrupted(signum, frame):  # pragma: no cover - timing dependent
        _os.write(2, b"atl: interrupted\n")
        _os._exit(130)

    try:
        _signal.signal(_signal.SIGINT, _interrupted)
    except ValueError:  # not the main thread
        pass

import importlib  # noqa: E402
from typing import Any  # noqa: E402

from atl_ocp import _compat  # noqa: E402

__version__ = "0.2.0"

#: Public name -> module that defines it (imported on first access).
_LAZY: dict[str, str] = {
    "Mesh": "atl_ocp.ocp.collocation",
    "LoopSolution": "atl_ocp.solving.loop.solve",
    "RegionFields": "atl_ocp.solving.loop.solve",
    "SolveError": "atl_ocp.solving.loop.solve",
    "Tolerance": "atl_ocp.solving.loop.solve",
    "check_inputs": "atl_ocp.solving.loop.solve",
    "max_overlap": "atl_ocp.solving.loop.solve",
    "solve_loop": "atl_ocp.solving.loop.solve",
    "ContinuationError": "atl_ocp.solving.loop.continuation",
    "LimitCurve": "atl_ocp.solving.loop.continuation",
    "trace_limit_curve": "atl_ocp.solving.loop.continuation",
    "trace_limit_curves": "atl_ocp.solving.loop.continuation",
    "RacquetSolution": "atl_ocp.solving.racquet",
    "solve_racquet": "atl_ocp.solving.racquet",
    "racquet_factor_curve": "atl_ocp.solving.racquet",
    "read_experiments": "atl_ocp.statespace.experiments",
    "EnergySolution": "atl_ocp.analysis.energy",
    "minimise_energy": "atl_ocp.analysis.energy",
    "gamma_energy": "atl_ocp.analysis.energy_release",
    "CrossCheck": "atl_ocp.analysis.crosscheck",
    "cross_check": "atl_ocp.analysis.crosscheck",
}

__all__ = [*_LAZY, "__version__"]

_compat.install()


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'atl_ocp' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
