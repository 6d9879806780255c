"""Built CasADi functions persisted on disk, so that a fresh process need not rebuild them.

:func:`cached` returns a :class:`casadi.Function` from the cache directory if
a file made for the same name, key, package version, CasADi version and
source code is there, and otherwise builds it, stores it atomically and says
so in one line on stderr. A file that is stale (made by another version) or
corrupt (truncated, not CasADi's format) is rebuilt and replaced; it never
raises. A cache directory that cannot be written only costs the saving.

Where: ``$ATL_OCP_CACHE_DIR``, else ``$ATL_OCP_CACHE`` (the directory of the
gamma_c tables), else ``$XDG_CACHE_HOME/atl_ocp``, else ``~/.cache/atl_ocp``;
the functions go to its ``casadi/`` subdirectory. ``ATL_OCP_NO_CACHE=1``
turns reading and writing off (every function is built). When a function is
built and stored, the files made by other code (another package or CasADi
version, or edited sources) are deleted, so the directory holds one version.

Format: one line of JSON (what the file holds and what made it), then
CasADi's own serialisation (:meth:`casadi.Function.serialize`). Loading one
is several times faster than building it: ``python scripts/bench_cache.py``
measures both for the loop's functions.

Examples
--------
::

    import casadi as ca
    from atl_ocp.ocp.cache import cached

    def build():
        x = ca.SX.sym("x")
        return ca.Function("square", [x], [x**2])

    f = cached("square", {"example": 1}, build)  # built and stored the first time, loaded after
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import stat
import sys
import time
from pathlib import Path
from typing import Any, Callable, Mapping

import casadi as ca

__all__ = ["cached", "cache_directory", "cache_path", "CacheEntry", "read_entry", "FORMAT"]

#: Version of the file layout (header line + serialisation); part of every key.
FORMAT = 1
def cache_directory() -> Path:
    """The directory of the cached CasADi functions (not created here).

    Returns
    -------
    Path
        ``$ATL_OCP_CACHE_DIR``, ``$ATL_OCP_CACHE``, ``$XDG_CACHE_HOME/atl_ocp``
        or ``~/.cache/atl_ocp`` (the first that is set), then ``casadi``.
    """
    for var in ("ATL_OCP_CACHE_DIR", "ATL_OCP_CACHE"):
        if os.environ.get(var):
            return Path(os.environ[var]).expanduser() / "casadi"
    xdg = os.environ.get("XDG_CACHE_HOME")
    root = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return root / "atl_ocp" / "casadi"


def _writable(directory: Path) -> bool:
    """Whether a file can be made in the cache directory (made if missing, as caching would)."""
    import tempfile

    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".atl-write-check-", dir=directory)
        os.close(fd)
        os.unlink(probe)
    except OSError:
        return False
    return True


@functools.lru_cache(maxsize=32)
def source_fingerprint(modules: tuple[str, ...] = ()) -> str:
    """SHA-256 (16 hex digits) of the layer's own source files and of the files of ``modules``.

    A cached function is built by this layer from a declaration; its key
    names the declaration's modules (``FreeBoundaryProblem.sources``), so a
    development checkout never loads a function built by other code under
    the same version number. The modules are found, not imported.

    Parameters
    ----------
    modules : tuple of str
        Dotted names of the modules whose code defines the cached functions.

    Returns
    -------
    str
        Changes whenever one of those files or a ``.py`` file of the layer changes.

    Raises
    ------
    ValueError
        If a module cannot be found.
    """
    import importlib.util

    h = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    for name in modules:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.origin:
            raise ValueError(f"cache key: module {name!r} not found")
        h.update(name.encode())
        h.update(Path(spec.origin).read_bytes())
    return h.hexdigest()[:16]


def _identity(name: str, key: Mapping[str, Any]) -> dict:
    from atl_ocp import __version__

    return {"format": FORMAT, "name": name, "key": dict(key), "atl_ocp": __version__,
            "casadi": ca.__version__, "source": source_fingerprint()}


def cache_path(name: str, key: Mapping[str, Any], directory: str | os.PathLike | None = None) -> Path:
    """The file that holds function ``name`` built for ``key``.

    Parameters
    ----------
    name : str
        Name of the function (letters, digits, ``_`` and ``-`` only).
    key : mapping
        What the function depends on (e.g. the mesh), JSON-serialisable.
    directory : str or path-like, optional
        Cache directory (default :func:`cache_directory`).

    Returns
    -------
    Path
        ``<directory>/<name>-<hash>.casadi``; the hash covers the name, the
        key, the package and CasADi versions and :func:`source_fingerprint`.

    Raises
    ------
    ValueError
        If ``name`` has other characters or ``key`` is not JSON-serialisable.
    """
    if not name or not all(c.isalnum() or c in "_-" for c in name):
        raise ValueError(f"cache name must be letters, digits, '_' or '-', got {name!r}")
    try:
        text = json.dumps(_identity(name, key), sort_keys=True)
    except TypeError as exc:
        raise ValueError(f"cache key of {name!r} must be JSON-serialisable: {exc}") from None
    digest = hashlib.sha256(text.encode()).hexdigest()[:20]
    return Path(directory if directory is not None else cache_directory()) / f"{name}-{digest}.casadi"


class CacheEntry:
    """What a cache file's header says, and its payload.

    Parameters
    ----------
    header : dict
        The identity the file was written with (name, key, versions, source).
    payload : str
        CasADi's serialisation of the function.
    """

    def __init__(self, header: dict, payload: str) -> None:
        self.header = header
        self.payload = payload


def read_entry(path: str | os.PathLike) -> CacheEntry:
    """Read a cache file.

    Parameters
    ----------
    path : str or path-like
        A file written by :func:`cached`.

    Returns
    -------
    CacheEntry

    Raises
    ------
    OSError
        If the file cannot be read.
    ValueError
        If its first line is not a JSON header.
    """
    with open(path, encoding="utf-8") as fh:
        first = fh.readline()
        header = json.loads(first)  # json.JSONDecodeError is a ValueError
        if not isinstance(header, dict):
            raise ValueError("cache header is not a JSON object")
        return CacheEntry(header, fh.read())


def _announce(message: str) -> None:
    print(f"atl_ocp: {message}", file=sys.stderr, flush=True)


def _describe(key: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in key.items()) or "no key"


def _load(path: Path, identity: dict) -> tuple[ca.Function | None, str]:
    """The cached function, or None and why it was not usable."""
    if not path.exists():
        return None, "not cached yet"
    try:
        entry = read_entry(path)
    except (OSError, ValueError, UnicodeDecodeError):
        return None, "its cache file was unreadable"
    if entry.header != identity:
        made = {k: entry.header.get(k) for k in ("atl_ocp", "casadi", "source")}
        return None, f"its cache file was made by other code ({made})"
    try:
        function = ca.Function.deserialize(entry.payload)
    except Exception:  # CasADi raises RuntimeError; anything else from a damaged payload too
        return None, "its cache file was corrupt"
    if function.name() != identity["name"]:
        return None, "its cache file held another function"
    try:  # recently used, for the size bound (atime is often not kept: noatime, relatime)
        os.utime(path)
    except OSError:
        pass
    return function, ""


def _store(path: Path, identity: dict, function: ca.Function) -> str | None:
    """Write ``function`` to ``path`` atomically; the reason if it could not."""
    from atl_ocp.io import atomic_path

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(json.dumps(identity, sort_keys=True) + "\n")
                fh.write(function.serialize())
    except Exception as exc:  # storing is best effort: any failure leaves the old file and no temporary one
        return str(exc) or type(exc).__name__
    return None


_PRUNED: set[str] = set()

#: Default bound of the CasADi cache's size (MB): after each build stored, the least recently used files
#: beyond it are removed (``$ATL_OCP_CACHE_MAX_MB`` sets another, in [0, 1e6]; ``atl cache prune`` by hand).
#: One mesh's functions of the loop take about 20 MB, the Wunderlich ribbon's about 1 GB (its ``jac_w``
#: alone 545 MB on the 16 x 5 mesh): a bound of 1000 MB made the ribbon evict the loop's functions and
#: every command rebuild them.
DEFAULT_MAX_MB = 5000.0


def max_cache_bytes() -> float:
    """The CasADi cache's size bound in bytes (``$ATL_OCP_CACHE_MAX_MB`` or :data:`DEFAULT_MAX_MB`).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If ``$ATL_OCP_CACHE_MAX_MB`` is set but not a number in [0, 1e6].
    """
    raw = os.environ.get("ATL_OCP_CACHE_MAX_MB", "").strip()
    if not raw:
        return DEFAULT_MAX_MB * 1e6
    try:
        mb = float(raw)
    except ValueError:
        mb = math.nan
    if not 0.0 <= mb <= 1e6:
        raise ValueError(f"ATL_OCP_CACHE_MAX_MB must be a number of MB in [0, 1e6], got {raw!r}")
    return mb * 1e6


def cache_files(directory: Path) -> list[tuple[Path, int]]:
    """The cache's own files in ``directory`` (``*.casadi``, regular, not links) and their sizes in bytes,
    least recently used first.

    Parameters
    ----------
    directory : Path

    Returns
    -------
    list of (Path, int)
    """
    files = []
    if directory.is_dir():
        for f in directory.glob("*.casadi"):
            try:
                st = f.lstat()
            except OSError:
                continue
            if stat.S_ISREG(st.st_mode):
                files.append((max(st.st_atime, st.st_mtime), f, st.st_size))
    return [(f, size) for _, f, size in sorted(files)]


def bound_size(directory: Path, max_bytes: float, keep: Path | None = None) -> int:
    """Remove the least recently used cache files of ``directory`` until at most ``max_bytes`` are left.

    Parameters
    ----------
    directory : Path
    max_bytes : float
        The size to keep.
    keep : Path, optional
        A file never removed (the one just stored).

    Returns
    -------
    int
        The number of files removed. Best effort: a file that cannot be removed is left.
    """
    files = cache_files(directory)
    total = sum(size for _, size in files)
    removed = 0
    for f, size in files:
        if total <= max_bytes:
            break
        if keep is not None and f == keep:
            continue
        try:
            f.unlink()
            removed += 1
        except OSError:
            continue
        total -= size
    return removed


def _prune(directory: Path, identity: dict) -> None:
    """Delete the files of ``directory`` made by other code (another package or CasADi version or source).

    Once per directory and process, after a build was stored: a new version or an edited checkout would
    otherwise leave every older file behind. Best effort; files that cannot be read are left alone.
    """
    if str(directory) in _PRUNED:
        return
    _PRUNED.add(str(directory))
    made_by = {k: identity[k] for k in ("format", "atl_ocp", "casadi", "source")}
    for path in directory.glob("*.casadi"):
        try:
            with open(path, encoding="utf-8") as fh:
                header = json.loads(fh.readline())
            if {k: header.get(k) for k in made_by} != made_by:
                path.unlink()
        except (OSError, ValueError, UnicodeDecodeError, AttributeError):
            continue


def cached(name: str, key: Mapping[str, Any], build: Callable[[], ca.Function], *,
           directory: str | os.PathLike | None = None, announce: bool = True) -> ca.Function:
    """The CasADi function ``name`` for ``key``: loaded from the cache, or built and cached.

    Parameters
    ----------
    name : str
        Name of the function; ``build()`` must return a function of this
        name (:meth:`casadi.Function.name`). Letters, digits, ``_``, ``-``.
    key : mapping
        Everything besides the code that the function depends on (for
        example ``{"mesh": [12, 5, "legendre"]}``), JSON-serialisable. The
        package version, the CasADi version and :func:`source_fingerprint`
        are added to it.
    build : callable
        Builds the function when it is not cached (or the file is stale or
        corrupt).
    directory : str or path-like, optional
        Cache directory (default :func:`cache_directory`).
    announce : bool, optional
        Say in one line on stderr what is built, why and where it is cached
        (default True). Loading says nothing.

    Returns
    -------
    casadi.Function
        The cached function, or the one ``build()`` returned.

    Raises
    ------
    ValueError
        If ``name`` or ``key`` is malformed, or ``build()`` returns a function
        of another name. A missing, stale, corrupt or unwritable cache file
        never raises: the function is built (and stored if possible).
    """
    path = cache_path(name, key, directory)
    identity = _identity(name, key)
    use_cache = os.environ.get("ATL_OCP_NO_CACHE", "") in ("", "0")
    why = "caching is off (ATL_OCP_NO_CACHE)"
    if use_cache:
        function, why = _load(path, identity)
        if function is not None:
            return function
    t0 = time.perf_counter()
    function = build()
    if not isinstance(function, ca.Function) or function.name() != name:
        got = function.name() if isinstance(function, ca.Function) else type(function).__name__
        raise ValueError(f"cache build of {name!r} returned {got!r}, not a casadi.Function named {name!r}")
    built = time.perf_counter() - t0
    failure = _store(path, identity, function) if use_cache else None
    if use_cache and failure is None:
        _prune(path.parent, identity)
        try:
            bound_size(path.parent, max_cache_bytes(), keep=path)
        except ValueError as exc:  # a malformed $ATL_OCP_CACHE_MAX_MB: said, and the cache left as it is
            _announce(f"cache size not bounded: {exc}")
    if announce:
        where = f"cached in {path}" if use_cache and failure is None else (
            f"not cached ({failure})" if use_cache else "not cached")
        _announce(f"built CasADi function {name} ({_describe(key)}) in {built:.2f} s: {why}; {where}")
    return function


class FunctionSet:
    """The compiled functions of one object (a transcription, an energy problem), cached together.

    :meth:`get` returns a function from memory, from the on-disk cache
    (:func:`cached`), or builds it; the first build of the set is announced in
    one line on stderr (what, why and where it is cached), later ones are not.

    Parameters
    ----------
    label : str
        What the set is, for the message (``"the loop problem on the 12 x 5 mesh"``).
    key : mapping or None
        The set's cache key (:func:`cached`); None builds every function in
        every process (no files).
    """

    def __init__(self, label: str, key: Mapping[str, Any] | None) -> None:
        self.label, self.key = label, None if key is None else dict(key)
        self._functions: dict = {}
        #: names of the functions built in this process (not loaded)
        self.built: list[str] = []

    def get(self, name: str, build: Callable[[], ca.Function], **extra: Any) -> ca.Function:
        """The function ``name`` (``extra``: more key entries, e.g. a parameter index)."""
        tag = (name, tuple(sorted(extra.items())))
        fn = self._functions.get(tag)
        if fn is not None:
            return fn
        if self.key is None:
            fn = build()
        else:
            def build_and_note() -> ca.Function:
                if not self.built:
                    off = os.environ.get("ATL_OCP_NO_CACHE", "") not in ("", "0")
                    where = "caching is off (ATL_OCP_NO_CACHE)" if off else (
                        f"cached in {cache_directory()} for later runs" if _writable(cache_directory()) else
                        f"not cached: {cache_directory()} cannot be written, so every run builds them")
                    _announce(f"building the CasADi functions of {self.label} (first use with this code; {where})")
                self.built.append(name)
                return build()

            fn = cached(name, {**self.key, **extra}, build_and_note, announce=False)
        self._functions[tag] = fn
        return fn
