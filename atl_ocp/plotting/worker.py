"""The second process of :class:`atl_ocp.cli.figure_process.FigureProcess`: it draws one figure.

Run as ``python -m atl_ocp.plotting.worker MODULE``. It imports matplotlib and
the plotting module ``atl_ocp.plotting.MODULE`` (and its ``DATA_MODULES``, the
modules of the objects it unpickles) and builds matplotlib's
mathtext parser (:func:`warm`; together 0.63 s here, ``scripts/bench_figure.py``, the cost this process
takes off the command's critical path), then reads one request from stdin: a pickle of
``(function name, args, kwargs)`` of a function of that module. It calls the
function and writes one line of JSON to stdout: ``{"ok": true}``, or
``{"error": TYPE, "message": MESSAGE, "filename": NAME}``. Empty stdin (the
command had nothing to draw, or failed first) ends it with status 0. A Ctrl-C, SIGTERM
or SIGHUP ends it at once, quietly (the command reports the interrupt), with
its temporary file removed; on Linux it gets SIGTERM when the command's
process ends, however that ends.
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import sys

__all__ = ["main", "warm", "PREFIX"]

#: Modules this process draws with (the command line's figures).
PREFIX = "atl_ocp.plotting."


def _answer(reply: dict) -> None:
    sys.stdout.write(json.dumps(reply) + "\n")
    sys.stdout.flush()


def _die_with_parent(parent: int) -> None:
    """On Linux, be killed when the command's process ends (also by ``os._exit``), so that no figure is
    written after the command has reported that it wrote nothing. Best effort elsewhere.

    (Linux sends the signal when the thread that started this process ends: a
    :class:`~atl_ocp.cli.figure_process.FigureProcess` is made in the command's main thread.)
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            # PR_SET_PDEATHSIG: SIGTERM, not SIGKILL, so that _end removes a half-written figure's temporary file
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the command ended before the line above
        os._exit(0)


def _end(signum, frame) -> None:  # pragma: no cover - ends the process
    """A signal (Ctrl-C, the command ended): remove the temporary file being written and leave at once."""
    io = sys.modules.get("atl_ocp.io")
    if io is not None:
        io.remove_temporaries()
    os._exit(128 + signum)


def _text(value):
    return None if value is None else str(value)


def warm(dpi: float = 130.0) -> None:
    """Build what matplotlib builds on the first mathtext string drawn: the grammar and the math fonts.

    Every figure of the command line has mathtext labels, so this is work
    its first draw would do anyway (about 0.25 s), done before the data
    arrives.
    """
    from matplotlib.font_manager import FontProperties
    from matplotlib.mathtext import MathTextParser

    from atl_ocp.plotting.labels import DELTA, GAMMA

    parser = MathTextParser("agg")
    for label in (DELTA, GAMMA):
        parser.parse(label, dpi=dpi, prop=FontProperties())


def main(argv: list[str] | None = None) -> int:
    """Serve one drawing request (see the module docstring); returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        ``[MODULE]``, the plotting module's name under ``atl_ocp.plotting``
        (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 when the request was answered (also with an error) or there was
        none; 2 for a bad module name.
    """
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, _end)
    _die_with_parent(int(os.environ.get("ATL_OCP_FIGURE_PARENT", os.getppid())))
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or not argv[0].isidentifier():
        _answer({"error": "ValueError", "message": f"worker: expected one plotting module name, got {argv!r}"})
        return 2
    import importlib

    import matplotlib

    matplotlib.use("Agg")
    module = importlib.import_module(PREFIX + argv[0])
    for name in getattr(module, "DATA_MODULES", ()):  # what unpickling the request will need
        importlib.import_module(name)
    warm()
    data = sys.stdin.buffer.read()
    if not data:
        return 0
    name, args, kwargs = pickle.loads(data)
    if name not in getattr(module, "__all__", ()):
        _answer({"error": "ValueError", "message": f"worker: {module.__name__} has no public figure {name!r}"})
        return 0
    try:
        getattr(module, name)(*args, **kwargs)
    except Exception as exc:  # every failure goes back to the command, which raises it there
        _answer({"error": type(exc).__name__, "message": str(exc), "errno": getattr(exc, "errno", None),
                 "strerror": getattr(exc, "strerror", None), "filename": _text(getattr(exc, "filename", None))})
        return 0
    _answer({"ok": True})
    return 0


if __name__ == "__main__":
    sys.exit(main())
