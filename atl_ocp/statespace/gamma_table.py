"""The two-parameter family of limiting equilibria gamma_c(delta, tau), tabulated.

An opening loop of finite thickness crosses limiting curves of changing
thickness (``tau = tau0/(1 - x)`` grows as it peels), so classifying it needs
``gamma_c`` on the whole ``(delta, tau)`` plane. :func:`build_table` traces
it once for one criterion, mesh and tolerance by warm-started sweeps of
:func:`~atl_ocp.solving.loop.solve.solve_loop` (one sweep in delta per thickness row),
and :func:`load_table` keeps it in a JSON file in the user's cache directory,
rebuilt whenever the mesh, tolerance, criterion, grid or package version
stored in the file differ from the ones asked for.

Interpolation: on each row a cubic spline of ``log gamma_c`` in delta (of
``gamma_c`` itself on a row where it is not positive throughout; its
first node is delta = 0, the row's limit :func:`gamma_c_zero_overlap`
extrapolated from solves at small overlaps); across rows Lagrange cubic
interpolation of those values in tau. The error bound is measured, not assumed: the table is
compared with direct solves at points midway between rows and between
delta nodes, and :attr:`GammaTable.error_bound` is twice the largest
discrepancy found. Beyond the last delta a row could solve (the family ends,
or the mesh stops resolving it) the table returns ``nan``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Callable

from atl_ocp.io import atomic_write_text
from atl_ocp.ocp.collocation import Mesh
from atl_ocp.solving.loop.solve import DEFAULT_MESH, Tolerance
from atl_ocp.statespace.gamma_build import ZERO_LIMIT_DELTAS, build_table, gamma_c_zero_overlap, solve_near
from atl_ocp.statespace.gamma_data import FORMAT_VERSION, GammaTable, TableSpec, _check_criterion, _metadata

__all__ = [
    "TableSpec",
    "GammaTable",
    "build_table",
    "load_table",
    "default_cache_dir",
    "gamma_c_zero_overlap",
    "solve_near",
    "CACHE_ENV",
    "FORMAT_VERSION",
    "ZERO_LIMIT_DELTAS",
]

#: Environment variable that overrides the cache directory.
CACHE_ENV = "ATL_OCP_CACHE"


def default_cache_dir() -> Path:
    """``$ATL_OCP_CACHE``, else ``$XDG_CACHE_HOME/atl_ocp``, else ``~/.cache/atl_ocp``.

    Returns
    -------
    Path
        The cache directory (not created).
    """
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "atl_ocp"



def cache_file(criterion: str, cache_dir: str | os.PathLike | None = None) -> Path:
    """Path of the cache file of ``criterion`` (one file per criterion).

    Parameters
    ----------
    criterion : {"paper", "energy"}
        Adhesion criterion.
    cache_dir : str or path-like, optional
        Cache directory; :func:`default_cache_dir` if omitted.

    Returns
    -------
    Path
        ``<cache_dir>/gamma_c_<criterion>.json``.

    Raises
    ------
    ValueError
        If ``criterion`` is unknown or ``cache_dir`` exists and is not a directory.
    """
    base = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    if base.exists() and not base.is_dir():
        raise ValueError(f"the gamma_c cache directory {base} exists and is not a directory")
    return base / f"gamma_c_{_check_criterion(criterion)}.json"


def load_table(
    criterion: str = "paper",
    *,
    mesh: Mesh | None = None,
    tolerance: Tolerance | None = None,
    spec: TableSpec | None = None,
    cache_dir: str | os.PathLike | None = None,
    rebuild: bool = False,
    progress: Callable[[str], None] | None = None,
    announce: bool = True,
) -> GammaTable:
    """The table for ``criterion``: read from the cache if it matches, else built and cached.

    The cache file (``gamma_c_<criterion>.json`` in ``cache_dir``, else
    ``$ATL_OCP_CACHE``, else ``$XDG_CACHE_HOME/atl_ocp``, else
    ``~/.cache/atl_ocp``) stores the mesh, tolerance, criterion, grid and
    package version; the table is rebuilt when any of them differs from the
    request, when the file is unreadable, or when ``rebuild`` is true. The
    file is written atomically.

    Parameters
    ----------
    criterion : {"paper", "energy"}
        Adhesion criterion.
    mesh, tolerance : optional
        Of every solve (defaults :data:`~atl_ocp.solving.loop.solve.DEFAULT_MESH` and
        :class:`~atl_ocp.solving.loop.solve.Tolerance` ``()``).
    spec : TableSpec, optional
        Grid; the default covers tau in [0, 0.2].
    cache_dir : str or path-like, optional
        Cache directory (see above).
    rebuild : bool, optional
        Build the table even if the cache matches.
    progress : callable, optional
        Called with a short message after each row of a build, and if the
        table cannot be cached.
    announce : bool, optional
        Before a build, say in one line on stderr what is built, why and
        where it is cached (default True). Reading a cached table says
        nothing.

    Returns
    -------
    GammaTable
        Its :attr:`~GammaTable.source` is the cache file, or ``"built"``.

    Raises
    ------
    ValueError
        If ``criterion`` is unknown or ``cache_dir`` is not a directory.
    SolveError
        If a build is needed and a row cannot be solved.
    """
    from atl_ocp import __version__

    criterion = _check_criterion(criterion)
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    spec = spec or TableSpec()
    path = cache_file(criterion, cache_dir)
    want = _metadata(criterion, mesh, tol, spec, __version__)
    why = "a rebuild was asked for" if rebuild else "it is not cached yet"
    if not rebuild and path.is_file():
        try:
            table = GammaTable.from_json(path.read_text(), source=str(path))
            if table.metadata() == want:
                return table
            why = "the cached one was made for another mesh, tolerance, grid or version"
        except (OSError, ValueError, KeyError, TypeError):
            why = "the cached one is unreadable"  # rebuild
    if announce:
        print(f"atl_ocp: building the gamma_c table of the {criterion} criterion ({len(spec.taus())} rows of "
              f"solves, seconds to a minute) because {why}; caching it in {path}", file=sys.stderr, flush=True)
    table = build_table(criterion, mesh=mesh, tolerance=tol, spec=spec, progress=progress)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, table.to_json())
    except (OSError, ValueError) as exc:  # a read-only cache still gives a correct (uncached) table; say so
        if progress is not None:
            progress(f"could not cache the gamma_c table in {path}: {getattr(exc, 'strerror', None) or exc}")
    return table

