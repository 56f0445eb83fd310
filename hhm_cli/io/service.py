"""Live mapping over Eclipse Zenoh: the ``hhm serve`` service and its ``send``/``echo`` tools.

The service opens an embedded Zenoh peer (no router needed; loopback by default, multicast
scouting off unless asked), subscribes to the master joints and publishes the mapped slave
joints. Zenoh stamps each frame as it arrives (the session's own clock) and puts it in a
channel; one worker thread takes every frame waiting there, decodes and validates it, and
maps, oldest waiting frame first. No Python runs on Zenoh's threads, so the network never
waits for the interpreter and the worker never for a callback (why: docs/benchmarks.md, the
live service). The latest master frame wins once the service is behind: a waiting frame
is dropped (counted as stale) when a newer one waits too and it has waited ``max_lag_s`` (by
default 2 ms or two input periods, whichever is longer; 0 keeps only the newest), so lag never
grows past that. Frames that reach the
service bunched together by the network or the scheduler, a few tenths of a millisecond apart,
are all mapped instead of all but one lost. Bad input never stops the service:
each kind of rejection is counted, logged at most once a second, and nothing is published for
it; the output is within the slave limits by construction of the mapper.

Keys (``<name>`` defaults to ``hand``)::

    hhm/<name>/master/joints   subscribed   master frames (binary, json or jointstate)
    hhm/<name>/slave/joints    published    slave frames, the input's seq and stamp
    hhm/<name>/info            queryable    JSON: version, artifact, joint names, pairs, counters
    hhm/<name>/alive           liveliness token while the service runs
    hhm/<name>/status          published    JSON once a second: rates, counters, latency, state
"""

from __future__ import annotations

import gc
import json
import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import zenoh

from hhm_cli import __version__
from hhm_cli.errors import InputDataError, RealtimeError, TransportError
from hhm_cli.fitting.layouts import LAYOUTS, UNITS
from hhm_cli.fitting.tracking import Smoothing
from hhm_cli.io.codecs import (
    ENCODINGS,
    ZENOH_ENCODING,
    DecodeError,
    JointMessage,
    arrange,
    decode,
    encode,
    encoding_of,
)
from hhm_cli.io.keypoint_codecs import (
    KEYPOINT_FORMS,
    KEYPOINT_ZENOH_ENCODING,
    KeypointMessage,
    decode_keypoints,
)
from hhm_cli.io.realtime import (
    check_priority,
    freeze_heap,
    realtime_priority,
    set_realtime_priority,
)
from hhm_cli.io.session import (
    DEFAULT_ENDPOINT,
    SERVICE_LISTEN_DEFAULT,
    ServiceKeys,
    first_line,
    open_session,
    zenoh_config,
)
from hhm_cli.io.statistics import (
    Counters,
    RateMeter,
)
from hhm_cli.mapping.mapper import HybridMapper

STALE_AFTER_S = 1.0

REORDER_WINDOW = 8
"""A seq fewer than this many behind the last accepted one is a late frame (rejected as out
of order); further behind, or seq 0 (where every sender starts), it starts a new stream: a
restarted sender. Over one publisher on TCP frames do not overtake each other, so a late frame
only comes from a second path or publisher, and then only a few frames late."""

REORDER_WINDOW_NS = 100_000_000
"""The same for streams ordered by stamp alone (JointState carries no seq): 100 ms."""

DEFAULT_MAX_LAG_S = 2e-3

LAG_PERIODS = 2.0
"""With the default allowance, a frame may also wait this many input periods: at 1 kHz that is
the same 2 ms; at 100 Hz a worker held up for one frame time (this 2-core machine stalls a
thread for 10 ms now and then) does not drop a frame, and lag still stays within two frames."""

PERIOD_RATE = 0.05

INPUT_KINDS: tuple[str, ...] = ("joints", "keypoints")

MAX_WAITING = 64  # a hard bound on waiting frames, whatever the input rate

DEFAULT_BUSY_WAIT_S = 2e-3
"""The worker polls this long after each frame before it sleeps: at 500 Hz and more it
never sleeps while a stream runs; with no input it sleeps."""

MAX_BUSY_WAIT_S = 0.1

CHANNEL_CAPACITY = 16_384
"""Frames Zenoh holds for the worker (a ring: beyond this the oldest go, which only a flood
of 16 s at 1 kHz reaches; the worker takes them all before each frame it maps)."""

LATENCY_WINDOW = 2_000
"""The status's latency percentiles are over this many latest frames."""

CLOCK_MARKS = 256

LATENCY_BIN_S = 1e-5

LATENCY_BINS = 2_000
"""The whole-run histogram of the latency the service adds: 10 µs bins up to 20 ms, and one
for longer."""


class MappingService:
    """The live mapper: Zenoh in, :class:`HybridMapper` in the middle, Zenoh out."""

    def __init__(
        self,
        mapper: HybridMapper,
        artifact_path: str,
        name: str = "hand",
        listen: Sequence[str] = (DEFAULT_ENDPOINT,),
        connect: Sequence[str] = (),
        config_file: str | Path | None = None,
        output_encoding: str = "binary",
        multicast: bool = False,
        log: Callable[[str], None] | None = None,
        realtime_priority: int | None = None,
        freeze_gc: bool = True,
        max_lag_s: float | None = None,
        actuated_only: bool = False,
        input_kind: str = "joints",
        keypoint_units: str = "m",
        smoothing: Smoothing | None = None,
        fit_options=None,
        busy_wait_s: float | None = None,
        ros2=None,
        tls=None,
        allow_publishers: Sequence[str] = (),
        insecure: bool = False,
    ) -> None:
        """Configure the service; nothing opens until :meth:`start`.

        Args:
            max_lag_s: How long a frame may wait while a newer one waits too before it is
                dropped as stale; 0 keeps only the newest (strict latest wins). It bounds the
                lag a backlog can add. None (the default): :data:`DEFAULT_MAX_LAG_S` or
                :data:`LAG_PERIODS` input periods, whichever is longer, so that the allowance
                is the same number of frames at 100 Hz as at 1 kHz.
            realtime_priority: Run the process's threads under ``SCHED_FIFO`` at this
                priority (:mod:`hhm_cli.io.realtime` says why); None leaves scheduling alone.
            freeze_gc: Freeze the heap once started, so that a full garbage collection
                (37 ms here) cannot stall the stream.
            actuated_only: Publish the slave's independent joints only, not the followers
                of its couplings too.
            input_kind: ``joints`` (master joints on ``hhm/<name>/master/joints``) or
                ``keypoints`` (hand-tracking keypoints on ``hhm/<name>/master/keypoints``,
                fitted to the master hand frame by frame, warm-started, before the mapping).
            keypoint_units: The unit keypoint messages carry (``m`` or ``mm``).
            smoothing: The keypoint fit's smoothing of noisy trackers (None: off); its time
                step comes from the messages' stamps (the rate's period where a message
                has none).
            busy_wait_s: After each frame, how long the worker polls for the next one
                before it sleeps until Zenoh wakes it (0: sleep at once). Polling costs
                CPU (a whole core while frames come more often than this) and buys the
                latency of a thread that never sleeps: on this machine it halves the
                latency the service adds (docs/benchmarks.md). None (the default):
                :data:`DEFAULT_BUSY_WAIT_S`, or 0 under ``realtime_priority``, where a
                polling thread keeps from its core every thread it should yield to (a 60 s
                run at 1 kHz dropped 125 frames).
            tls: :class:`~hhm_cli.io.security.TlsOptions` for ``tls/`` endpoints; with its
                ``ca`` (the client CA), mutual TLS.
            allow_publishers: Certificate common names that may publish the master input
                (Zenoh's access control; needs mutual TLS). Empty: any connected peer.
            insecure: Allow a plain (unencrypted, unauthenticated) listen beyond loopback.
            ros2: A :class:`~hhm_cli.io.ros2.Ros2Options`: also publish each frame as an
                rmw_zenoh node would (``--ros2-output``), and/or take the master input from a
                ROS 2 topic instead of ``hhm/<name>/master/*`` (``--ros2-input``).
        """
        if output_encoding not in ENCODINGS:
            raise TransportError(
                f"unknown encoding '{output_encoding}' (valid: {', '.join(ENCODINGS)})"
            )
        if realtime_priority is not None:
            check_priority(realtime_priority)
        if input_kind not in INPUT_KINDS:
            raise TransportError(f"unknown input '{input_kind}' (valid: {', '.join(INPUT_KINDS)})")
        if keypoint_units not in UNITS:
            raise TransportError(f"unknown unit '{keypoint_units}' (valid: {', '.join(UNITS)})")
        self.input_kind = input_kind
        self.keypoint_units = keypoint_units
        self._fitters: dict = {}
        if input_kind == "keypoints":
            from hhm_cli.fitting.fit import FitOptions, KeypointFitter

            fit = fit_options if fit_options is not None else FitOptions()
            regions = mapper.master_contact_regions()
            self._fitters = {
                name: KeypointFitter(
                    mapper.master, layout, UNITS[keypoint_units], smoothing, fit, regions
                )
                for name, layout in LAYOUTS.items()
            }
        self._lag_periods = LAG_PERIODS if max_lag_s is None else 0.0
        max_lag_s = DEFAULT_MAX_LAG_S if max_lag_s is None else max_lag_s
        if not 0.0 <= max_lag_s <= 1.0:
            raise TransportError(f"max lag {max_lag_s * 1e3:g} ms is out of range (valid: 0-1000)")
        self.max_lag_s = max_lag_s
        if busy_wait_s is None:
            busy_wait_s = DEFAULT_BUSY_WAIT_S if realtime_priority is None else 0.0
        if not 0.0 <= busy_wait_s <= MAX_BUSY_WAIT_S:
            raise TransportError(
                f"busy wait {busy_wait_s * 1e3:g} ms is out of range "
                f"(valid: 0-{MAX_BUSY_WAIT_S * 1e3:g})"
            )
        self.busy_wait_s = busy_wait_s
        self._period_s = 0.0
        """The input period, followed at PERIOD_RATE (0 until two frames have arrived)."""
        self.actuated_only = actuated_only
        self.output_names = mapper.output_joint_names(actuated_only)
        self.realtime_priority = realtime_priority
        self.freeze_gc = freeze_gc
        self.mapper = mapper
        self.artifact_path = artifact_path
        self.keys = ServiceKeys.for_name(name)
        self.output_encoding = output_encoding
        self.ros2 = None
        if ros2 is not None:
            from hhm_cli.io.ros2 import Ros2Endpoint, node_name_for

            if ros2.input_topic is not None and keypoint_units != "m":
                raise TransportError(
                    "ROS 2 messages are in metres (REP 103): --units applies to hhm's own "
                    "keypoint key, not to --ros2-input"
                )
            self.ros2 = Ros2Endpoint(
                ros2,
                node_name_for(name),
                input_kind,
                self.output_names,
                mapper.master_joint_names,
                mapper.slave.hand.name,
            )
        if not listen and config_file is None:
            # Zenoh's own default would listen on every interface (tcp/[::]:0): a service
            # that only connects out (to a router) listens on loopback alone, for this
            # machine's peers; others reach it through the router
            listen = (SERVICE_LISTEN_DEFAULT,)
        self._conf = zenoh_config(listen, connect, config_file, multicast, tls)
        self.tls = tls
        self.allowed_publishers = tuple(allow_publishers)
        self._secure(insecure)
        # Zenoh then stamps each frame with this session's clock as it arrives, before it
        # waits in the channel: how long a frame has waited is known without a callback.
        self._conf.insert_json5("timestamping/enabled", "true")
        self._log = log or (lambda text: print(text, file=sys.stderr, flush=True))
        self.counters = Counters()
        self._waiting: deque[tuple[JointMessage, float, int]] = deque()
        """(frame, arrival time, stream number), the worker's alone: the worker resets the
        IK's warm start when the stream number changes, so one sender's state never seeds
        another's frames."""
        self._zid = ""
        """This session's Zenoh id: a frame stamped by it was stamped on arrival here."""
        self._latency_hist = [0] * (LATENCY_BINS + 1)
        self._latency_max_s = 0.0
        self._stream = 0
        self._stop = threading.Event()
        self._last_seq: int | None = None
        self._last_stamp: int | None = None
        self._last_input_t: float | None = None
        self._latency_ring_s = np.zeros(LATENCY_WINDOW)
        """The latest LATENCY_WINDOW added latencies (status), written in turn."""
        self._rates = RateMeter()
        self._clock_marks: deque[tuple[float, float]] = deque(maxlen=CLOCK_MARKS)
        """(monotonic, the worker thread's CPU time) as the worker passes its checkpoints:
        how much of a dropped frame's wait the worker spent running."""
        self._last_log: dict[str, float] = {}
        self._last_mapping_failed = False
        self._session: zenoh.Session | None = None
        self._threads: list[threading.Thread] = []

    def _secure(self, insecure: bool) -> None:
        """Refuse an open plain listen, and set Zenoh's access control for
        ``allowed_publishers`` (hhm_cli.io.security says why and how)."""
        from hhm_cli.io.security import access_control, check_service

        check_service(self._conf, self.tls, self.allowed_publishers, insecure)
        if not self.allowed_publishers:
            return
        drive = [self.keys.master, self.keys.keypoints]
        observe = [f"{self.keys.info.rsplit('/', 1)[0]}/**", "@ros2_lv/**"]
        if self.ros2 is not None and self.ros2.input is not None:
            drive.append(self.ros2.input.any_type_key)
        if self.ros2 is not None and self.ros2.output is not None:
            observe.append(self.ros2.output.key)
        rules = access_control(drive, observe, self.allowed_publishers)
        self._conf.insert_json5("access_control", json.dumps(rules))

    def peers(self) -> dict | None:
        """Under access control (None without): the connected peers with their certificate
        names and whether they may drive, and the connections since start of identities
        that may not (Zenoh drops their master samples without a word: these are what can
        be counted)."""
        if not self.allowed_publishers or self._session is None:
            return None
        from hhm_cli.io.security import link_identity, peer_identities

        events = getattr(self, "_link_events", None)
        while events is not None and (event := events.handler.try_recv()) is not None:
            name = link_identity(event.link)
            if str(event.kind).upper().endswith("PUT") and name not in self.allowed_publishers:
                self._refused_connections += 1
                self._refused_names.add(name or "(no certificate name)")
        peers = peer_identities(self._session, self.allowed_publishers)
        return {
            "peers": peers,
            "refused_peers": sum(not p["may_drive"] for p in peers),
            "refused_connections": self._refused_connections,
            "refused_identities": sorted(self._refused_names),
        }

    # ----------------------------------------------------------------- lifecycle

    def _warm_codecs(self) -> None:
        """Run every codec once before the first frame: the jointstate one builds the rosbags
        type store on first use (about 0.1 s), which would otherwise stall the first frames
        into stale drops. The output encoding must work; an input encoding that cannot
        (rosbags missing) is said once here and rejected per message later."""
        sample = JointMessage(0, 0, np.zeros(len(self.output_names)), self.output_names)
        decode(encode(sample, self.output_encoding), self.output_encoding)
        for form in ENCODINGS:
            try:
                decode(encode(sample, form), form)
            except TransportError as exc:
                self._log(f"hhm serve: {form} input unavailable: {exc}")
        for fitter in self._fitters.values():  # compile (or load) the fit before frame 0
            fitter.warm_up()

    def start(self) -> None:
        """Open the session and declare everything; returns once the service is ready."""
        self._warm_codecs()
        if self.realtime_priority is not None:  # the session's threads inherit the policy
            set_realtime_priority(self.realtime_priority)
        session = open_session(self._conf)
        self._session = session
        try:
            self._publisher = session.declare_publisher(
                self.keys.slave, encoding=zenoh.Encoding(ZENOH_ENCODING[self.output_encoding])
            )
            self._status_pub = session.declare_publisher(
                self.keys.status, encoding=zenoh.Encoding.APPLICATION_JSON
            )
            channel = zenoh.handlers.RingChannel(CHANNEL_CAPACITY)
            ros2_input = self.ros2 is not None and self.ros2.input is not None
            if self.ros2 is not None:
                self._subscriber = self.ros2.open(session, channel if ros2_input else None)
            if not ros2_input:
                self._subscriber = session.declare_subscriber(self.input_key, channel)
            self._handler = self._subscriber.handler
            self._zid = str(session.info.zid())
            self._queryable = session.declare_queryable(self.keys.info, self._on_query)
            self._token = session.liveliness().declare_token(self.keys.alive)
            if self.allowed_publishers:  # who connects, counted in status (peers())
                self._refused_connections, self._refused_names = 0, set()
                self._link_events = session.info.declare_link_events_listener(
                    zenoh.handlers.FifoChannel(1024), history=True
                )
        except zenoh.ZError as exc:
            self.stop()
            raise TransportError(f"cannot declare the service keys: {first_line(exc)}") from None
        for target in (self._work, self._report):
            thread = threading.Thread(target=target, daemon=True)
            thread.start()
            self._threads.append(thread)
        self._worker = self._threads[0]
        if self.realtime_priority is not None:  # threads that existed before the first call
            try:
                set_realtime_priority(self.realtime_priority)
            except RealtimeError:
                self.stop()
                raise
        if self.freeze_gc:
            freeze_heap()

    def stop(self) -> None:
        """Stop the threads and close the session (the queryable's callback otherwise keeps
        the process alive at exit). Undeclaring the subscriber closes its channel, which
        wakes the worker from its wait in Zenoh."""
        self._stop.set()
        subscriber, self._subscriber = getattr(self, "_subscriber", None), None
        if subscriber is not None:
            subscriber.undeclare()
        for thread in self._threads:
            thread.join(timeout=2.0)
        if self._session is not None and not self._session.is_closed():
            self._session.close()

    def routers(self) -> list[str]:
        """The Zenoh routers the session is connected to (rmw_zenohd, for ROS 2)."""
        if self._session is None:
            return []
        return [str(z) for z in self._session.info.routers_zid()]

    @property
    def input_key(self) -> str:
        """The key expression the service takes its master input from."""
        if self.ros2 is not None and self.ros2.input is not None:
            return self.ros2.input.any_type_key
        return self.keys.keypoints if self.input_kind == "keypoints" else self.keys.master

    def working(self) -> bool:
        """Whether the worker still takes frames (False once stopped, or if Zenoh closed the
        input channel under it): ``hhm serve`` exits when it is not."""
        worker = getattr(self, "_worker", None)
        return worker is not None and worker.is_alive()

    # ----------------------------------------------------------------- input

    def _say(self, key: str, text: str) -> None:
        """Log ``text``, at most once a second per ``key`` (a flood stays readable)."""
        now = time.monotonic()
        if now - self._last_log.get(key, -10.0) >= 1.0:
            self._last_log[key] = now
            self._log(text)

    def _reject(self, kind: str, problem: str) -> None:
        self.counters.rejected[kind] = self.counters.rejected.get(kind, 0) + 1
        total = self.counters.rejected[kind]
        self._say(kind, f"hhm serve: rejected ({total} so far): {problem}")

    def _take(self, sample: zenoh.Sample, arrived: float | None = None) -> None:
        """Take one frame from Zenoh's channel into the waiting line (worker thread);
        ``arrived``: its :meth:`_arrival_of`, when the caller has it already."""
        try:
            self._accept(sample, self._arrival_of(sample) if arrived is None else arrived)
        except Exception as exc:  # a bug here must not stop the service: counted, logged
            self.counters.internal_errors += 1
            self._say("internal", f"hhm serve: internal error on input: {exc!r}")

    def _arrival_of(self, sample: zenoh.Sample) -> float:
        """When ``sample`` reached this process, on the monotonic clock.

        Zenoh stamped it on arrival with this session's clock (the Unix epoch's, like
        :func:`time.time_ns`) unless the sender had stamped it already; a stamp from
        another clock says nothing of the wait here, so then the time it is taken counts."""
        now = time.monotonic()
        stamp = sample.timestamp
        if stamp is None or str(stamp.get_id()) != self._zid:
            return now
        waited = (time.time_ns() - stamp.get_time_as_ntp64().as_nanos()) * 1e-9
        return now - min(max(waited, 0.0), STALE_AFTER_S)  # a clock step: bounded, not fatal

    def _accept(self, sample: zenoh.Sample, now: float) -> None:
        self.counters.received += 1
        try:
            if self.ros2 is not None and self.ros2.subscription is not None:
                message, gid = self.ros2.read(sample)
                if isinstance(message, KeypointMessage):
                    position = message
                else:
                    position = arrange(message, self.mapper.master_joint_names)
                if self.ros2.new_publisher(gid):  # another node: its own sequence numbers
                    self._restart("a new ROS 2 publisher")
                    self._last_seq = self._last_stamp = None
            elif self.input_kind == "keypoints":
                form = encoding_of(str(sample.encoding))
                if form not in KEYPOINT_FORMS:
                    raise DecodeError(
                        "unknown-encoding",
                        f"'{sample.encoding}' for keypoints (accepted: "
                        f"{', '.join(KEYPOINT_ZENOH_ENCODING.values())})",
                    )
                message = decode_keypoints(bytes(sample.payload.to_bytes()), form)
                position = message
            else:
                form = encoding_of(str(sample.encoding))
                message = decode(bytes(sample.payload.to_bytes()), form)
                position = arrange(message, self.mapper.master_joint_names)
        except DecodeError as exc:
            self._reject(exc.kind, str(exc))
            return
        except TransportError as exc:  # a codec this install lacks (jointstate, no rosbags)
            self._reject("encoding-unavailable", str(exc))
            return
        if not self._in_order(message, now):
            return
        if self._last_input_t is not None and now - self._last_input_t <= STALE_AFTER_S:
            dt = now - self._last_input_t
            self._period_s = (
                dt
                if self._period_s == 0.0
                else (self._period_s + PERIOD_RATE * (dt - self._period_s))
            )
        self._last_input_t = now
        if isinstance(position, KeypointMessage):
            frame = position
        else:
            frame = JointMessage(message.seq, message.stamp_ns, position)
        self._waiting.append((frame, now, self._stream))
        self._drop_stale(now)

    def _in_order(self, message: JointMessage, now: float) -> bool:
        """Order check (worker thread): True to accept. A frame behind the last accepted one is
        late, and rejected, only while the stream is live, within the reorder window and not
        seq 0; otherwise it starts a new stream (a restarted sender). So no value of seq or
        stamp can mute the service: the most it can cost is ``REORDER_WINDOW`` frames."""
        seq = message.seq if message.seq >= 0 else None
        live = self._last_input_t is not None and now - self._last_input_t <= STALE_AFTER_S
        if seq is not None and self._last_seq is not None:
            behind = self._last_seq - seq
            if behind >= 0 and live and behind < REORDER_WINDOW and seq != 0:
                self._reject("out-of-order", f"seq {seq} after {self._last_seq}")
                return False
            if behind >= 0:
                self._restart(f"seq {seq} after {self._last_seq}")
            elif seq > self._last_seq + 1:
                self.counters.sequence_gaps += 1
        elif seq is None and self._last_stamp is not None:
            behind_ns = self._last_stamp - message.stamp_ns
            if behind_ns >= 0 and live and behind_ns < REORDER_WINDOW_NS:
                self._reject("out-of-order", f"stamp {message.stamp_ns} after {self._last_stamp}")
                return False
            if behind_ns >= 0:
                self._restart(f"stamp {message.stamp_ns} after {self._last_stamp}")
        self._last_seq = seq
        self._last_stamp = message.stamp_ns
        return True

    def _restart(self, why: str) -> None:
        self.counters.stream_restarts += 1
        self._stream += 1
        self._say("restart", f"hhm serve: new input stream ({why})")

    def _drop_stale(self, now: float) -> None:
        """Drop waiting frames a newer one has made stale (worker thread)."""
        waiting = self._waiting
        allowance = max(self.max_lag_s, self._lag_periods * self._period_s)
        while len(waiting) > 1 and (now - waiting[0][1] >= allowance or len(waiting) > MAX_WAITING):
            arrived = waiting.popleft()[1]
            self.counters.dropped_stale += 1
            if self._cpu_share(arrived) < 0.5:
                self.counters.dropped_off_cpu += 1

    def _mark(self) -> None:
        """A checkpoint of the worker's wall and CPU clocks (worker thread)."""
        self._clock_marks.append((time.monotonic(), time.thread_time()))

    def _cpu_share(self, since: float) -> float:
        """The share of the time the worker thread was running, from ``since`` (widened back
        to the checkpoint at or before it: the worker passes one each frame, so by at most a
        frame's time) to this moment; 1 when no checkpoint is that old. Both clocks are read
        now: the span ends where the CPU time is read, not at the arrival of the frame that
        made this one stale (a drop decided after a backlog used to set the CPU time since
        then against a shorter span, and call a slept wait a busy one)."""
        marks = self._clock_marks
        present, cpu_now = time.monotonic(), time.thread_time()
        for wall, cpu in reversed(marks):
            if wall <= since:
                span = present - wall
                return 1.0 if span <= 0.0 else (cpu_now - cpu) / span
        return 1.0

    def _next_frame(self) -> tuple[JointMessage, float, int] | None:
        """The oldest frame still worth mapping, after taking every frame Zenoh holds; waits
        in Zenoh (no Python running) while there is none. None once the service stops."""
        try:
            while not self._stop.is_set():
                self._take_all(block=not self._waiting)
                if self._waiting:
                    self._drop_stale(time.monotonic())  # frames that aged while we mapped
                    return self._waiting.popleft()
        except zenoh.ZError:  # the channel closed: stop() undeclared the subscriber
            if not self._stop.is_set():
                self.counters.internal_errors += 1
                self._log("hhm serve: the input channel closed; the service stops")
        return None

    def _take_all(self, block: bool) -> None:
        """Take every frame waiting in Zenoh's channel; with ``block``, first wait for one:
        polling for up to ``busy_wait_s``, then asleep in Zenoh."""
        handler = self._handler
        self._mark()
        sample = handler.try_recv()
        if sample is None and block:
            if self.busy_wait_s > 0:
                # Poll, giving the core to any thread that wants it, before sleeping in
                # Zenoh: a thread woken from sleep on this VM starts late and runs slow.
                until = time.monotonic() + self.busy_wait_s
                while sample is None and time.monotonic() < until:
                    os.sched_yield()
                    sample = handler.try_recv()
            if sample is None:
                sample = handler.recv()
                # asleep until now, which is not the worker held off its core: only the time
                # since the frame's arrival is (a late wake-up)
                arrived = self._arrival_of(sample)
                self._clock_marks.append((arrived, time.thread_time()))
                self._take(sample, arrived)
                sample = handler.try_recv()
        while sample is not None:
            self._take(sample)
            sample = handler.try_recv()

    def _work(self) -> None:
        names = self.output_names
        stream = 0
        while True:
            taken = self._next_frame()
            if taken is None:
                return
            message, received_t, frame_stream = taken
            if frame_stream != stream:
                self.mapper.reset()
                for fitter in self._fitters.values():
                    fitter.reset()
                stream = frame_stream
            if isinstance(message, KeypointMessage):
                try:
                    stamp = message.stamp_ns * 1e-9 if message.stamp_ns > 0 else None
                    fitted = self._fitters[message.layout.name].fit(message.points, time_s=stamp)
                except InputDataError as exc:  # a lost keypoint, a flat palm: this frame only
                    self._reject("bad-keypoints", f"seq {message.seq}: {exc}")
                    continue
                q_master = fitted.q
            else:
                fitted = None
                q_master = message.position
            try:
                frame = self.mapper.map(q_master)  # counts the joints past the model limits
                if fitted is not None:
                    self.mapper.counters.record_fitted(
                        fitted.excursions, frame.master_out_of_limits
                    )
                q_out = self.mapper.output_joints(frame.q_slave, self.actuated_only)
                out = JointMessage(message.seq, message.stamp_ns, q_out, names)
                self._publisher.put(encode(out, self.output_encoding))
                if self.ros2 is not None and self.ros2.publisher is not None:
                    self.ros2.publish(q_out, message.stamp_ns)
            except Exception as exc:  # never fall over mid-stream: counted as what it is
                self.counters.mapping_failed += 1
                self._last_mapping_failed = True
                self.mapper.reset()  # the next frame starts fresh, not from a failed state
                total = self.counters.mapping_failed
                self._say(
                    "mapping",
                    f"hhm serve: mapping failed ({total} so far) for the frame seq "
                    f"{message.seq} stamp {message.stamp_ns}: {type(exc).__name__}: {exc}",
                )
                continue
            self._last_mapping_failed = False
            done = time.monotonic()
            added = done - received_t
            self._latency_ring_s[self.counters.mapped % LATENCY_WINDOW] = added
            self.counters.mapped += 1
            self._latency_hist[min(int(added / LATENCY_BIN_S), LATENCY_BINS)] += 1
            self._latency_max_s = max(self._latency_max_s, added)

    # ----------------------------------------------------------------- health

    def status(self) -> dict:
        """The status document (also published once a second)."""
        now = time.monotonic()
        age = None if self._last_input_t is None else now - self._last_input_t
        if self._last_mapping_failed:
            state = "ERROR"
        elif age is None or age > STALE_AFTER_S:
            state = "STALE"
        else:
            state = "OK"
        lat = self._latency_ring_s[: min(self.counters.mapped, LATENCY_WINDOW)] * 1e3
        in_rate, out_rate = self._rates.rates(now, self.counters.received, self.counters.mapped)
        return {
            **(self.peers() or {}),
            "state": state,
            "input_rate_hz": in_rate,
            "output_rate_hz": out_rate,
            "frames_mapped": self.counters.mapped,
            "dropped_stale": self.counters.dropped_stale,
            "dropped_off_cpu": self.counters.dropped_off_cpu,
            "rejected": dict(self.counters.rejected),
            "sequence_gaps": self.counters.sequence_gaps,
            "stream_restarts": self.counters.stream_restarts,
            "mapping_failed": self.counters.mapping_failed,
            "internal_errors": self.counters.internal_errors,
            "latency_ms_p50": float(np.percentile(lat, 50)) if lat.size else None,
            "latency_ms_p99": float(np.percentile(lat, 99)) if lat.size else None,
            "last_input_age_s": age,
        }

    def run_latency(self) -> dict:
        """The latency the service added (arrival in Zenoh to published) over every frame it
        mapped since it started, from the 10 µs histogram: each percentile is its bin's upper
        edge, so at most 0.01 ms above the true value."""
        hist = np.array(self._latency_hist)
        total = int(hist.sum())
        if total == 0:
            return {"frames": 0}
        cumulative = np.cumsum(hist)

        def upper_ms(fraction: float) -> float:
            index = int(np.searchsorted(cumulative, fraction * total))
            if index >= LATENCY_BINS:
                return self._latency_max_s * 1e3
            return round((index + 1) * LATENCY_BIN_S * 1e3, 3)

        return {
            "frames": total,
            "p50_ms": upper_ms(0.50),
            "p99_ms": upper_ms(0.99),
            "p999_ms": upper_ms(0.999),
            "max_ms": self._latency_max_s * 1e3,
        }

    def info(self) -> dict:
        """The info document (the ``hhm/<name>/info`` reply)."""
        artifact = self.mapper.artifact
        return {
            "hhm_version": __version__,
            "artifact": self.artifact_path,
            "artifact_input_sha256": artifact.input_sha256,
            "pair": artifact.pair_name,
            "input": self.input_kind,
            "keypoint_units": self.keypoint_units if self.input_kind == "keypoints" else None,
            "keypoint_layouts": list(self._fitters) or None,
            "master_joint_names": list(self.mapper.master_joint_names),
            "slave_joint_names": list(self.output_names),
            "slave_actuated_joint_names": list(self.mapper.slave_joint_names),
            "pairs": list(self.mapper.pair_fingers),
            "input_encodings": dict(
                KEYPOINT_ZENOH_ENCODING if self.input_kind == "keypoints" else ZENOH_ENCODING
            ),
            "output_encoding": ZENOH_ENCODING[self.output_encoding],
            "keys": self.keys.__dict__,
            "ros2": None if self.ros2 is None else self.ros2.describe(),
            "security": {
                "tls": self.tls is not None,
                "mutual_tls": bool(self.tls is not None and self.tls.mutual),
                "allowed_publishers": list(self.allowed_publishers) or None,
            },
            "counters": self.counters.as_dict(),
            "latency_since_start": self.run_latency(),
            "ik_not_converged": self.mapper.counters.ik_not_converged,
            "master_out_of_limits": self.mapper.counters.frames_out_of_limits,
            "max_lag_ms": self.max_lag_s * 1e3,
            "busy_wait_ms": self.busy_wait_s * 1e3,
            "max_lag_periods": self._lag_periods,
            "input_period_ms": self._period_s * 1e3,
            "process": {
                "realtime_priority": realtime_priority(),
                "gc_frozen_objects": gc.get_freeze_count(),
            },
        }

    def _on_query(self, query: zenoh.Query) -> None:
        query.reply(
            self.keys.info, json.dumps(self.info()), encoding=zenoh.Encoding.APPLICATION_JSON
        )

    def _report(self) -> None:
        """Publish the status once a second until stopped; a failure is logged and retried,
        never the end of the thread (status is how operators see the service)."""
        while not self._stop.wait(1.0):
            try:
                self._status_pub.put(json.dumps(self.status()))
            except Exception as exc:
                if self._stop.is_set():
                    return
                self.counters.internal_errors += 1
                self._say("status", f"hhm serve: status not published: {exc!r}")
