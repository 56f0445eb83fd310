"""What every command shares: the typer apps, the option types, and the one rule that turns
a user mistake (an :class:`~hhm_cli.errors.HhmError`) into one line on stderr and exit code 2.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, TypeVar

import typer

from hhm_cli import __version__
from hhm_cli.errors import HhmError, one_line

app = typer.Typer(
    name="hhm",
    help="Hybrid joint-Cartesian hand mapping (Meattini et al., RA-L 2021).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

hand_app = typer.Typer(help="Inspect hand description files.", no_args_is_help=True)

app.add_typer(hand_app, name="hand")

pair_app = typer.Typer(help="Inspect master-slave pair files.", no_args_is_help=True)

app.add_typer(pair_app, name="pair")

T = TypeVar("T")

SmoothOption = Annotated[
    float,
    typer.Option(
        "--smooth",
        metavar="MM",
        help="Keypoint fit: filter noisy keypoints, whose noise per coordinate is MM "
        "(0: each frame on its own, the default; docs/keypoints.md).",
    ),
]

SmoothAccelOption = Annotated[
    float | None,
    typer.Option(
        "--smooth-accel",
        help="With --smooth: the joints' unpredicted acceleration in rad/s^2 (default 10).",
    ),
]

RateOption = Annotated[
    float | None,
    typer.Option(
        "--rate",
        help="With --smooth: the frame rate of the keypoints in Hz (default 30; live "
        "messages use their stamps).",
    ),
]

TouchOption = Annotated[
    bool,
    typer.Option(
        "--touch/--no-touch",
        help="With --smooth: fit thumb and finger tips that the keypoints show touching as "
        "touching (default on).",
    ),
]

"""The keypoint fit's smoothing, the same options for fit, map and serve."""

FitOption = Annotated[
    str,
    typer.Option(
        "--fit",
        help="Keypoint fit: person (a tracked person's hand shape on the master's proportions, "
        "contacts kept, a real hand's ranges; the default), contact (the same, with a contact "
        "moved into the pair's master hull, where the mapping transfers it; map and serve) or "
        "exact (the keypoints' positions within the model's limits: keypoints made by the "
        "master itself; docs/keypoints.md).",
    ),
]

HandOption = Annotated[
    str,
    typer.Option(
        "--hand",
        help="Keypoint fit: the side of the tracked hand, right or left (a left hand is "
        "mirrored onto the right master: its output drives a left robot hand that mirrors "
        "the right one).",
    ),
]

TlsCaOption = Annotated[
    Path | None,
    typer.Option("--tls-ca", help="Trust the service's certificate from this CA (PEM)."),
]

TlsCertificateOption = Annotated[
    Path | None,
    typer.Option("--tls-certificate", help="This side's TLS certificate (PEM; with --tls-key)."),
]

TlsKeyOption = Annotated[
    Path | None, typer.Option("--tls-key", help="The private key of --tls-certificate (PEM).")
]

RosDomainOption = Annotated[
    int | None,
    typer.Option("--ros-domain-id", help="ROS 2 domain (0-232; default: ROS_DOMAIN_ID, else 0)."),
]


def or_exit(fn: Callable[[], T]) -> T:
    """Call ``fn``; turn a user mistake into one line on stderr and exit 2."""
    try:
        return fn()
    except HhmError as exc:
        exit_with(exc)


def exit_with(exc: HhmError) -> None:
    typer.echo(f"hhm: error: {one_line(str(exc))}", err=True)
    raise typer.Exit(2) from None


def _version(value: bool) -> None:
    if value:
        typer.echo(f"hhm {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Hybrid joint-Cartesian hand mapping."""


def assignments(values: list[str] | None, option: str) -> dict[str, str]:
    """``["a=b", ...]`` -> ``{a: b}``; a malformed one is a user mistake (one line, exit 2)."""
    out: dict[str, str] = {}
    for item in values or []:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise HhmError(f"{option} {item}: expected NAME=VALUE")
        out[key.strip()] = value.strip()
    return out


class StageProgress:
    """Progress on stderr, one entry per stage, shown only once a stage reports: rich bars on
    a terminal; otherwise (a log, CI, a pipe) plain lines as each stage passes a quarter, so
    that progress arrives while it happens, not all at once at the end."""

    def __init__(self, stream=None) -> None:
        self._stream = stream or sys.stderr
        self._live = self._stream.isatty()
        self._progress = None
        self._tasks: dict[str, int] = {}
        self._quarters: dict[str, int] = {}

    def update(self, stage: str, fraction: float) -> None:
        if not self._live:
            quarter = min(4, int(fraction * 4 + 1e-9))
            if quarter > self._quarters.get(stage, -1):
                self._quarters[stage] = quarter
                print(f"hhm: {stage}: {25 * quarter}%", file=self._stream, flush=True)
            return
        if self._progress is None:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self._progress = Progress(
                TextColumn("{task.description:32s}"),
                BarColumn(),
                TextColumn("{task.percentage:>5.1f}%"),
                TimeElapsedColumn(),
                console=Console(file=self._stream),
            )
            self._progress.start()
        if stage not in self._tasks:
            self._tasks[stage] = self._progress.add_task(stage, total=1.0)
        self._progress.update(self._tasks[stage], completed=fraction)

    def __enter__(self) -> StageProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.stop()


def stage_progress() -> tuple[StageProgress, Callable[[str, float], None]]:
    bars = StageProgress()
    return bars, bars.update


def summary_table(rows) -> str:
    head = f"{'pair':8s} {'side':6s} {'voxels':>8s} {'hull V':>6s} {'volume mm3':>11s} "
    head += f"{'centroid (x, y, z) mm':>26s} {'b':>6s} {'s':>5s}"
    lines = [head, "-" * len(head)]
    for r in rows:
        c = ", ".join(f"{v:7.2f}" for v in r.centroid_mm)
        lines.append(
            f"{r.finger:8s} {r.side:6s} {r.voxels:8d} {r.hull_vertices:6d} "
            f"{r.volume_mm3:11.0f} {c:>26s} {r.b:6.3f} {r.s:5.2f}"
        )
    return "\n".join(lines)


motion_app = typer.Typer(help="Generate master test motions.", no_args_is_help=True)

app.add_typer(motion_app, name="motion")

MasterHandOption = Annotated[
    Path | None, typer.Option("--master", help="Master hand file (default: the seed's).")
]

PairMasterOption = Annotated[
    Path | None,
    typer.Option(
        "--master",
        help="A master hand file in place of the pair's (an operator's, from hhm calibrate): "
        "its own artifact, the pair file unchanged.",
    ),
]

CsvOutputOption = Annotated[
    Path | None, typer.Option("-o", "--output", help="CSV file (default: stdout).")
]

PinchKindOption = Annotated[
    str,
    typer.Option(
        "--kind",
        help="pinch (thumb on one finger tip), tripod (on two neighbouring finger tips, "
        "which meet there) or two (on any two finger tips at once).",
    ),
]

tls_app = typer.Typer(help="Certificates for serving over mutual TLS.", no_args_is_help=True)

app.add_typer(tls_app, name="tls")

evaluate_app = typer.Typer(help="Measure the mapping on generated motions.", no_args_is_help=True)

app.add_typer(evaluate_app, name="evaluate")


def client_session(name: str, connect: list[str] | None, tls=None):
    from hhm_cli.io.security import check_tls_endpoints
    from hhm_cli.io.session import DEFAULT_ENDPOINT, ServiceKeys, open_session, zenoh_config

    endpoints = connect or [DEFAULT_ENDPOINT]
    or_exit(lambda: check_tls_endpoints(endpoints, tls, "--connect"))
    session = or_exit(lambda: open_session(zenoh_config(connect=endpoints, tls=tls)))
    return session, ServiceKeys.for_name(name)


def client_tls(ca: Path | None, certificate: Path | None, key: Path | None):
    """A client's TLS options from its flags (None when none is given)."""
    if ca is None and certificate is None and key is None:
        return None
    from hhm_cli.io.security import TlsOptions

    return or_exit(lambda: TlsOptions(certificate=certificate, key=key, ca=ca))
