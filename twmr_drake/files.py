"""Atomic writing of result files: the one home of the rule that a file appears whole or not at all.

Every result file of the package (arrays, figures, JSON, Markdown, YAML, Graphviz, HTML, MCAP) is
written through :func:`atomic_output` or one of its wrappers: the data go to a temporary file in
the target's own directory (so that the rename never crosses a file system), which is flushed,
fsynced and renamed over the target with :func:`os.replace` (atomic on POSIX and Windows).  A write
that raises removes its temporary file and leaves the target as it was; a process killed midway
leaves at most a temporary file, never a truncated target.

Temporary files are named ``.NAME.PID.TOKEN.twmr-tmp`` (hidden, and recognisable by the suffix
:data:`TEMP_SUFFIX`).  The first write of a process into a directory removes the stale ones there
(:func:`remove_stale_temporaries`): those whose writing process (PID) no longer runs, so that a
crashed run's leftovers go away while the temporary files of a concurrent writer (another worker of
the same run) are kept.

Like :mod:`twmr_drake.errors`, this module is at the bottom of the package: it imports nothing
from it but the errors, and every layer may use it.
"""

from __future__ import annotations

import contextlib
import os
import re
import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from twmr_drake.errors import OutputError

__all__ = [
    "TEMP_SUFFIX",
    "atomic_output",
    "write_text",
    "write_bytes",
    "save_npz",
    "save_figure",
    "temporary_path",
    "is_temporary",
    "remove_stale_temporaries",
]

#: The suffix of every temporary file of :func:`atomic_output` (and of no other file).
TEMP_SUFFIX = ".twmr-tmp"

# ".NAME.PID.TOKEN.twmr-tmp": PID of the writing process, TOKEN 8 hex digits.
_TEMP_NAME = re.compile(
    r"^\.(?P<name>.+)\.(?P<pid>\d+)\.(?P<token>[0-9a-f]{8})" + re.escape(TEMP_SUFFIX) + "$"
)

#: Where the liveness of a PID cannot be asked (not POSIX), a temporary file older than this [s]
#: counts as stale.
_STALE_AGE = 24 * 3600.0

_cleaned: set[Path] = set()  # directories whose stale temporaries this process has removed
_cleaned_lock = threading.Lock()


def temporary_path(path) -> Path:
    """A fresh temporary name for ``path``: ``.NAME.PID.TOKEN.twmr-tmp`` in the same directory."""
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}{TEMP_SUFFIX}")


def is_temporary(path) -> bool:
    """Whether ``path`` is named as a temporary file of :func:`atomic_output`."""
    return _TEMP_NAME.match(Path(path).name) is not None


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)  # signal 0: only asks whether the process exists
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # it exists (another user's)
    except (OSError, ValueError, OverflowError):
        return True  # cannot tell: keep the file
    return True


def _stale(entry: os.DirEntry) -> bool:
    match = _TEMP_NAME.match(entry.name)
    if match is None or not entry.is_file(follow_symlinks=False):
        return False
    if os.name == "posix":
        return not _process_alive(int(match["pid"]))
    with contextlib.suppress(OSError):
        return time.time() - entry.stat(follow_symlinks=False).st_mtime > _STALE_AGE
    return False


def remove_stale_temporaries(directory) -> list[Path]:
    """Remove the temporary files of :func:`atomic_output` in ``directory`` (not recursively) whose
    writing process no longer runs (on systems without process signals: older than a day).

    Returns the removed paths (none for a missing directory).  Temporary files of running
    processes, including this one, are kept: they may be another writer's file in progress.
    """
    removed = []
    try:
        entries = list(os.scandir(directory))
    except (FileNotFoundError, NotADirectoryError):
        return removed
    for entry in entries:
        if _stale(entry):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


def _clean_once(directory: Path) -> None:
    """:func:`remove_stale_temporaries` on the first write of this process into ``directory``."""
    key = directory.resolve()
    with _cleaned_lock:
        if key in _cleaned:
            return
        _cleaned.add(key)
    with contextlib.suppress(OSError):
        remove_stale_temporaries(key)


@contextlib.contextmanager
def atomic_output(path) -> Iterator[IO[bytes]]:
    """A binary stream, open for writing, whose data appear under ``path`` only once the block
    completes.

    ``path``'s directory must exist.  The stream is a temporary file in that directory
    (:func:`temporary_path`); on a normal exit it is flushed, fsynced and renamed over ``path``;
    on an exception it is removed and ``path`` is left as it was.  The first write into a directory
    removes the stale temporary files there (:func:`remove_stale_temporaries`).  The new file's
    permissions follow the umask, as a plain ``open`` would.  An :class:`OSError` (no such
    directory, no permission, disk full) becomes an :class:`~twmr_drake.errors.OutputError` naming
    ``path``.
    """
    path = Path(path)
    _clean_once(path.parent)
    tmp = temporary_path(path)
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(tmp, flags, 0o666)
    except OSError as err:
        raise OutputError(f"cannot write {path}: {err.strerror or err}") from err
    try:
        with os.fdopen(fd, "wb") as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp, path)
    except BaseException as err:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(err, OSError) and not isinstance(err, OutputError):
            raise OutputError(f"cannot write {path}: {err.strerror or err}") from err
        raise


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`atomic_output`); returns ``path``."""
    with atomic_output(path) as stream:
        stream.write(data)
    return Path(path)


def write_text(path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically, encoded as ``encoding`` (no newline translation);
    returns ``path``."""
    return write_bytes(path, text.encode(encoding))


def save_npz(path, **arrays: Any) -> Path:
    """``np.savez`` of ``arrays`` to ``path`` (which should end in ``.npz``: nothing is appended),
    atomically; returns ``path``."""
    with atomic_output(path) as stream:
        np.savez(stream, **arrays)
    return Path(path)


def save_figure(fig, path, **kwargs: Any) -> Path:
    """``fig.savefig`` (a matplotlib figure) to ``path`` atomically, in the format named by the
    path's suffix (``.png``, ``.svg``, ``.pdf``, …) unless ``format`` is given; ``kwargs`` go to
    ``savefig``.  Returns ``path``."""
    path = Path(path)
    kwargs.setdefault("format", path.suffix.lstrip(".").lower() or None)
    with atomic_output(path) as stream:
        fig.savefig(stream, **kwargs)
    return path
