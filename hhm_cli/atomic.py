"""Files that appear whole or not at all: the one atomic write of hhm.

Every file hhm writes (joint CSVs, artifacts, meshes, figures) goes to a temporary name beside
its target and is renamed over it only once complete. Whatever stops the write (an error, Ctrl-C,
``SIGTERM`` or ``SIGHUP`` via :func:`exit_on_signals`) removes the temporary file, so a reader
never sees half a file and nothing is left behind. :func:`check_writable` runs the same steps
up front, so a long job (a build, a batch map) fails before it starts, not after.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO

from hhm_cli.errors import OutputError

CLEANUP_SIGNALS: tuple[int, ...] = (signal.SIGTERM, signal.SIGHUP)
"""Signals that end a command by raising, so every ``finally`` (temporary files) runs.
SIGINT already raises KeyboardInterrupt; SIGKILL cannot be caught by anyone."""


def _temporary(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def _os_problem(exc: OSError) -> str:
    return exc.strerror.lower() if exc.strerror else str(exc) or type(exc).__name__


def _prepare(path: Path) -> Path:
    """Create the parent folder; refuse a target that is a folder. Returns the temp path."""
    if path.is_dir():
        raise OutputError(f"{path}: is a folder, expected a file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        problem = _os_problem(exc)
        raise OutputError(f"{path}: cannot create the folder {path.parent}: {problem}") from None
    return _temporary(path)


def check_writable(path: str | Path) -> Path:
    """Fail now, with one line, if ``path`` could not be written later.

    Creates the parent folder (as the write itself would) and a temporary file beside the
    target, then removes it.

    Raises:
        OutputError: The folder cannot be created or written, or the target is a folder.
    """
    path = Path(path)
    tmp = _prepare(path)
    try:
        tmp.open("w").close()
    except OSError as exc:
        raise OutputError(f"{path}: cannot write here: {_os_problem(exc)}") from None
    finally:
        tmp.unlink(missing_ok=True)
    return path


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it over ``path`` when the block ends
    normally, remove it when anything (an exception, a signal) ends the block early.

    Raises:
        OutputError: The file cannot be created or renamed (permissions, a full disk).
    """
    path = Path(path)
    tmp = _prepare(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {_os_problem(exc)}") from None
    finally:
        tmp.unlink(missing_ok=True)


@contextmanager
def atomic_text(path: str | Path) -> Iterator[TextIO]:
    """:func:`atomic_path` for a UTF-8 text file with ``\\n`` line ends."""
    with atomic_path(path) as tmp:
        try:
            fh = tmp.open("w", encoding="utf-8", newline="")
        except OSError as exc:
            raise OutputError(f"{path}: cannot write here: {_os_problem(exc)}") from None
        with fh:
            yield fh


def save_figure(fig: object, path: str | Path, dpi: int) -> Path:
    """Save a matplotlib figure as PNG atomically (the format named, since the temporary
    file's suffix is not the target's)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)  # type: ignore[attr-defined]
    return Path(path)


def _raise_exit(signum: int, _frame: object) -> None:
    raise SystemExit(128 + signum)


def exit_on_signals() -> None:
    """Make ``SIGTERM`` and ``SIGHUP`` raise ``SystemExit(128 + signal)`` in the main thread,
    so that a command stopped by them unwinds (temporary files removed) and exits with the
    shell's conventional code. Commands with their own handling (``serve``) override it."""
    for sig in CLEANUP_SIGNALS:
        signal.signal(sig, _raise_exit)
