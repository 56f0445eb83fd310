"""The browser view: ``hhm view``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hhm_cli.cli.common import (
    TlsCaOption,
    TlsCertificateOption,
    TlsKeyOption,
    app,
    client_tls,
    or_exit,
    stage_progress,
)


@app.command("view")
def view_cmd(
    file: Annotated[
        Path | None,
        typer.Argument(help="Master joint or keypoint CSV to play (default: joint sliders)."),
    ] = None,
    pair: Annotated[Path | None, typer.Option("--pair", help="Pair file.")] = None,
    artifact: Annotated[Path | None, typer.Option("--artifact", help="Artifact.")] = None,
    connect: Annotated[
        list[str] | None,
        typer.Option("--connect", help="Show a running `hhm serve` at this endpoint."),
    ] = None,
    name: Annotated[str, typer.Option("--name", help="Service name (with --connect).")] = "hand",
    host: Annotated[str, typer.Option("--host", help="Address to serve on.")] = "127.0.0.1",
    port: Annotated[
        int | None,
        typer.Option(
            "--port",
            help="Port (0: any free port; default 8080, and any free port with --screenshot, "
            "which needs no fixed one).",
        ),
    ] = None,
    units: Annotated[str, typer.Option("--units", help="Keypoint CSV unit: m or mm.")] = "m",
    fps: Annotated[float, typer.Option("--fps", help="Display frames per second.")] = 60.0,
    rate: Annotated[float, typer.Option("--rate", help="Recording rows per second.")] = 60.0,
    play: Annotated[bool, typer.Option("--play", help="Start playing (looping).")] = False,
    once: Annotated[
        bool, typer.Option("--once", help="Play the recording once, print frames shown, exit.")
    ] = False,
    screenshot: Annotated[
        Path | None,
        typer.Option("--screenshot", help="Render one frame to this PNG (headless Chromium)."),
    ] = None,
    frame: Annotated[int, typer.Option("--frame", help="Row to show first / to render.")] = 0,
    size: Annotated[str, typer.Option("--size", help="Screenshot size, WxH.")] = "1280x720",
    hide: Annotated[
        list[str] | None,
        typer.Option(
            "--hide",
            help="Start with a layer hidden (repeatable): links, meshes, hulls, scaled, "
            "frames, tips, trails.",
        ),
    ] = None,
    tls_ca: TlsCaOption = None,
    tls_certificate: TlsCertificateOption = None,
    tls_key: TlsKeyOption = None,
) -> None:
    """A live 3-D view of both hands, the hulls and k in the browser (viser)."""
    import signal
    import threading

    from hhm_cli.view.launch import DEFAULT_PORT, ViewOptions, parse_size, view

    options = ViewOptions(
        file=file,
        pair=pair,
        artifact=artifact,
        connect=tuple(connect or ()),
        name=name,
        host=host,
        port=port if port is not None else (0 if screenshot is not None else DEFAULT_PORT),
        units=units,
        fps=fps,
        rate_hz=rate,
        play=play,
        once=once,
        screenshot=screenshot,
        frame=frame,
        size=or_exit(lambda: parse_size(size)),
        hide=tuple(hide or ()),
        tls=client_tls(tls_ca, tls_certificate, tls_key),
    )
    stop = threading.Event()
    if screenshot is None:  # a session ends cleanly on Ctrl-C or SIGTERM; a screenshot unwinds
        for sig in (signal.SIGINT, signal.SIGTERM):  # (browser stopped, no partial PNG)
            signal.signal(sig, lambda *_: stop.set())

    def say(line: str) -> None:
        typer.echo(line, err=True)

    progress, update = stage_progress()
    with progress:
        report = or_exit(lambda: view(options, say, stop, update))
    if report.screenshot is not None:
        typer.echo(str(report.screenshot))
    if report.keep_up is not None:
        typer.echo(f"hhm view: {report.keep_up}", err=True)
