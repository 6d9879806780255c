"""Figures (matplotlib). Nothing outside this package and the command line imports it.

``draw_loop`` and ``plot_loops`` (:mod:`atl_ocp.plotting.loops`) are imported
on first use, so that a figure module (e.g. :mod:`atl_ocp.plotting.state`)
imports only what it draws with.
"""

from __future__ import annotations

__all__ = ["draw_loop", "plot_loops"]


def __getattr__(name: str):
    if name in __all__:
        from atl_ocp.plotting import loops

        return getattr(loops, name)
    raise AttributeError(f"module 'atl_ocp.plotting' has no attribute {name!r}")
