"""What ``hhm view`` does, as a library call: load the pair and the source, serve the scene, and
draw until stopped (or render one frame to a PNG with ``screenshot``).

Everything that can fail on the user's input is checked before the browser or the loop
starts: the output path, the browser, the artifact, the CSV, the frame index, the port.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hhm_cli.errors import InputDataError, ViewerError

DEFAULT_SIZE = (1280, 720)


DEFAULT_PORT = 8080
"""The viewer's port for a person's browser; a screenshot run takes any free one."""


@dataclass(frozen=True)
class ViewOptions:
    """``hhm view``'s settings (validated in :func:`view`)."""

    file: Path | None = None
    pair: Path | None = None
    artifact: Path | None = None
    connect: tuple[str, ...] = ()
    name: str = "hand"
    host: str = "127.0.0.1"
    port: int = DEFAULT_PORT
    units: str = "m"
    fps: float = 60.0
    rate_hz: float = 60.0
    play: bool = False
    once: bool = False
    screenshot: Path | None = None
    frame: int = 0
    size: tuple[int, int] = DEFAULT_SIZE
    hide: tuple[str, ...] = ()
    """Layers drawn hidden (:data:`hhm_cli.view.viewer.LAYERS`); the panel shows them again."""
    tls: object = None
    """:class:`~hhm_cli.io.security.TlsOptions` for a service on a ``tls/`` endpoint."""


@dataclass(frozen=True)
class ViewReport:
    """What a view session did."""

    url: str
    scene_nodes: int
    keep_up: str | None = None
    """Frames shown against frames due (playing or live)."""
    screenshot: Path | None = None


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputDataError(f"--size '{text}': expected WIDTHxHEIGHT, e.g. 1280x720") from None
    if not (64 <= w <= 8192 and 64 <= h <= 8192):
        raise InputDataError(f"--size '{text}': each side from 64 to 8192 pixels")
    return w, h


def _check(options: ViewOptions) -> None:
    if options.file is not None and options.connect:
        raise InputDataError("give a CSV or --connect (a running service), not both")
    if options.once and options.file is None:
        raise InputDataError("--once plays a recording: give a CSV")
    if not 0 <= options.port <= 65535:
        raise InputDataError(f"--port {options.port}: from 0 (any free port) to 65535")


def view(
    options: ViewOptions,
    say: Callable[[str], None],
    stop: threading.Event,
    progress: Callable[[str, float], None] | None = None,
) -> ViewReport:
    """Run one view session; ``say`` gets the lines a person should read (the URL first)."""
    from hhm_cli.atomic import check_writable
    from hhm_cli.view.browser import find_browser

    _check(options)
    if options.screenshot is not None:
        check_writable(options.screenshot)
        find_browser()
    session = live = viewer = None
    try:
        if options.connect:
            from hhm_cli.io.clients import fetch_info
            from hhm_cli.io.security import check_tls_endpoints
            from hhm_cli.io.session import ServiceKeys, open_session, zenoh_config
            from hhm_cli.mapping.mapper import HybridMapper

            check_tls_endpoints(list(options.connect), options.tls, "--connect")
            session = open_session(zenoh_config(connect=list(options.connect), tls=options.tls))
            keys = ServiceKeys.for_name(options.name)
            info = fetch_info(session, keys)
            served = Path(str(info.get("artifact", "")))
            if options.artifact is None and options.pair is None and served.is_file():
                mapper = HybridMapper.from_files(served)
            else:  # the service names a pair, not a file: build or reuse that pair's
                from hhm_cli.io.batch import load_mapper

                mapper = load_mapper(options.artifact, options.pair, progress)
            if mapper.artifact.input_sha256 != info.get("artifact_input_sha256"):
                say(
                    "hhm view: note: the service's artifact was built from other inputs than "
                    "the viewer's; k and the hulls are the viewer's (give --artifact or --pair)"
                )
        else:
            from hhm_cli.io.batch import load_mapper

            mapper = load_mapper(options.artifact, options.pair, progress)
        recording = None
        if options.file is not None:
            from hhm_cli.view.recording import load_recording

            recording = load_recording(options.file, mapper, options.units)
            if not 0 <= options.frame < recording.frames:
                raise InputDataError(
                    f"--frame {options.frame}: {options.file} has {recording.frames} frames "
                    f"(0-{recording.frames - 1})"
                )
        elif options.frame:
            raise InputDataError("--frame picks a row of a recording: give a CSV")
        from hhm_cli.view.viewer import HandViewer

        viewer = HandViewer(
            mapper,
            options.host,
            options.port,
            recording,
            options.fps,
            options.rate_hz,
            hidden=options.hide,
        )
        for note in viewer.notes:
            say(f"hhm view: note: {note}")
        say(f"hhm view: {viewer.url} ({len(viewer.nodes)} scene nodes); Ctrl-C stops")
        if options.screenshot is not None:
            from hhm_cli.view.browser import render, write_png
            from hhm_cli.view.scene import hand_home

            if recording is not None:
                viewer.show(viewer.recorded(options.frame))
            else:
                viewer.show(viewer.posed(hand_home(mapper.master)))
            image = render(viewer.server, *options.size)
            path = write_png(image, options.screenshot)
            return ViewReport(viewer.url, len(viewer.nodes), screenshot=path)
        if options.connect:
            from hhm_cli.view.live import LiveSource

            live = LiveSource(session, keys, info, mapper)
        keep = viewer.run(stop, live, options.play, options.once, options.frame)
        import time

        moving = options.play or options.once or bool(options.connect)
        summary = keep.summary(time.monotonic()) if moving else None
        return ViewReport(viewer.url, len(viewer.nodes), summary)
    finally:
        if viewer is not None:
            viewer.stop()
        if live is not None:
            live.close()
        if session is not None:
            session.close()


__all__ = ["ViewOptions", "ViewReport", "ViewerError", "parse_size", "view"]
