"""Command line: ``atl <command> ...``.

Each command lives in :mod:`atl_ocp.cli` as a module with
``register(subparsers)``; add a module name to :data:`COMMANDS` to add one.
Errors in the arguments or the inputs exit with status 2 and one line on
stderr; a solve that fails exits with status 1 and one line; no traceback.
"""

from __future__ import annotations

import sys

from atl_ocp import interrupts as _interrupts
from atl_ocp.cli import interrupt as _interrupt

if _interrupt.running_as_command():  # first, so that a Ctrl-C while importing exits 130 without a traceback
    _interrupt.install()

import argparse  # noqa: E402
import importlib  # noqa: E402
from typing import TYPE_CHECKING, Sequence  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from typing import NoReturn

__all__ = ["main", "build_parser", "COMMANDS", "UsageError", "limit_blas_threads", "mesh_hint"]

#: Command modules under atl_ocp.cli, in the order shown in --help.
COMMANDS: tuple[str, ...] = ("solve", "demo", "classify", "gc", "racquet", "paths", "check", "curve", "image",
                             "track", "render", "cache")


#: Default wall-time limit of one command (s).
TIME_LIMIT = 1800.0


def _time_limit(text: str) -> float:
    from atl_ocp.cli.common import bounded_float

    return bounded_float(1.0, 86400.0)(text)


def _time_limit_of(argv: list[str]) -> float:
    """The --time-limit asked for (before the subcommand), checked again by the parser."""
    for i, tok in enumerate(argv):
        if tok.startswith("--time-limit"):
            text = tok.partition("=")[2] if "=" in tok else (argv[i + 1] if i + 1 < len(argv) else "")
            try:
                v = float(text)
            except ValueError:
                return TIME_LIMIT
            return v if 1.0 <= v <= 86400.0 else TIME_LIMIT
        if not tok.startswith("-"):
            break
    return TIME_LIMIT


class UsageError(Exception):
    """Bad command-line usage (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, no usage block
        """Raise :class:`UsageError` with ``message`` instead of printing usage and exiting."""
        command = self.prog.removeprefix("atl").strip()
        raise UsageError(f"{command}: {message}" if command else message)


def build_parser() -> argparse.ArgumentParser:
    """The ``atl`` argument parser with every command registered.

    Returns
    -------
    argparse.ArgumentParser
        Its errors raise :class:`UsageError` instead of exiting.
    """
    from atl_ocp import __version__

    parser = _Parser(prog="atl", description="Mechanics of adhesive tape loops (atl_ocp).")
    parser.add_argument("--version", action="version", version=f"atl_ocp {__version__}")
    parser.add_argument("--time-limit", type=_time_limit, default=TIME_LIMIT, metavar="S",
                        help=f"stop any command after S seconds, 1 to 86400, with exit status 1 "
                             f"(default {TIME_LIMIT:g})")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"atl_ocp.cli.{name}").register(sub)
    return parser


def _is_solve_error(exc: BaseException) -> bool:
    """Whether ``exc`` is a :class:`~atl_ocp.ocp.errors.NotSolvedError` (the base of every solver error).

    Looked up in :data:`sys.modules` so that ``atl --help`` and argument errors
    never import the solver (and NumPy, SciPy, CasADi): a SolveError can only
    have been raised once its module was imported.
    """
    for name, cls in (("atl_ocp.ocp.errors", "NotSolvedError"),):
        module = sys.modules.get(name)
        if module is not None and isinstance(exc, getattr(module, cls)):
            return True
    return False


def limit_blas_threads() -> None:
    """Run OpenBLAS on one thread unless the user chose a number (must precede NumPy's import).

    The command line's dense linear algebra is small (the stability test's
    Hessians, a few hundred unknowns), where BLAS threads cost more than they
    give, and on a busy machine far more: the stability test of one loop took
    1.29 s with two OpenBLAS threads against 0.016 s with one, with the load
    average near 3.5 on 2 cores. ``OPENBLAS_NUM_THREADS`` or
    ``OMP_NUM_THREADS`` in the environment is left as it is.
    """
    import os

    if "OPENBLAS_NUM_THREADS" not in os.environ and "OMP_NUM_THREADS" not in os.environ:
        os.environ["OPENBLAS_NUM_THREADS"] = "1"


def _prestart_figure(argv: Sequence[str]) -> None:
    """``atl curve`` that will draw: start its figure worker before the parser is built (see
    :func:`atl_ocp.cli.figure_process.prestart`). Only the plain form is recognised; any other
    command, or a flag that draws no state-space figure or only prints, starts nothing."""
    if not argv or argv[0] != "curve":
        return
    if any(a in ("--no-plot", "-h", "--help") or a.startswith("--half-twists") for a in argv[1:]):
        return
    from atl_ocp.cli import figure_process

    figure_process.prestart("state")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``atl`` console script; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 1 if a solve fails, 2 for bad usage or inputs, 130 if
        interrupted (143 on SIGTERM, 129 on SIGHUP); the error is one line on stderr.
    """
    limit_blas_threads()
    args = None
    argv = _negative_numbers(sys.argv[1:] if argv is None else list(argv))
    limit = _time_limit_of(argv)
    from atl_ocp import io as _io

    try:
        with _interrupt.armed(limit), _io.claiming():
            try:
                _prestart_figure(argv)
                parser = build_parser()
                args = parser.parse_args(argv)
                return int(args.func(args) or 0)
            finally:  # however the command ends, its worker processes and temporary files end with it
                _interrupt.reap()
    except _interrupts.TimeLimitExceeded:
        print(f"atl: error: stopped after the time limit of {limit:g} s (--time-limit S before the command "
              f"raises it); no output file was written", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        signum = _interrupt.received()
        if _interrupt.running_as_command():  # the console script: leave with 128 + signal, not by the signal
            sys.stdout.flush()
            _interrupt.leave(signum)
        print(_interrupt.message(signum), file=sys.stderr)
        return _interrupt.STATUS.get(signum, 130)
    except UsageError as exc:
        print(f"atl: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"atl: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be read or written (missing, a directory, a name too long)
        if isinstance(exc, BrokenPipeError):
            return _broken_pipe()
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"atl: error: cannot use {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print("atl: error: out of memory (the inputs ask for more than this machine has)", file=sys.stderr)
        return 1
    except RuntimeError as exc:
        if not _is_solve_error(exc):
            raise
        print(f"atl: error: {exc}{mesh_hint(args, exc)}", file=sys.stderr)
        return 1


def mesh_hint(args: argparse.Namespace | None, exc: BaseException) -> str:
    """What mesh a failed solve tried and which ``--intervals`` to try next ('' when a mesh cannot help).

    Parameters
    ----------
    args : argparse.Namespace or None
        The parsed arguments (None if parsing had not finished).
    exc : BaseException
        The solver's error (its ``mesh``, when set, is the last mesh tried).

    Returns
    -------
    str
        ``"; tried ...; try --intervals M"``, ``"; tried ...; no finer mesh is accepted ..."`` or ``""``.
    """
    from atl_ocp.cli.common import DEFAULT_MESH_ARGS, MAX_INTERVALS

    if args is None or not hasattr(args, "intervals"):
        return ""
    if getattr(exc, "status", "") in ("beyond a fold", "on the principal branch", "other branch"):
        return ""  # the branch, not the mesh
    last = getattr(exc, "mesh", None)
    d_intervals, d_degree, _ = DEFAULT_MESH_ARGS
    degree = args.degree or (last.degree if last is not None else d_degree)
    fixed = getattr(exc, "fixed_mesh", None)  # a solver that keeps its own default mesh (the ribbon)
    if fixed is not None and args.intervals is None and args.degree is None and args.scheme is None:
        tried_n, tried = fixed.intervals, f"its default mesh {fixed.intervals} x {fixed.degree}"
    elif args.intervals is None and args.degree is None and args.scheme is None:
        tried_n = last.intervals if last is not None else d_intervals
        tried = f"the default mesh {d_intervals} x {d_degree}" + (
            f", refined up to {tried_n} x {degree}" if tried_n > d_intervals else "")
    else:
        tried_n = args.intervals or d_intervals
        tried = f"--intervals {tried_n}" + (f" --degree {args.degree}" if args.degree else "")
    if tried_n >= MAX_INTERVALS:
        return f"; tried {tried}; no finer mesh is accepted ({MAX_INTERVALS} intervals is the largest)"
    return f"; tried {tried}; a finer mesh may help: try --intervals {min(2 * tried_n, MAX_INTERVALS)}"


def _broken_pipe() -> int:
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 0


_NUMBER = __import__("re").compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", __import__("re").I)


def _negative_numbers(argv: list[str]) -> list[str]:
    """Join ``--flag -1e6`` into ``--flag=-1e6`` so that argparse reads a negative number as a value.

    argparse takes ``-1e6`` (unlike ``-1``) for an option; the flag then seems to lack its value.
    """
    out: list[str] = []
    for tok in argv:
        if out and _NUMBER.match(tok) and out[-1].startswith("--") and "=" not in out[-1]:
            out[-1] = f"{out[-1]}={tok}"
        else:
            out.append(tok)
    return out


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
