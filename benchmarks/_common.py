"""Helpers shared by the benchmark scripts: timing statistics and a machine line."""

from __future__ import annotations

import os
import platform

import numpy as np


def single_core() -> None:
    """Pin BLAS/OpenMP to one thread (call before importing numpy-heavy modules)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def machine() -> str:
    """One line describing this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    py = platform.python_version()
    return f"{cpu}, {os.cpu_count()} cores, Python {py}, numpy {np.__version__}"


def stats(samples_s: np.ndarray) -> dict[str, float]:
    """Median, p99, mean and max of durations, in milliseconds."""
    ms = np.asarray(samples_s) * 1e3
    return {
        "median_ms": float(np.median(ms)),
        "p99_ms": float(np.percentile(ms, 99)),
        "mean_ms": float(ms.mean()),
        "max_ms": float(ms.max()),
    }
