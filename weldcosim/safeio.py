"""Writing files safely: never through a symbolic link, never half a file, no temporary files left behind.

Every file weldcosim writes into an output directory goes through here:

- :func:`write_bytes`, :func:`write_text`, :func:`write_json`: an atomic
  write (a temporary file created with ``O_EXCL | O_NOFOLLOW`` in the same
  directory, fsync, ``os.replace``), refused when the destination is a
  symbolic link (a planted link would otherwise have its target replaced or
  truncated);
- :func:`write_atomic`: the same for a writer that wants a file name
  (``weldcosim.writers.write_atomic`` is this one);
- :func:`write_new`: a new file, created with ``O_EXCL | O_NOFOLLOW``
  (``new-component``: nothing there is overwritten, no link followed);
- :func:`open_nofollow`: ``os.open`` that refuses a symbolic link (the run's
  lock file, the streamed ``results.csv``);
- :func:`output_dir`: an output directory created if needed, refused when it
  is (or is reached through a final component that is) a symbolic link or
  not a directory;
- :func:`temp_dir` / :func:`clean_stale_temp_dirs`: our temporary
  directories carry the prefix ``weldcosim-tmp-<pid>-``, so those a killed
  process (SIGKILL) left behind are removed at the next start once their
  pid is gone.

A refusal is an :class:`UnsafePathError` (an ``OSError`` with ``errno.ELOOP``),
so callers that report "cannot write" report it too, naming the link.
"""
from __future__ import annotations

import errno
import json
import os
import re
import shutil
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import Any, Callable

__all__ = ["check_zip", "ArchiveError", "ZIP_ERRORS", "UnsafePathError", "refuse_symlink", "open_nofollow", "write_bytes", "write_text", "write_json", "write_new", "write_atomic",
           "output_dir", "temp_dir", "clean_stale_temp_dirs", "TEMP_PREFIX"]

TEMP_PREFIX = "weldcosim-tmp-"
"""Prefix of our temporary directories: ``weldcosim-tmp-<pid>-<what>-<random>``."""
_cleaned = False
_STALE = re.compile(rf"^{re.escape(TEMP_PREFIX)}(\d+)-")


class UnsafePathError(OSError):
    """A path refused because it is a symbolic link (or not what it must be); ``str()`` names it.

    Parameters
    ----------
    path : str or Path
        The path refused.
    why : str
        Why, as the message says it.
    """

    def __init__(self, path: str | Path, why: str) -> None:
        super().__init__(errno.ELOOP, why, str(path))
        self.path, self.why = Path(path), why

    def __str__(self) -> str:
        return f"{self.path}: {self.why}"


def _link_why(path: Path) -> str:
    try:
        target = os.readlink(path)
    except OSError:
        target = "?"
    return f"is a symbolic link (to {target}); refusing to write through it (remove the link)"


def refuse_symlink(path: str | Path) -> Path:
    """Raise :class:`UnsafePathError` when ``path`` is a symbolic link (dangling or not).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    if path.is_symlink():
        raise UnsafePathError(path, _link_why(path))
    return path


def open_nofollow(path: str | Path, flags: int, mode: int = 0o644) -> int:
    """``os.open(path, flags | O_NOFOLLOW)``; a symbolic link gives :class:`UnsafePathError`.

    Parameters
    ----------
    path : str or Path
    flags : int
        ``os.O_*`` flags.
    mode : int
        Permissions of a created file.

    Returns
    -------
    int
        The file descriptor.
    """
    path = Path(path)
    try:
        return os.open(path, flags | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0), mode)
    except OSError as exc:
        if exc.errno == errno.ELOOP or path.is_symlink():
            raise UnsafePathError(path, _link_why(path)) from None
        raise


def write_bytes(path: str | Path, data: bytes, mode: int = 0o644) -> Path:
    """Write ``data`` to ``path`` atomically: a reader sees the old file or the new one, never half.

    Parameters
    ----------
    path : str or Path
        The file to (re)place; refused when it is a symbolic link.
    data : bytes
    mode : int
        Permissions of the file (0o600 for secrets).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        :class:`UnsafePathError` for a symbolic link; any other write error (the temporary file is removed).
    """
    def write(tmp: Path) -> None:
        fd = open_nofollow(tmp, os.O_WRONLY | os.O_TRUNC)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
    return write_atomic(path, write, mode)


def write_atomic(path: str | Path, write: Callable[[Path], object], mode: int = 0o644) -> Path:
    """:func:`write_bytes` for a writer that wants a file name (``fig.savefig``, ``df.to_csv``).

    Parameters
    ----------
    path : str or Path
        The file to (re)place; refused when it is a symbolic link.
    write : callable(Path)
        Writes the content to the temporary file it is given (created empty, ours alone).
    mode : int
        Permissions of the file.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        :class:`UnsafePathError` for a symbolic link; any write error (the temporary file is removed).
    """
    path = refuse_symlink(path)
    fd, tmp = _temp_file(path, mode)
    os.close(fd)
    try:
        write(Path(tmp))
        fd = open_nofollow(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        refuse_symlink(path)
        os.replace(tmp, path)          # replaces a link planted meanwhile, never writes through it
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def _temp_file(path: Path, mode: int) -> tuple[int, str]:
    for _ in range(100):
        tmp = path.with_name(f".{path.name}.{os.getpid()}.{os.urandom(4).hex()}.tmp")
        try:
            return open_nofollow(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode), str(tmp)
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(path))


def write_new(path: str | Path, text: str, mode: int = 0o644) -> Path:
    """Create ``path`` with ``text`` (UTF-8); refused when anything, a link included, is already there.

    Parameters
    ----------
    path : str or Path
    text : str
    mode : int

    Returns
    -------
    Path

    Raises
    ------
    OSError
        :class:`UnsafePathError` for a symbolic link (dangling or not), ``FileExistsError`` for a file.
    """
    path = refuse_symlink(path)
    fd = open_nofollow(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    with os.fdopen(fd, "wb") as fh:
        fh.write(text.encode("utf-8"))
    return path


def write_text(path: str | Path, text: str, mode: int = 0o644) -> Path:
    """:func:`write_bytes` of UTF-8 text.

    Parameters
    ----------
    path : str or Path
    text : str
    mode : int

    Returns
    -------
    Path
    """
    return write_bytes(path, text.encode("utf-8"), mode)


def write_json(path: str | Path, data: Any, indent: int = 2, default: Any = None) -> Path:
    """:func:`write_bytes` of ``json.dumps(data)`` and a newline.

    Parameters
    ----------
    path : str or Path
    data : JSON-serializable
    indent : int
    default : callable, optional
        As for :func:`json.dumps`.

    Returns
    -------
    Path
    """
    return write_text(path, json.dumps(data, indent=indent, default=default) + "\n")


def output_dir(path: str | Path, what: str = "output directory") -> Path:
    """An output directory, created with its parents if needed; a symbolic link or a file is refused.

    Parameters
    ----------
    path : str or Path
    what : str
        How the message names it.

    Returns
    -------
    Path

    Raises
    ------
    ScenarioError
        Naming the directory: a symbolic link, not a directory, or it cannot be created.
    """
    # the scenario package (its __init__ loads the loader): 0.7 s CPU (benchmarks/bench_imports.py) that
    # the commands' start-up path, which imports safeio, does not pay
    from .scenario.errors import ScenarioError
    path = Path(path)
    if path.is_symlink():
        raise ScenarioError(f"{what} {path}: {_link_why(path)}")
    if path.exists() and not path.is_dir():
        raise ScenarioError(f"{what} {path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(f"{what} {path}: cannot create it ({exc.strerror or exc})") from None
    return path


def temp_dir(what: str) -> Path:
    """A new private temporary directory, named so that :func:`clean_stale_temp_dirs` recognizes it.

    Parameters
    ----------
    what : str
        A word for its use (``ssp``, ``build``).

    Returns
    -------
    Path
        Created with mode 0o700; the caller removes it.
    """
    global _cleaned
    if not _cleaned:                 # once per process: the next start after a kill
        _cleaned = True
        clean_stale_temp_dirs()
    return Path(tempfile.mkdtemp(prefix=f"{TEMP_PREFIX}{os.getpid()}-{what}-"))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale_temp_dirs(base: str | Path | None = None) -> list[Path]:
    """Remove our temporary directories whose process is gone (killed before it could remove them).

    Parameters
    ----------
    base : str or Path, optional
        Where to look (default: :func:`tempfile.gettempdir`).

    Returns
    -------
    list of Path
        The directories removed (only ours: the prefix, owned by this user, not links).
    """
    base = Path(base or tempfile.gettempdir())
    removed: list[Path] = []
    try:
        entries = list(os.scandir(base))
    except OSError:
        return removed
    for e in entries:
        m = _STALE.match(e.name)
        if m is None or int(m.group(1)) == os.getpid():
            continue
        try:
            st = e.stat(follow_symlinks=False)
        except OSError:
            continue
        if e.is_symlink() or not e.is_dir(follow_symlinks=False) or st.st_uid != os.getuid():
            continue
        if not _alive(int(m.group(1))):
            shutil.rmtree(e.path, ignore_errors=True)
            removed.append(Path(e.path))
    return removed


class ArchiveError(ValueError):
    """A zip archive refused by :func:`check_zip`; ``str()`` names the file, the limit or the fault."""


ZIP_ERRORS = (OSError, EOFError, ValueError, RuntimeError, NotImplementedError, zlib.error, zipfile.BadZipFile,
              zipfile.LargeZipFile, KeyError)
"""What a corrupt or hostile zip raises while it is read (an encrypted member: RuntimeError; an
unknown compression: NotImplementedError; a damaged stream: zlib.error)."""


def check_zip(path: str | Path, what: str, max_bytes: int, max_members: int, test: bool = False) -> list[str]:
    """Refuse a zip archive before extracting it: too many members, too many bytes once extracted, corrupt.

    Parameters
    ----------
    path : str or Path
    what : str
        How the message names it ("SSP archive", "FMU").
    max_bytes : int
        Limit on the uncompressed size of all members together (a zip bomb).
    max_members : int
        Limit on the number of members.
    test : bool
        Also decompress every member and check its CRC (a corrupt member).

    Returns
    -------
    list of str
        The member names.

    Raises
    ------
    ArchiveError
        Naming the file and the limit or the fault (callers turn it into their own error type).
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
            if len(infos) > max_members:
                raise ArchiveError(f"{path}: {what} of {len(infos)} members: expected at most {max_members}")
            total = sum(i.file_size for i in infos)
            if total > max_bytes:
                raise ArchiveError(f"{path}: {what} of {total / 2**20:.0f} MiB uncompressed "
                                 f"({path.stat().st_size / 2**20:.1f} MiB compressed): expected at most "
                                 f"{max_bytes / 2**20:.0f} MiB (a zip bomb?)")
            names = [i.filename for i in infos]
            if test:
                bad = z.testzip()
                if bad is not None:
                    raise ArchiveError(f"{path}: {what}: member {bad} is corrupt (bad CRC)")
    except ArchiveError:
        raise
    except ZIP_ERRORS as exc:
        raise ArchiveError(f"{path}: not a readable {what} (a corrupt zip: {type(exc).__name__}: {exc})") from None
    return names
