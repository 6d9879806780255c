"""``atl classify``: where an imposed loop ends up (equilibrium, overhang or unravel)."""

from __future__ import annotations

import argparse
import json
import sys

from typing import TYPE_CHECKING

from .common import add_mesh_arguments, bounded_float, finite_float, mesh_from_args

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.statespace.paths import Outcome

#: Keys that ``atl classify --json`` always prints first.
JSON_KEYS = ("kind", "delta", "gamma", "tau", "overhang", "criterion")


def add_table_arguments(p: argparse.ArgumentParser) -> None:
    """Add --criterion and --cache-dir (shared by classify, gc and paths).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--criterion", choices=("paper", "energy"), default="paper",
                   help="adhesion criterion (default paper)")
    p.add_argument("--cache-dir", metavar="DIR", default=None,
                   help="directory of the cached gamma_c table (default $ATL_OCP_CACHE or ~/.cache/atl_ocp)")


def progress_to_stderr(msg: str) -> None:
    """Progress of a table build, on stderr, one line per message.

    Parameters
    ----------
    msg : str
        The message of :func:`~atl_ocp.statespace.gamma_table.load_table`.
    """
    print(f"  building gamma_c table: {msg}", file=sys.stderr, flush=True)


class TableProgress:
    """Progress of a gamma_c table build: a bar over its rows when stderr is a terminal, else lines.

    Pass an instance as ``progress=`` to
    :func:`~atl_ocp.statespace.gamma_table.load_table` (or the functions that
    call it); it is called with one message per row of the default
    :class:`~atl_ocp.statespace.gamma_table.TableSpec`.
    """

    def __init__(self) -> None:
        self._bar = None

    def __call__(self, msg: str) -> None:
        """Advance the bar by one row (or print ``msg`` when stderr is no terminal).

        Parameters
        ----------
        msg : str
            The message of :func:`~atl_ocp.statespace.gamma_table.load_table`.
        """
        if not sys.stderr.isatty() or not msg.startswith("tau="):
            if self._bar is not None:
                self._bar.write(f"  {msg}", file=sys.stderr)
            else:
                progress_to_stderr(msg)
            return
        if self._bar is None:
            from tqdm import tqdm

            from atl_ocp.statespace.gamma_table import TableSpec

            self._bar = tqdm(total=len(TableSpec().taus()), file=sys.stderr, unit="row", desc="gamma_c table")
        self._bar.set_postfix_str(msg.split(":")[0], refresh=False)
        self._bar.update(1)
        if self._bar.n >= self._bar.total:
            self._bar.close()
            self._bar = None


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl classify`` (outcome of an imposed state) to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser("classify", help="outcome of an imposed state",
                       description="Where an imposed loop (delta0, gamma0, tau0) ends up: it holds (equilibrium), "
                                   "peels and settles with an overhang, or unravels.")
    p.add_argument("--delta0", type=bounded_float(1e-6, 0.5), required=True, help="imposed overlap Delta0/L0 in [1e-6, (1-tau0)/2)")
    p.add_argument("--gamma0", type=bounded_float(0.0, 1e6, lo_open=True), required=True,
                   help="imposed adhesion strength G_c L0^2/D in (0, 1e6]")
    p.add_argument("--tau0", type=finite_float, default=0.0, help="thickness t/L0 in [0, 0.2] (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_table_arguments(p)
    add_mesh_arguments(p)
    p.set_defaults(func=run)


def format_outcome(o: Outcome) -> str:
    """Readable summary of an :class:`~atl_ocp.statespace.paths.Outcome`.

    Parameters
    ----------
    o : Outcome
        The classified imposed state.

    Returns
    -------
    str
        Several lines: the imposed state, gamma_c there, the outcome and,
        for an overhang, the final state.
    """
    lines = [
        f"imposed state  delta0 = {o.delta0:.6g}   gamma0 = {o.gamma0:.6g}   tau0 = {o.tau0:.6g}   "
        f"(criterion {o.criterion})",
        f"  gamma_c(delta0, tau0) = {o.gamma_c_initial:.10g}",
        f"  outcome       : {o.kind}",
    ]
    if o.kind == "overhang":
        lines += [
            # 8 digits: the crossing is refined to ~1e-9 (the curve's own accuracy over the path's
            # slope relative to it), so more would print digits that a re-run may not reproduce
            f"  final state   : delta = {o.delta:.8g}   gamma = {o.gamma:.8g}   tau = {o.tau:.6g}",
            f"  overhang x    : {o.overhang:.8g} L0",
            f"  gamma_c there : {o.gamma_c:.8g} (direct solve; path - curve = {o.gamma - o.gamma_c:.1e})",
        ]
    elif o.kind == "unravel":
        lines.append("  the opening path reaches delta = 0 below the limiting curve")
    lines.append(f"  direct solves : {o.direct_solves}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run ``atl classify``: print where the imposed state (delta0, gamma0, tau0) ends up, as text or JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status (0).

    Raises
    ------
    ValueError
        If an input is out of range.
    SolveError
        If a solve fails.
    """
    from atl_ocp.statespace.paths import classify

    from atl_ocp.statespace.admissibility import admissibility_warning

    o = classify(args.delta0, args.gamma0, args.tau0, args.criterion, mesh=mesh_from_args(args),
                 cache_dir=args.cache_dir, progress=TableProgress())
    warning = ""
    if o.kind != "unravel" and o.delta is not None:
        x = o.overhang or 0.0
        warning = admissibility_warning(o.delta, o.tau, overhang=x / (1.0 - x) if x > 0 else 0.0,
                                        mesh=mesh_from_args(args, auto=True))
    if args.json:
        out = o.to_json()
        out["warning"] = warning
        print(json.dumps(out))
    else:
        print(format_outcome(o))
        if warning:
            print(f"  WARNING       : the final state is not an admissible loop: {warning}")
    return 0
