"""The single exception hierarchy of hhm.

Every user mistake (a bad hand file, a stale artifact, a malformed CSV cell) raises a subclass of
:class:`HhmError` whose message is one line naming the file, key, row or field at fault. The CLI
turns any ``HhmError`` into that line on stderr and exit code 2; anything else is a bug and keeps
its traceback.
"""

from __future__ import annotations


class HhmError(Exception):
    """Root of every error hhm raises on purpose. Its message is one line: control characters
    in it (from quoted input) are escaped."""

    def __init__(self, *args: object) -> None:
        super().__init__(*(one_line(a) if isinstance(a, str) else a for a in args))


def one_line(text: str) -> str:
    """``text`` with line breaks and other control characters escaped, so that a message
    quoting user input (a YAML key with a newline, a CSV cell) stays the one line promised."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class HandFileError(HhmError):
    """A hand or pair description file is missing, malformed or inconsistent.

    Args:
        path: The file at fault.
        key: Dotted path of the offending key inside the file (empty for the whole file).
        problem: What is wrong, including the valid choices where there is a finite set.
    """

    def __init__(self, path: object, key: str, problem: str) -> None:
        self.path = str(path)
        self.key = key
        self.problem = problem
        where = f"{self.path}: {key}" if key else self.path
        super().__init__(f"{where}: {problem}")


class KinematicsError(HhmError):
    """A kinematic model cannot be built (e.g. unsupported joint type)."""


class BuildError(HhmError):
    """The offline build cannot proceed (e.g. no thumb-finger pair can touch)."""


class ArtifactError(HhmError):
    """An artifact is missing, truncated, foreign, of another format version or stale."""


class StaleArtifactError(ArtifactError):
    """The artifact was built from other input files than the ones given."""


class InputDataError(HhmError):
    """Joint data (CSV rows, stream messages) is malformed."""


class TransportError(HhmError):
    """The Zenoh service cannot start or a message cannot be coded."""


class RealtimeError(HhmError):
    """The process cannot be given the real-time scheduling it was asked for."""


class OutputError(HhmError):
    """An output file cannot be written (a missing permission, a folder in the way, no space)."""


class ViewerError(HhmError):
    """The viewer cannot serve (its port is taken) or cannot render (no headless browser)."""
