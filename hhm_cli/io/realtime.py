"""Process settings for a low-latency service: real-time scheduling and a frozen heap.

Why these two exist (measured, ``docs/serve.md``): on two shared cores the service's own
threads are sometimes not scheduled for 1–3 ms. A packet capture showed the sender putting
every frame on the wire within 0.21 ms while the service's receive callback ran up to 3 ms
later, so frames reached the service bunched (the waiting line of
:mod:`hhm_cli.io.service` absorbs that up to its lag allowance). Under ``SCHED_FIFO`` the
service's threads run as soon as they are woken, so such delays are rarer and shorter.
Separately, a full collection of Python's garbage collector walks the whole heap of numpy,
scipy, numba and zenoh (about 124,000 objects, 37 ms here): one such pause would drop some
thirty frames at 1 kHz.
Freezing the heap once everything is loaded leaves the collector only the objects made later.
"""

from __future__ import annotations

import gc
import os
from pathlib import Path

from hhm_cli.errors import RealtimeError

_TASKS = Path("/proc/self/task")


def check_priority(priority: int) -> None:
    """Raise :class:`RealtimeError` unless ``priority`` is a valid ``SCHED_FIFO`` priority
    here (1–99 on Linux); called when a service is configured, before anything opens."""
    if not hasattr(os, "sched_setscheduler"):
        raise RealtimeError(
            "real-time scheduling needs Linux (os.sched_setscheduler is not available here)"
        )
    low = os.sched_get_priority_min(os.SCHED_FIFO)
    high = os.sched_get_priority_max(os.SCHED_FIFO)
    if not low <= priority <= high:
        raise RealtimeError(f"real-time priority {priority} is out of range (valid: {low}-{high})")


def set_realtime_priority(priority: int) -> int:
    """Run every thread of this process under ``SCHED_FIFO`` at ``priority``.

    Threads started afterwards inherit the policy from the thread that starts them, so call
    this before opening the Zenoh session (its runtime threads then inherit it) and once more
    after (for threads that already existed, such as a runtime started at import).

    Args:
        priority: The ``SCHED_FIFO`` priority (see :func:`check_priority`).

    Returns:
        How many threads were set.

    Raises:
        RealtimeError: Not Linux, the priority is out of range, or the process may not use
            real-time scheduling (it needs root, ``CAP_SYS_NICE`` or an rtprio limit).
    """
    check_priority(priority)
    count = 0
    for task in sorted(_TASKS.iterdir(), key=lambda p: int(p.name)):
        try:
            os.sched_setscheduler(int(task.name), os.SCHED_FIFO, os.sched_param(priority))
        except ProcessLookupError:  # the thread ended between the listing and the call
            continue
        except PermissionError:
            raise RealtimeError(
                f"may not use real-time priority {priority}: not permitted (needs root, "
                f"CAP_SYS_NICE or 'ulimit -r' of at least {priority}); run without "
                "--realtime-priority"
            ) from None
        count += 1
    return count


def realtime_priority() -> int | None:
    """This thread's ``SCHED_FIFO`` priority, or None when it runs under another policy."""
    if not hasattr(os, "sched_getscheduler") or os.sched_getscheduler(0) != os.SCHED_FIFO:
        return None
    return os.sched_getparam(0).sched_priority


def freeze_heap() -> int:
    """Collect once, then move every live object out of the collector's reach.

    Call it when the service has loaded and warmed everything: later collections then walk
    only objects made afterwards (0.01 ms instead of 37 ms here). Objects frozen are never
    collected, which is right for the modules, the artifact and the mapper, which live as
    long as the process.

    Returns:
        How many objects are frozen.
    """
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()
