"""What native code writes to the process's standard error, collected instead of shown.

Why: parsers and runtimes written in C++ (urdfdom and the MJCF parser under Pinocchio,
MediaPipe's TensorFlow Lite) print to file descriptor 2 directly, past Python's
``sys.stderr``. hhm's promise is one line per problem; so such calls run inside
:func:`native_stderr`, and their own words can go into that line.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile


@contextlib.contextmanager
def native_stderr(lines: list[str]):
    """Collect what native code writes to file descriptor 2 into ``lines`` instead of the
    terminal, for as long as the block runs."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read().decode("utf-8", "replace").splitlines())
