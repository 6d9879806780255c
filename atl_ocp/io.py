"""Small I/O helpers: files are written whole or not at all, and only over regular files.

Every output goes through :func:`check_output_path` (before the work) and
:func:`atomic_path` (a temporary file beside the target, moved into place
with :func:`os.replace` on success). A target that exists must be a regular
file of this user (a symbolic link to one is written through, at the file
it names); a device, a FIFO, a socket, a directory, a symbolic link to one
of those or a dangling one is refused with one line, never replaced.

While a command runs (:func:`claiming`), each output it checks is claimed:
the same file named twice (``--out x.png --plot x.png``, or two frames of one
pattern) is refused, and an advisory lock (``fcntl.flock``) per output,
held until the command ends, keeps two concurrent runs from mixing their
outputs (the second waits for the first). Temporary files are registered
(:func:`remove_temporaries`), so the command line removes them however it
ends: an error, Ctrl-C, SIGTERM, SIGHUP or the time limit.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import stat
import sys
import tempfile
from pathlib import Path
from typing import Callable, Iterator

__all__ = ["atomic_path", "atomic_write_text", "atomic_save", "check_output_path", "claiming",
           "remove_temporaries", "stale_temporaries", "claimed_outputs", "FIGURE_FORMATS"]

#: File name extensions accepted for figures (formats matplotlib writes).
FIGURE_FORMATS: tuple[str, ...] = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp", "pgf")

#: Temporary files being written by this process (removed by :func:`remove_temporaries`).
_TEMPORARIES: set[str] = set()
#: While a command runs: resolved output path -> (name as given, lock file descriptor or None).
_CLAIMS: dict[str, tuple[str, int | None]] | None = None


def _short(text: str) -> str:
    return text if len(text) <= 80 else text[:60] + "..." + text[-12:]


def _kind(mode: int) -> str:
    for test, word in ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return word
    return "not a regular file"


def _writable_target(text: str) -> Path:
    """The file to replace for the name ``text``: itself, or the regular file a symbolic link names.

    Raises ValueError (one line) for anything that is not a regular file of this user or a new name.
    """
    target = Path(text)
    short = _short(text)
    try:
        st = os.lstat(target)
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise ValueError(f"cannot write {short}: {exc.strerror or exc}") from None
    if stat.S_ISLNK(st.st_mode):
        try:
            real = Path(os.path.realpath(target, strict=True))
            st = os.stat(real)
        except (OSError, RuntimeError):
            raise ValueError(f"cannot write {short}: it is a symbolic link to nothing (or a loop of links); "
                             f"atl writes only regular files or new names") from None
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"cannot write {short}: it is a symbolic link to {_kind(st.st_mode)} ({_short(str(real))}); "
                             f"atl writes only regular files or new names")
        target = real
    elif not stat.S_ISREG(st.st_mode):
        raise ValueError(f"cannot write {short}: it is {_kind(st.st_mode)}; atl writes only regular files or new names")
    if hasattr(os, "geteuid") and st.st_uid != os.geteuid():
        raise ValueError(f"cannot write {short}: the file belongs to another user (uid {st.st_uid}); "
                         f"atl replaces only its own user's files")
    return target


def check_output_path(path: str | os.PathLike, *, figure: bool = False, claim: bool = True) -> Path:
    """Check that ``path`` names a file that can be written; return it as a Path.

    While a command runs (:func:`claiming`), the file is also claimed for it
    (see the module docstring).

    Parameters
    ----------
    path : str or path-like
        The output file.
    figure : bool, optional
        Also require a figure extension from :data:`FIGURE_FORMATS`.
    claim : bool, optional
        Claim it for the running command (inside :func:`claiming`; caches do not).

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        If the name is empty or too long, names a directory, a device, a
        FIFO, a socket, a symbolic link to one of those (or to nothing), a
        file of another user, or another output of the same command; its
        directory does not exist or accepts no new file; or (``figure=True``)
        its extension is not a figure format.
    """
    text = os.fspath(path)
    if not text.strip():
        raise ValueError("output file name is empty")
    target = Path(text)
    short = _short(text)
    if len(target.name.encode()) > 255 - 40:  # room for the temporary name beside it
        raise ValueError(f"cannot write {short}: the file name is too long ({len(target.name)} characters; "
                         f"at most 215)")
    if text.endswith(os.sep):
        raise ValueError(f"cannot write {short}: it is a directory, not a file name")
    real = _writable_target(text)
    if figure:
        ext = target.suffix.lower().lstrip(".")
        if ext not in FIGURE_FORMATS:
            raise ValueError(
                f"cannot write the figure {text}: its name must end in one of "
                + ", ".join("." + f for f in FIGURE_FORMATS[:4]) + " (or another matplotlib format)"
            )
    directory = real.parent if str(real.parent) else Path(".")
    try:
        if not directory.is_dir():
            raise ValueError(f"cannot write {short}: directory {directory} does not exist")
    except OSError as exc:
        raise ValueError(f"cannot write {short}: {exc.strerror or exc}") from None
    try:  # can a file be created there? (a read-only or virtual directory says no)
        fd, probe = tempfile.mkstemp(prefix=".atl-write-check-", dir=directory)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"cannot write {short}: directory {directory} does not accept new files "
                         f"({exc.strerror or exc})") from None
    if claim and _CLAIMS is not None:
        _claim(text, real)
    return target


def _key(real: Path) -> str:
    return os.path.normcase(os.path.realpath(real))


def _lock_dir() -> Path:
    """This user's directory of lock files (``$XDG_RUNTIME_DIR`` or the temporary directory).

    Raises OSError if it is not this user's own, private directory (someone else made it: no lock
    rather than another user's lock files).
    """
    uid = os.geteuid() if hasattr(os, "geteuid") else 0
    base = os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir()
    d = Path(base) / f"atl_ocp-locks-{uid}"
    d.mkdir(mode=0o700, exist_ok=True)
    st = os.lstat(d)
    if not stat.S_ISDIR(st.st_mode) or (hasattr(os, "geteuid") and st.st_uid != uid) or st.st_mode & 0o022:
        raise PermissionError(f"{d} is not this user's private directory")
    return d


def _claim(text: str, real: Path) -> None:
    assert _CLAIMS is not None
    key = _key(real)
    if key in _CLAIMS:
        raise ValueError(f"cannot write {_short(text)}: it is the same file as another output of this command "
                         f"({_short(_CLAIMS[key][0])}); give each output its own name")
    fd = None
    try:
        import fcntl

        name = hashlib.sha256(key.encode("utf-8", "surrogateescape")).hexdigest()[:32] + ".lock"
        fd = os.open(_lock_dir() / name, os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            sys.stderr.write(f"atl: waiting for another atl command writing {_short(text)}\n")
            sys.stderr.flush()
            fcntl.flock(fd, fcntl.LOCK_EX)  # bounded by that command's own time limit, and ours
    except ImportError:  # pragma: no cover - no fcntl (Windows): no lock
        fd = None
    except OSError:  # no lock directory (a read-only /tmp): the outputs are still written whole
        if fd is not None:
            os.close(fd)
        fd = None
    _CLAIMS[key] = (text, fd)


@contextlib.contextmanager
def claiming() -> Iterator[None]:
    """While inside, :func:`check_output_path` claims each output (distinct names, one lock each).

    The locks are released when the block ends (and, as advisory locks,
    whenever the process ends).
    """
    global _CLAIMS
    outer, _CLAIMS = _CLAIMS, {}
    try:
        yield
    finally:
        claims, _CLAIMS = _CLAIMS, outer
        for _, fd in claims.values():
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)


def remove_temporaries() -> None:
    """Remove the temporary files this process is writing (called on every way a command ends)."""
    for tmp in list(_TEMPORARIES):
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        _TEMPORARIES.discard(tmp)


def stale_temporaries(path: str | os.PathLike) -> list[Path]:
    """Temporary files of :func:`atomic_path` beside ``path`` (another process's, e.g. the figure worker's).

    Parameters
    ----------
    path : str or path-like
        An output.

    Returns
    -------
    list of Path
    """
    target = Path(os.fspath(path))
    directory = target.parent if str(target.parent) else Path(".")
    pattern = re.compile(r"^\." + re.escape(target.name) + r"\.[A-Za-z0-9_]{8}" + re.escape(target.suffix) + "$")
    try:
        return [directory / n for n in os.listdir(directory) if pattern.match(n)]
    except OSError:
        return []


def claimed_outputs() -> list[str]:
    """The outputs claimed by the running command (names as given).

    Returns
    -------
    list of str
    """
    return [] if _CLAIMS is None else [text for text, _ in _CLAIMS.values()]


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it into place on success.

    The temporary file keeps ``path``'s suffix so that writers that pick the
    format from the name (matplotlib) behave the same. On any exception the
    temporary file is removed and ``path`` is left untouched.

    Parameters
    ----------
    path : str or path-like
        The file to write (see :func:`check_output_path`).

    Yields
    ------
    Path
        The temporary file to write to, beside ``path`` and with its suffix.

    Raises
    ------
    ValueError
        If ``path`` cannot be written (:func:`check_output_path`).
    """
    check_output_path(path, claim=False)
    text = os.fspath(path)
    target = _writable_target(text)  # a link to a regular file is written at the file it names
    directory = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix, dir=directory)
    except OSError as exc:
        raise ValueError(f"cannot write {target}: {exc.strerror or exc}") from None
    _TEMPORARIES.add(tmp)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        if _writable_target(text) != target:  # changed while we wrote (a link re-pointed): write nothing
            raise ValueError(f"cannot write {_short(text)}: it changed while the output was being written")
        try:
            os.replace(tmp_path, target)
        except OSError as exc:
            raise ValueError(f"cannot write {target}: {exc.strerror or exc}") from None
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise
    finally:
        _TEMPORARIES.discard(tmp)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        The file to write.
    text : str
        Its whole content.

    Raises
    ------
    ValueError
        If ``path`` cannot be written (:func:`check_output_path`).
    """
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def atomic_save(path: str | os.PathLike, writer: Callable[[Path], None]) -> None:
    """Write a figure: call ``writer(tmp_path)`` and move the result to ``path`` atomically.

    The temporary file has ``path``'s extension, which must be a figure format
    (:data:`FIGURE_FORMATS`), so a writer that picks the format from the name
    (matplotlib's ``savefig``) writes the format asked for and no other file.

    Parameters
    ----------
    path : str or path-like
        The figure file; its extension must be in :data:`FIGURE_FORMATS`.
    writer : callable
        Called once with the temporary path; writes the figure there.

    Raises
    ------
    ValueError
        If ``path`` cannot be written or its extension is not a figure format.
    """
    check_output_path(path, figure=True, claim=False)
    with atomic_path(path) as tmp:
        writer(tmp)
