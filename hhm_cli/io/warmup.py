"""A new machine's first mapping: compile the kernels in a second process while the artifact
builds.

Why: on first use numba compiles the build's IK (about 20 s here) and the mapping pipeline
(about 20 s more); one after the other they kept a new user waiting over a minute before the
first mapped frame. The build runs on one core most of the time, so the pipeline compiles on
the other: numba's cache is on disk, and the mapper then loads it.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from collections.abc import Callable
from typing import Any

COMPILE_STAGE = "compiling the mapping kernels (first run on this machine)"
COMPILE_CODE = "from hhm_cli.mapping import pipeline as p; p.compile_kernels()"


class BackgroundCompile:
    """The compile process; :meth:`finish` waits for it, :meth:`stop` ends it early."""

    def __init__(self, command: list[str] | None = None) -> None:
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 (closed in finish or stop)
        self._process = subprocess.Popen(
            command or [sys.executable, "-c", COMPILE_CODE],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=self._log,
        )

    def finish(self) -> str | None:
        """Wait; None if it compiled, else its last error line (the caller compiles itself)."""
        code = self._process.wait()
        self._log.seek(0)
        lines = self._log.read().decode(errors="replace").strip().splitlines()
        self._log.close()
        if code == 0:
            return None
        return lines[-1] if lines else f"exit code {code}"

    def stop(self) -> None:
        if self._process.poll() is None:
            self._process.kill()
            self._process.wait()
        self._log.close()


def with_compile_overlapped(
    build: Callable[[], Any], progress: Callable[[str, float], None] | None
) -> Any:
    """``build()`` with the mapping kernels compiling beside it when they are not cached yet;
    returns what ``build`` returns once both are done."""
    from hhm_cli.mapping.pipeline import kernels_cached

    if kernels_cached():
        return build()
    if progress is not None:
        progress(COMPILE_STAGE, 0.0)
    helper = BackgroundCompile()
    try:
        result = build()
    except BaseException:
        helper.stop()
        raise
    failure = helper.finish()
    if progress is not None:
        if failure is None:
            progress(COMPILE_STAGE, 1.0)
        else:
            progress(f"{COMPILE_STAGE}: the second process failed ({failure}); compiling here", 0.0)
    return result
