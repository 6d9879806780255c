"""``atl cache``: what the caches hold (the built CasADi functions, the gamma_c tables), and clearing them."""

from __future__ import annotations

import argparse
import json

from .common import bounded_float

#: Files of the caches, by directory: the only names ``atl cache clear`` and ``prune`` remove.
PATTERNS = {"casadi": ("*.casadi",), "tables": ("gamma_c_*.json",)}


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl cache`` to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser("cache", help="size of the caches; clear or prune them",
                       description="The built CasADi functions (one set per mesh and per version of the code) and "
                                   "the gamma_c tables are cached between runs. Without an action: where they are "
                                   "and how large. 'clear' removes them (they are rebuilt when needed); 'prune "
                                   "--max-mb N' removes the least recently used CasADi files until at most N MB "
                                   "are left (the CasADi cache is also bounded after every build: $ATL_OCP_CACHE_MAX_MB, default 5000). "
                                   "Only the caches' own files are removed.")
    p.add_argument("action", nargs="?", choices=("info", "clear", "prune"), default="info")
    p.add_argument("--max-mb", type=bounded_float(0.0, 1e6), default=200.0,
                   help="with prune: the CasADi cache's size to keep, in [0, 1e6] MB (default 200)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _files() -> dict:
    from atl_ocp.ocp.cache import cache_directory
    from atl_ocp.statespace.gamma_table import default_cache_dir

    dirs = {"casadi": cache_directory(), "tables": default_cache_dir()}
    out = {}
    for kind, d in dirs.items():
        files = []
        if d.is_dir():
            for pattern in PATTERNS[kind]:
                files += [f for f in d.glob(pattern) if f.is_file() and not f.is_symlink()]
        out[kind] = (d, files)
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``atl cache``: print the caches' sizes, or clear or prune them.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status (0).
    """
    found = _files()
    removed = 0
    if args.action == "clear":
        for _, files in found.values():
            for f in files:
                try:
                    f.unlink()
                    removed += 1
                except FileNotFoundError:
                    pass
    elif args.action == "prune":
        from atl_ocp.ocp.cache import bound_size

        removed = bound_size(found["casadi"][0], args.max_mb * 1e6)
    found = _files() if removed else found
    report = {kind: {"directory": str(d), "files": len(files), "bytes": sum(f.stat().st_size for f in files)}
              for kind, (d, files) in found.items()}
    if args.json:
        print(json.dumps({"action": args.action, "removed": removed, **report}))
        return 0
    for kind, r in report.items():
        print(f"{kind:7}: {r['files']} files, {r['bytes'] / 1e6:.1f} MB in {r['directory']}")
    if args.action != "info":
        print(f"removed {removed} files")
    return 0
