"""The ``hhm`` command line: a thin typer layer over the library.

Every command parses its options, calls one library function and prints the result. Any
:class:`~hhm_cli.errors.HhmError` becomes one line on stderr and exit code 2.
"""

from __future__ import annotations

import json
import math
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


def _run(fn: Callable[[], T]) -> T:
    """Call ``fn``; turn a user mistake into one line on stderr and exit 2."""
    try:
        return fn()
    except HhmError as exc:
        _fail(exc)


def _fail(exc: HhmError) -> None:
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


@app.command("hands")
def hands_cmd() -> None:
    """List the shipped hand and pair files."""
    from hhm_cli.model.describe import list_shipped

    for item in list_shipped():
        problem = f"  ({item.problem})" if item.problem else ""
        typer.echo(f"{item.kind:7s}  {item.path}{problem}")


@hand_app.command("show")
def hand_show(
    file: Annotated[Path, typer.Argument(help="A hand description file (YAML).")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Fingers, joints, limits, tips at home and the derived {G} axes of a hand."""
    from hhm_cli.model.describe import summarise_hand

    summary = _run(lambda: summarise_hand(file))
    if as_json:
        typer.echo(json.dumps(summary.as_dict(), indent=2))
        return
    typer.echo(f"hand {summary.name}  ({summary.path}, lengths in the file: {summary.length_unit})")
    for f in summary.fingers:
        tip = ", ".join(f"{1000 * v:8.2f}" for v in f.tip_at_home_m)
        typer.echo(f"\n{f.role}  [{f.source}]  tip at home: ({tip}) mm")
        for j in f.joints:
            typer.echo(
                f"  {j.name:14s} [{math.degrees(j.lower_rad):8.2f}, "
                f"{math.degrees(j.upper_rad):8.2f}] deg"
            )
        for c in f.couplings:
            typer.echo(
                f"  {c.follower:14s} = {c.multiplier:+.6g} * {c.driver} "
                f"{math.degrees(c.offset_rad):+.4f} deg  (coupled; own limits "
                f"[{math.degrees(c.follower_lower_rad):.2f}, "
                f"{math.degrees(c.follower_upper_rad):.2f}] deg)"
            )
        typer.echo(f"  {{G}} axes in the hand frame ({f.planes_from}):")
        for label, axis in zip("xyz", f.g_axes_in_hand):
            typer.echo(f"    {label}: ({', '.join(f'{v:+.4f}' for v in axis)})")


def _assignments(values: list[str] | None, option: str) -> dict[str, str]:
    """``["a=b", ...]`` -> ``{a: b}``; a malformed one is a user mistake (one line, exit 2)."""
    out: dict[str, str] = {}
    for item in values or []:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise HhmError(f"{option} {item}: expected NAME=VALUE")
        out[key.strip()] = value.strip()
    return out


@hand_app.command("init")
def hand_init(
    model: Annotated[Path, typer.Argument(help="A URDF or MJCF model file.")],
    tip: Annotated[
        list[str],
        typer.Option("--tip", help="ROLE=FRAME, one per finger (thumb required; repeatable)."),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="The hand file to write.")],
    base: Annotated[
        str | None,
        typer.Option(
            "--base",
            help="Frame the chains start from (default: the deepest link above every tip).",
        ),
    ] = None,
    driver: Annotated[
        list[str] | None,
        typer.Option(
            "--driver",
            help="FOLLOWER=DRIVER for a mimic whose driver the model names wrongly (repeatable).",
        ),
    ] = None,
    name: Annotated[str | None, typer.Option("--name", help="Hand name.")] = None,
) -> None:
    """Write a hand file from a URDF or MJCF: chains, couplings and derived facts as comments."""
    from hhm_cli.atomic import check_writable
    from hhm_cli.model.hand_init import init_hand

    tips = _run(lambda: _assignments(tip, "--tip"))
    drivers = _run(lambda: _assignments(driver, "--driver"))
    _run(lambda: check_writable(output))
    result = _run(lambda: init_hand(model, tips, output, base, drivers, name))
    typer.echo(
        f"wrote {result.path}: {len(result.fingers)} fingers from '{result.base_frame}', "
        f"{result.couplings} coupled joints"
    )


@pair_app.command("init")
def pair_init(
    master: Annotated[
        str, typer.Argument(help="The master hand: a shipped hand's name or a hand file.")
    ],
    slave: Annotated[
        str, typer.Argument(help="The slave hand: a shipped hand's name or a hand file.")
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="The pair file to write.")],
    finger: Annotated[
        list[str] | None,
        typer.Option("--finger", help="SLAVE_ROLE=MASTER_ROLE (default: same roles; repeatable)."),
    ] = None,
    name: Annotated[str | None, typer.Option("--name", help="Pair name.")] = None,
    settings: Annotated[
        str | None,
        typer.Option(
            "--settings",
            help="build: and mapping: sections copied into the pair (comments too) before "
            "the thumb is fitted to its band: a shipped name (default: 'default', the ones "
            "that work on hands nobody tuned for; 'paper': the paper's literal ones) or a "
            "YAML file.",
        ),
    ] = None,
) -> None:
    """Write a pair file whose joint map (eq. 24) is fitted from both hands' kinematics."""
    from hhm_cli.atomic import check_writable
    from hhm_cli.mapping.thumb_fit import init_pair

    fingers = _run(lambda: _assignments(finger, "--finger")) or None
    _run(lambda: check_writable(output))
    progress, update = _progress()
    with progress:
        fit, _ = _run(lambda: init_pair(master, slave, output, fingers, name, update, settings))
    for f in fit.fits:
        typer.echo(
            f"{f.role:7s} <- {f.master_role:7s} fit RMS {f.rms_mm:6.2f} mm, "
            f"largest {f.max_mm:6.2f} mm"
        )
    for note in fit.notes:
        typer.echo(note)
    typer.echo(f"wrote {output}")


@pair_app.command("show")
def pair_show(
    file: Annotated[Path, typer.Argument(help="A pair file (YAML).")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Both hands, the finger correspondence and the joint map (eq. 24) of a pair."""
    from hhm_cli.model.describe import summarise_pair

    summary = _run(lambda: summarise_pair(file))
    if as_json:
        typer.echo(json.dumps(summary.as_dict(), indent=2))
        return
    typer.echo(f"pair {summary.name}: master {summary.master} -> slave {summary.slave}")
    for s_role, m_role in summary.finger_map.items():
        typer.echo(f"  slave {s_role:7s} follows master {m_role}")
    typer.echo("joint map (eq. 24): slave = scale * master + offset")
    for e in summary.joint_map:
        src = e.source or "(held)"
        typer.echo(
            f"  {e.slave_joint:14s} = {e.scale:+.3f} * {src:12s} "
            f"{math.degrees(e.offset_rad):+8.2f} deg"
        )
    b = summary.build
    typer.echo(
        f"build: d = {b['granularity_m'] * 1e3:g} mm, s = {b['scale']:g}, "
        f"tip step {b['tip_step_m'] * 1e3:g} mm, "
        f"master limit margin {math.degrees(b['master_limit_margin_rad']):g} deg"
    )
    m = summary.mapping
    typer.echo(
        f"mapping: transition {m['transition']}, orientation weight "
        f"{m['orientation_weight']:g}, posture weight {m['posture_weight']:g}, "
        f"{m['max_iterations']} iterations, tolerance {m['tolerance_rad']:g} rad, "
        f"pull into slave hull {'on' if m['pull_into_slave_hull'] else 'off'}, "
        f"separation {m['separation']}"
    )


class _Progress:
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

    def __enter__(self) -> _Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.stop()


def _progress() -> tuple[_Progress, Callable[[str, float], None]]:
    bars = _Progress()
    return bars, bars.update


def _summary_table(rows) -> str:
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


@app.command("build")
def build_cmd(
    pair_file: Annotated[
        Path | None, typer.Argument(help="Pair file (default: hands/paradigmatic_ubhand.yaml).")
    ] = None,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Artifact path (default: cache/).")
    ] = None,
    granularity_mm: Annotated[
        float | None, typer.Option("--granularity-mm", help="Voxel size d (eq. 4).")
    ] = None,
    scale: Annotated[
        float | None,
        typer.Option(
            "--scale", help="Hull scale s (eq. 9) of every pair (the file's scale_by_finger too)."
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Rebuild even if up to date.")] = False,
    master: PairMasterOption = None,
) -> None:
    """Precompute the thumb-finger workspaces, hulls and frames into one HDF5 artifact."""
    from hhm_cli.build.builder import ensure_artifact

    progress, update = _progress()
    with progress:
        result = _run(
            lambda: ensure_artifact(
                pair_file,
                output,
                None if granularity_mm is None else granularity_mm / 1000.0,
                scale,
                force,
                update,
                master,
            )
        )
    state = "up to date, reused" if result.reused else f"built in {result.seconds:.1f} s"
    typer.echo(f"artifact {result.path} ({state})")
    typer.echo(_summary_table(result.summary()))
    for finger, why in result.artifact.excluded.items():
        typer.echo(f"left out: thumb-{finger}: {why}")
    for note in result.artifact.notes:
        typer.echo(f"note: {note}")


@app.command("inspect")
def inspect_cmd(
    artifact_path: Annotated[Path, typer.Argument(help="An artifact (.h5).")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Summarise an artifact: parameters, inputs, and per pair voxels, hulls, centroids, b."""
    from dataclasses import asdict

    from hhm_cli.build.artifact import read_artifact
    from hhm_cli.build.builder import summarise
    from hhm_cli.mapping.mapper import inspect_orientation

    artifact = _run(lambda: read_artifact(artifact_path))
    rows = summarise(artifact)
    if as_json:
        doc = {
            "path": str(artifact_path),
            "pair_name": artifact.pair_name,
            "format_version": artifact.format_version,
            "hhm_version": artifact.hhm_version,
            "created_utc": artifact.created_utc,
            "input_sha256": artifact.input_sha256,
            "build_seconds": artifact.build_seconds,
            "params": artifact.params.as_dict(),
            "inputs": [
                {"role": i.role, "path": i.path, "sha256": i.sha256} for i in artifact.inputs
            ],
            "pairs": [asdict(r) for r in rows],
            "excluded": dict(artifact.excluded),
            "notes": list(artifact.notes),
        }
        typer.echo(json.dumps(doc, indent=2))
        return
    p = artifact.params
    typer.echo(
        f"artifact {artifact_path}: pair {artifact.pair_name}, format {artifact.format_version}, "
        f"hhm {artifact.hhm_version}, built {artifact.created_utc} "
        f"in {artifact.build_seconds:.1f} s"
    )
    typer.echo(
        f"d = {p.granularity_m * 1e3:g} mm, s = {p.scale:g}"
        + "".join(f" ({f}: {v:g})" for f, v in p.finger_scales)
        + f", tip step {p.tip_step_m * 1e3:g} mm, "
        f"master sampled within its limits ± {math.degrees(p.master_limit_margin_rad):g} deg "
        f"and its person_limits, inputs sha256 {artifact.input_sha256[:12]}"
    )
    for item in artifact.inputs:
        typer.echo(f"  {item.role:12s} {item.sha256[:12]}  {item.path}")
    typer.echo(_summary_table(rows))
    for finger, why in artifact.excluded.items():
        typer.echo(f"left out: thumb-{finger}: {why}")
    for note in artifact.notes:
        typer.echo(f"note: {note}")
    mismatch, why = _run(lambda: inspect_orientation(artifact_path))
    if mismatch is None:
        typer.echo(f"orientation mismatch not computed: {why}")
        return
    typer.echo(
        f"orientation input vs the joint map's own tip orientation (eqs. 18-19), over "
        f"{mismatch.samples} random master poses, median / max deg:"
    )
    for role, med in mismatch.median_rad.items():
        typer.echo(
            f"  {role:8s} {math.degrees(med):7.2f} / {math.degrees(mismatch.max_rad[role]):7.2f}"
        )


@app.command("export")
def export_cmd(
    artifact_path: Annotated[Path, typer.Argument(help="An artifact (.h5).")],
    fmt: Annotated[str, typer.Option("--format", help="glb, stl or ply.")] = "glb",
    output: Annotated[
        Path | None,
        typer.Option(
            "-o",
            "--output",
            help="A file named .<format> (all hulls in one), or for stl and ply a folder "
            "(one file per hull).",
        ),
    ] = None,
) -> None:
    """Write the hulls H and H_s of every pair as meshes (trimesh)."""
    from hhm_cli.build.artifact import read_artifact
    from hhm_cli.view.export import export_hulls

    artifact = _run(lambda: read_artifact(artifact_path))
    default = artifact_path.with_suffix(".glb") if fmt == "glb" else artifact_path.with_suffix("")
    result = _run(lambda: export_hulls(artifact, fmt, output or default))
    for f in result.files:
        typer.echo(str(f))


@app.command("plot")
def plot_cmd(
    artifact_path: Annotated[Path, typer.Argument(help="An artifact (.h5).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG file.")] = Path("hulls.png"),
    pair: Annotated[
        Path | None, typer.Option("--pair", help="Pair file for the hands (default: recorded).")
    ] = None,
) -> None:
    """Draw master and slave hulls per pair with centroids, {G} axes and the hands (Fig. 5)."""
    from hhm_cli.build.artifact import read_artifact
    from hhm_cli.view.plot import plot_artifact

    artifact = _run(lambda: read_artifact(artifact_path))
    path, note = _run(lambda: plot_artifact(artifact, output, pair))
    if note:
        typer.echo(f"hhm: {note}", err=True)
    typer.echo(str(path))


@app.command("map")
def map_cmd(
    file: Annotated[str, typer.Argument(help="Master joint CSV (radians, header of names), or -.")],
    output: Annotated[
        str | None, typer.Option("-o", "--output", help="Output CSV (default: stdout; - too).")
    ] = None,
    artifact: Annotated[
        Path | None, typer.Option("--artifact", help="Artifact (default: build/reuse the pair's).")
    ] = None,
    pair: Annotated[
        Path | None, typer.Option("--pair", help="Pair file (default: the seed pair).")
    ] = None,
    with_gains: Annotated[
        bool, typer.Option("--with-gains", help="Add k per pair and the thumb's pair.")
    ] = False,
    skip_bad_rows: Annotated[
        bool, typer.Option("--skip-bad-rows", help="Report and skip bad rows instead of stopping.")
    ] = False,
    actuated_only: Annotated[
        bool,
        typer.Option(
            "--actuated-only",
            help="Output the slave's independent joints only (default: every joint, the "
            "followers of coupled joints computed from their drivers).",
        ),
    ] = False,
    input_kind: Annotated[
        str,
        typer.Option(
            "--input", help="joints (radians) or keypoints (MediaPipe/OpenXR, fitted first)."
        ),
    ] = "joints",
    units: Annotated[str, typer.Option("--units", help="Keypoint unit: m or mm.")] = "m",
    smooth: SmoothOption = 0.0,
    smooth_accel: SmoothAccelOption = None,
    rate: RateOption = None,
    touch: TouchOption = True,
    fit: FitOption = "person",
    hand: HandOption = "right",
    master: PairMasterOption = None,
) -> None:
    """Map master joint trajectories to slave joints (stdin/stdout with -)."""
    from hhm_cli.atomic import check_writable
    from hhm_cli.errors import InputDataError
    from hhm_cli.io.batch import load_mapper, map_file, map_stream, map_stream_to_file
    from hhm_cli.io.csvio import open_stdin

    if input_kind not in ("joints", "keypoints"):
        _fail(InputDataError(f"--input {input_kind}: unknown (valid: joints, keypoints)"))
    to_file = output not in (None, "-")
    if to_file:  # before a build or a long batch, not after
        _run(lambda: check_writable(output))
    source = _run(open_stdin) if file == "-" and input_kind == "joints" else None
    from hhm_cli.fitting.fit import fit_options_from

    fit_options = _run(lambda: fit_options_from(fit, hand))  # before any build
    progress, update = _progress()
    with progress:
        mapper = _run(lambda: load_mapper(artifact, pair, update, master))

    def on_bad(row) -> None:
        typer.echo(f"hhm: skipped {row.problem}", err=True)

    if input_kind == "keypoints":
        from hhm_cli.io.batch import KeypointMapOptions, map_keypoint_file

        target = output if to_file else sys.stdout
        from hhm_cli.fitting.tracking import smoothing_from

        smoothing = _run(lambda: smoothing_from(smooth, smooth_accel, rate, touch))
        options = KeypointMapOptions(
            units, with_gains, actuated_only, skip_bad_rows, on_bad, smoothing, fit_options
        )
        report = _run(lambda: map_keypoint_file(mapper, file, target, options))
    elif source is not None:
        if to_file:
            report = _run(
                lambda: map_stream_to_file(
                    mapper,
                    source,
                    Path(output),
                    with_gains,
                    skip_bad_rows,
                    on_bad_row=on_bad,
                    actuated_only=actuated_only,
                )
            )
        else:
            report = _run(
                lambda: map_stream(
                    mapper,
                    source,
                    sys.stdout,
                    with_gains,
                    skip_bad_rows,
                    on_bad_row=on_bad,
                    actuated_only=actuated_only,
                )
            )
    else:
        report = _run(
            lambda: map_file(
                mapper,
                file,
                output if to_file else sys.stdout,
                with_gains,
                skip_bad_rows,
                actuated_only,
            )
        )
        for row in report.skipped:
            on_bad(row)
    typer.echo(f"hhm: {report.summary()}", err=True)


motion_app = typer.Typer(help="Generate master test motions.", no_args_is_help=True)
app.add_typer(motion_app, name="motion")


@motion_app.command("tips-to-tips")
def motion_tips(
    samples: Annotated[int, typer.Option("--samples", help="Frames (801: the reference).")] = 801,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="CSV file (default: stdout).")
    ] = None,
) -> None:
    """The paper's Fig. 6 motion: rest, thumb to each fingertip and back (801 or 8000 frames)."""
    from hhm_cli.evaluation.motion import tips_to_tips
    from hhm_cli.io.csvio import write_joint_csv, write_rows

    motion = _run(lambda: tips_to_tips(samples))
    if output is None:
        write_rows(sys.stdout, motion.joint_names, motion.q)
    else:
        write_joint_csv(output, motion.joint_names, motion.q)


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


def _write_motion(motion, output: Path | None) -> None:
    from hhm_cli.io.csvio import write_joint_csv, write_rows

    if output is None:
        write_rows(sys.stdout, motion.joint_names, motion.q)
    else:
        write_joint_csv(output, motion.joint_names, motion.q)


@motion_app.command("pinches")
def motion_pinches(
    count: Annotated[int, typer.Option("--count", help="Pinch motions, one after another.")] = 1,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the first motion (then +1).")] = 0,
    finger: Annotated[
        str | None, typer.Option("--finger", help="Pinch this finger (default: drawn).")
    ] = None,
    frames: Annotated[int, typer.Option("--frames", help="Rows per motion (odd).")] = 401,
    kind: PinchKindOption = "pinch",
    master: MasterHandOption = None,
    output: CsvOutputOption = None,
) -> None:
    """Rest -> a random reachable pinch (or tripod, or two at once) -> rest, per seed; contact
    rows on stderr."""
    import numpy as np

    from hhm_cli.evaluation.motion import concatenate, master_kinematics, pinch_motion

    if count < 1:
        _fail(HhmError(f"--count must be at least 1, got {count}"))
    hand = _run(lambda: master_kinematics(master))
    motions = [
        _run(lambda s=s: pinch_motion(hand, np.random.default_rng(s), finger, frames, kind=kind))
        for s in range(seed, seed + count)
    ]
    motion = concatenate(motions)
    _run(lambda: _write_motion(motion, output))
    for n, row in enumerate(motion.contact_rows):
        touching = "+".join(motion.fingers_at(n))
        typer.echo(f"hhm: seed {seed + n}: thumb-{touching} contact at row {row}", err=True)


@motion_app.command("random")
def motion_random(
    seed: Annotated[int, typer.Option("--seed", help="Seed of the path.")] = 0,
    keys: Annotated[int, typer.Option("--keys", help="Random key configurations.")] = 8,
    frames_per_key: Annotated[
        int, typer.Option("--frames-per-key", help="Rows between keys.")
    ] = 100,
    master: MasterHandOption = None,
    output: CsvOutputOption = None,
) -> None:
    """A smooth random path through the master workspace, within the limits."""
    import numpy as np

    from hhm_cli.evaluation.motion import master_kinematics, random_motion

    if keys < 1 or frames_per_key < 1:
        _fail(
            HhmError(
                f"--keys and --frames-per-key must be at least 1, got {keys}, {frames_per_key}"
            )
        )
    hand = _run(lambda: master_kinematics(master))
    motion = random_motion(hand, np.random.default_rng(seed), keys, frames_per_key)
    _run(lambda: _write_motion(motion, output))


tls_app = typer.Typer(help="Certificates for serving over mutual TLS.", no_args_is_help=True)
app.add_typer(tls_app, name="tls")


@tls_app.command("init")
def tls_init(
    folder: Annotated[Path, typer.Argument(help="Folder to write the certificates into.")],
    host: Annotated[
        list[str] | None,
        typer.Option(
            "--host",
            help="A name or address clients reach the service by (repeatable; localhost and "
            "127.0.0.1 always).",
        ),
    ] = None,
    operator: Annotated[
        str, typer.Option("--operator", help="The operator certificate's common name.")
    ] = "operator",
    days: Annotated[int, typer.Option("--days", help="Validity in days (1-3650).")] = 365,
) -> None:
    """A CA, a service certificate and an operator certificate for a lab (docs/serve.md)."""
    from hhm_cli.io.certificates import init_lab

    made = _run(lambda: init_lab(folder, tuple(host or ()), operator, days))
    for path in (
        made.ca_certificate,
        made.ca_key,
        made.service_certificate,
        made.service_key,
        made.operator_certificate,
        made.operator_key,
    ):
        typer.echo(str(path))
    d = made.folder
    typer.echo(
        f"hhm tls init: service for {', '.join(made.hosts)}; serve with --listen "
        f"tls/HOST:PORT --tls-certificate {d}/service.pem --tls-key {d}/service.key "
        f"--tls-client-ca {d}/ca.pem --allow-publisher {made.operator}; keep {d}/ca.key "
        "offline",
        err=True,
    )


@tls_app.command("add")
def tls_add(
    folder: Annotated[Path, typer.Argument(help="A folder hhm tls init wrote.")],
    name: Annotated[str, typer.Argument(help="The new identity's common name.")],
    days: Annotated[int, typer.Option("--days", help="Validity in days (1-3650).")] = 365,
) -> None:
    """Another client certificate (an operator, a viewer) signed by the folder's CA."""
    from hhm_cli.io.certificates import add_identity

    for path in _run(lambda: add_identity(folder, name, days)):
        typer.echo(str(path))


evaluate_app = typer.Typer(help="Measure the mapping on generated motions.", no_args_is_help=True)
app.add_typer(evaluate_app, name="evaluate")


@evaluate_app.command("pinches")
def evaluate_pinches_cmd(
    count: Annotated[int, typer.Option("--count", help="Generated pinch motions.")] = 20,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the first (then +1).")] = 0,
    finger: Annotated[str | None, typer.Option("--finger", help="Only this finger.")] = None,
    kind: PinchKindOption = "pinch",
    pair: Annotated[Path | None, typer.Option("--pair", help="Pair file.")] = None,
    artifact: Annotated[Path | None, typer.Option("--artifact", help="Artifact.")] = None,
    floor: Annotated[
        bool,
        typer.Option(
            "--floor",
            help="Also the least step ratio any mapping, and the paper's hybrid, could have "
            "given the band (single pinches; a few seconds a motion).",
        ),
    ] = False,
) -> None:
    """Per generated pinch: slave gap at contact, step ratios, largest k step; then the worst."""
    if floor and kind != "pinch":
        _fail(HhmError(f"--floor needs --kind pinch (a single pinch), got '{kind}'"))
    from hhm_cli.evaluation.pinches import evaluate_pinches
    from hhm_cli.io.batch import load_mapper

    progress, update = _progress()
    with progress:
        mapper = _run(lambda: load_mapper(artifact, pair, update))
    seeds = list(range(seed, seed + count))
    outcomes = _run(lambda: evaluate_pinches(mapper, seeds, finger, kind=kind, floor=floor))
    roles = list(mapper.slave.slices)
    typer.echo(
        f"{'seed':>6s} {'finger':13s} {'gap mm':>8s} {'master':>8s} "
        + " ".join(f"{r:>7s}" for r in roles)
        + f" {'max dk':>7s}"
        + (f" {'floor':>7s} {'paper T':>7s} {'paper F':>7s}" if floor else "")
    )
    for o in outcomes:
        ratios = " ".join(f"{o.step_ratio[r]:7.2f}" for r in roles)
        floors = ""
        if o.floor is not None:
            paper = o.floor.paper_ratios
            floors = (
                f" {o.floor.any_ratio:7.2f} {paper.get('thumb', 0.0):7.2f}"
                f" {paper.get(o.floor.finger, 0.0):7.2f}"
            )
        typer.echo(
            f"{o.seed:6d} {o.finger:13s} {o.gap_mm:8.3f} {o.master_gap_mm:8.3f} {ratios} "
            f"{o.max_gain_step:7.3f}{floors}"
        )
    gaps = [o.gap_mm for o in outcomes]
    what = "gap"
    if kind != "pinch":  # the thumb between two tips: as far from each as the master's
        gaps, what = [abs(o.gap_mm - o.master_gap_mm) for o in outcomes], "gap off the master's"
    typer.echo(
        f"worst: {what} {max(gaps):.3f} mm (median {sorted(gaps)[len(gaps) // 2]:.3f}), "
        f"step ratio {max(o.worst_step_ratio for o in outcomes):.2f}x, "
        f"k step {max(o.max_gain_step for o in outcomes):.3f}"
    )
    if floor:
        any_floor = [o.floor.any_ratio for o in outcomes]
        paper = [max(o.floor.paper_ratios.values(), default=0.0) for o in outcomes]
        finger_only = [o.floor.paper_ratios.get(o.floor.finger, 0.0) for o in outcomes]
        typer.echo(
            f"step floor: any mapping {max(any_floor):.2f}x ({sum(r > 5 for r in any_floor)} "
            f"above 5x), the paper's hybrid {max(paper):.2f}x ({sum(r > 5 for r in paper)} above "
            f"5x; the finger alone, whatever the thumb map: {sum(r > 5 for r in finger_only)})"
        )


@app.command("fit")
def fit_cmd(
    keypoints: Annotated[
        str, typer.Argument(help="Keypoint CSV (MediaPipe or OpenXR), or - for stdin.")
    ],
    output: CsvOutputOption = None,
    master: MasterHandOption = None,
    units: Annotated[str, typer.Option("--units", help="Unit of the keypoints: m or mm.")] = "m",
    with_residuals: Annotated[
        bool, typer.Option("--with-residuals", help="Add each finger's fit residual (m).")
    ] = False,
    smooth: SmoothOption = 0.0,
    smooth_accel: SmoothAccelOption = None,
    rate: RateOption = None,
    touch: TouchOption = True,
    fit: FitOption = "person",
    hand_side: HandOption = "right",
) -> None:
    """Master joints from hand-tracking keypoints (radians, header of names): the palm by a
    rigid fit, then each finger by bounded least squares, frame to frame."""
    import numpy as np

    from hhm_cli.fitting.fit import fit_options_from
    from hhm_cli.fitting.tracking import smoothing_from
    from hhm_cli.io.csvio import write_joint_csv, write_rows
    from hhm_cli.io.keypoint_csv import fit_keypoint_file, master_hand

    smoothing = _run(lambda: smoothing_from(smooth, smooth_accel, rate, touch))
    fit_options = _run(lambda: fit_options_from(fit, hand_side))
    if fit_options.into_regions:  # the hulls are a pair's: hhm fit has only a master
        from hhm_cli.errors import InputDataError

        _fail(
            InputDataError(
                "--fit contact moves contacts into a pair's master hulls and hhm fit has no "
                "pair: use hhm map --input keypoints --fit contact (valid here: person, exact)"
            )
        )
    hand = _run(lambda: master_hand(master))
    fitted = _run(lambda: fit_keypoint_file(keypoints, hand, units, smoothing, fit_options))
    header, rows = list(hand.joint_names), fitted.q
    if with_residuals:
        header += [f"residual_{r}_m" for r in fitted.roles]
        rows = np.hstack([fitted.q, fitted.residual_m])
    if output is None:
        write_rows(sys.stdout, header, rows)
    else:
        write_joint_csv(output, header, rows)
    text = f"hhm fit: {len(fitted.q)} frames"
    if fitted.frames_out_of_limits:
        joints = ", ".join(f"{k}: {v}" for k, v in sorted(fitted.out_of_limits_by_joint.items()))
        text += (
            f"; {fitted.frames_out_of_limits} frames' keypoints asked for master joints beyond "
            f"the model limits (fitted past them within a person's range, or held at a "
            f"limit; {joints})"
        )
    typer.echo(text, err=True)


@app.command("glove")
def glove_cmd(
    glove_csv: Annotated[
        str, typer.Argument(help="A glove's angle CSV (a header of its channels), or - for stdin.")
    ],
    output: CsvOutputOption = None,
    glove: Annotated[
        str,
        typer.Option(
            "--glove",
            help="Mapping file of channels to master joints: a shipped name or a YAML file.",
        ),
    ] = "manus_ergonomics",
    master: MasterHandOption = None,
) -> None:
    """Master joints (radians) from a data glove's joint angles, through a mapping file; row
    by row, so that `hhm glove - | hhm map -` maps a glove live."""
    from hhm_cli.fitting.glove import load_glove_map
    from hhm_cli.io.glove_csv import convert_glove_file

    if output is not None:
        from hhm_cli.atomic import check_writable

        _run(lambda: check_writable(output))
    mapping = _run(lambda: load_glove_map(glove, master))
    report = _run(lambda: convert_glove_file(glove_csv, mapping, output, sys.stdout))
    typer.echo(f"hhm glove: {report.summary()}", err=True)


@app.command("serve")
def serve_cmd(
    artifact: Annotated[Path | None, typer.Option("--artifact", help="Artifact to serve.")] = None,
    pair: Annotated[
        Path | None,
        typer.Option("--pair", help="Pair file (its default artifact is built/reused)."),
    ] = None,
    name: Annotated[str, typer.Option("--name", help="Service name in the keys.")] = "hand",
    listen: Annotated[
        list[str] | None, typer.Option("--listen", help="Endpoint to listen on (repeatable).")
    ] = None,
    connect: Annotated[
        list[str] | None, typer.Option("--connect", help="Endpoint to connect to (repeatable).")
    ] = None,
    config: Annotated[Path | None, typer.Option("--config", help="Zenoh config (json5).")] = None,
    encoding: Annotated[
        str, typer.Option("--encoding", help="Output: binary, json or jointstate.")
    ] = "binary",
    multicast: Annotated[
        bool, typer.Option("--multicast", help="Enable multicast scouting.")
    ] = False,
    realtime_priority: Annotated[
        int | None,
        typer.Option(
            "--realtime-priority",
            help="Run the service's threads under SCHED_FIFO at this priority (1-99; needs "
            "root, CAP_SYS_NICE or an rtprio limit). Off by default.",
        ),
    ] = None,
    max_lag_ms: Annotated[
        float | None,
        typer.Option(
            "--max-lag-ms",
            help="How long a frame may wait while a newer one waits too before it is dropped "
            "as stale (0: keep only the newest). Default: 2 ms or two input periods, whichever "
            "is longer.",
        ),
    ] = None,
    actuated_only: Annotated[
        bool,
        typer.Option(
            "--actuated-only",
            help="Publish the slave's independent joints only (default: every joint).",
        ),
    ] = False,
    input_kind: Annotated[
        str,
        typer.Option(
            "--input",
            help="joints (hhm/<name>/master/joints) or keypoints (hhm/<name>/master/keypoints, "
            "MediaPipe or OpenXR, fitted to the master first).",
        ),
    ] = "joints",
    units: Annotated[str, typer.Option("--units", help="Keypoint unit: m or mm.")] = "m",
    smooth: SmoothOption = 0.0,
    smooth_accel: SmoothAccelOption = None,
    rate: RateOption = None,
    touch: TouchOption = True,
    busy_wait_ms: Annotated[
        float | None,
        typer.Option(
            "--busy-wait-ms",
            help="After each frame, poll this long for the next before sleeping (0-100; 0: "
            "sleep at once). Polling uses CPU, a whole core at 500 Hz and more, and halves the "
            "latency the service adds. Default: 2 ms, 0 with --realtime-priority.",
        ),
    ] = None,
    master: PairMasterOption = None,
    fit: FitOption = "person",
    hand: HandOption = "right",
    ros2_output: Annotated[
        str | None,
        typer.Option(
            "--ros2-output",
            help="Also publish each frame as sensor_msgs/msg/JointState on this ROS 2 topic, "
            "as an rmw_zenoh node does (a ROS 2 driver takes it with no bridge).",
        ),
    ] = None,
    ros2_input: Annotated[
        str | None,
        typer.Option(
            "--ros2-input",
            help="Take the master input from this ROS 2 topic instead of hhm's key: "
            "sensor_msgs/msg/JointState (joints) or geometry_msgs/msg/PoseArray (--input "
            "keypoints, metres, one pose per keypoint in a layout's order).",
        ),
    ] = None,
    ros_domain_id: RosDomainOption = None,
    ros2_frame_id: Annotated[
        str | None,
        typer.Option(
            "--ros2-frame-id", help="The output's header.frame_id (default: the slave's name)."
        ),
    ] = None,
    ros2_names: Annotated[
        Path | None,
        typer.Option(
            "--ros2-names",
            help="YAML renaming and ordering the output joints for a driver (docs/serve.md).",
        ),
    ] = None,
    ros2_input_names: Annotated[
        Path | None,
        typer.Option(
            "--ros2-input-names",
            help="YAML giving the input publisher's names for the master joints.",
        ),
    ] = None,
    tls_certificate: Annotated[
        Path | None,
        typer.Option(
            "--tls-certificate",
            help="The service's TLS certificate (PEM) for tls/ endpoints (hhm tls init).",
        ),
    ] = None,
    tls_key: TlsKeyOption = None,
    tls_client_ca: Annotated[
        Path | None,
        typer.Option(
            "--tls-client-ca",
            help="Mutual TLS: only peers with a certificate signed by this CA connect.",
        ),
    ] = None,
    allow_publisher: Annotated[
        list[str] | None,
        typer.Option(
            "--allow-publisher",
            help="Only this certificate common name may publish the master input (repeatable; "
            "needs --tls-client-ca). Others connect, watch, and are refused.",
        ),
    ] = None,
    insecure: Annotated[
        bool,
        typer.Option(
            "--insecure",
            help="Allow a plain tcp/udp listen beyond loopback (anyone there drives the hand).",
        ),
    ] = False,
) -> None:
    """Serve the mapping live over Zenoh: master joints (or keypoints) in, slave joints out."""
    import signal
    import threading

    from hhm_cli.fitting.fit import fit_options_from
    from hhm_cli.fitting.tracking import smoothing_from
    from hhm_cli.io.batch import load_mapper
    from hhm_cli.io.ros2 import ROUTER_ENDPOINT, SESSION_LISTEN, Ros2Options, domain_id_from
    from hhm_cli.io.security import check_service
    from hhm_cli.io.transport import (
        DEFAULT_ENDPOINT,
        SERVICE_LISTEN_DEFAULT,
        MappingService,
        zenoh_config,
    )

    tls = None
    if tls_certificate is not None or tls_key is not None or tls_client_ca is not None:
        from hhm_cli.io.security import TlsOptions

        tls = _run(
            lambda: TlsOptions(
                tls_certificate, tls_key, tls_client_ca, mutual=tls_client_ca is not None
            )
        )
    ros2 = None
    ros2_given = (
        ros2_output,
        ros2_input,
        ros_domain_id,
        ros2_frame_id,
        ros2_names,
        ros2_input_names,
    )
    if any(v is not None for v in ros2_given):
        ros2 = _run(
            lambda: Ros2Options(
                output_topic=ros2_output,
                input_topic=ros2_input,
                domain_id=domain_id_from(ros_domain_id),
                frame_id=ros2_frame_id,
                output_names=ros2_names,
                input_names=ros2_input_names,
            )
        )
        if not listen and not connect:  # what an rmw_zenoh node does: via the router
            listen, connect = [SESSION_LISTEN], [ROUTER_ENDPOINT]
    listen = listen or ([] if connect else [DEFAULT_ENDPOINT])
    _run(  # before any build: an open listen, TLS without a TLS endpoint
        lambda: check_service(
            zenoh_config(
                listen or ([SERVICE_LISTEN_DEFAULT] if config is None else []),
                connect or [],
                config,
                multicast,
                tls,
            ),
            tls,
            tuple(allow_publisher or ()),
            insecure,
        )
    )
    smoothing = _run(lambda: smoothing_from(smooth, smooth_accel, rate, touch))
    fit_options = _run(lambda: fit_options_from(fit, hand))
    progress, update = _progress()
    with progress:
        mapper = _run(lambda: load_mapper(artifact, pair, update, master))
    artifact_name = str(artifact) if artifact else mapper.artifact.pair_name
    service = _run(
        lambda: MappingService(
            mapper,
            artifact_name,
            name=name,
            listen=listen,
            connect=connect or [],
            config_file=config,
            output_encoding=encoding,
            multicast=multicast,
            realtime_priority=realtime_priority,
            max_lag_s=None if max_lag_ms is None else max_lag_ms * 1e-3,
            actuated_only=actuated_only,
            input_kind=input_kind,
            keypoint_units=units,
            smoothing=smoothing,
            fit_options=fit_options,
            busy_wait_s=None if busy_wait_ms is None else busy_wait_ms * 1e-3,
            ros2=ros2,
            tls=tls,
            allow_publishers=tuple(allow_publisher or ()),
            insecure=insecure,
        )
    )
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    _run(service.start)
    k = service.keys
    ros = ""
    if service.ros2 is not None:
        r = service.ros2.describe()
        ros = f", ROS 2 node {r['node']} (domain {r['domain_id']})"
        ros += f" publishing {r['output']['topic']}" if "output" in r else ""
        ros += f" subscribed {r['input']['topic']}" if "input" in r else ""
    typer.echo(
        f"hhm serve: ready: subscribed {service.input_key}, "
        f"publishing {k.slave} ({encoding}), "
        f"info {k.info}, status {k.status}, alive {k.alive}{ros}"
    )
    sys.stdout.flush()
    if service.ros2 is not None and connect == [ROUTER_ENDPOINT] and not service.routers():
        typer.echo(
            f"hhm serve: no Zenoh router on {ROUTER_ENDPOINT} yet: ROS 2 nodes find hhm once "
            "one runs (ros2 run rmw_zenoh_cpp rmw_zenohd); hhm keeps trying",
            err=True,
        )
    try:
        while not stop.wait(0.2) and service.working():
            pass
    finally:
        failed = not stop.is_set()
        service.stop()
    typer.echo(f"hhm serve: stopped after {service.counters.mapped} frames", err=True)
    if failed:  # the worker ended on its own (it has said why): not a clean stop
        raise typer.Exit(1)


def _client(name: str, connect: list[str] | None, tls=None):
    from hhm_cli.io.security import check_tls_endpoints
    from hhm_cli.io.transport import DEFAULT_ENDPOINT, ServiceKeys, open_session, zenoh_config

    endpoints = connect or [DEFAULT_ENDPOINT]
    _run(lambda: check_tls_endpoints(endpoints, tls, "--connect"))
    session = _run(lambda: open_session(zenoh_config(connect=endpoints, tls=tls)))
    return session, ServiceKeys.for_name(name)


def _client_tls(ca: Path | None, certificate: Path | None, key: Path | None):
    """A client's TLS options from its flags (None when none is given)."""
    if ca is None and certificate is None and key is None:
        return None
    from hhm_cli.io.security import TlsOptions

    return _run(lambda: TlsOptions(certificate=certificate, key=key, ca=ca))


@app.command("send")
def send_cmd(
    file: Annotated[
        str, typer.Argument(help="Master joint or keypoint CSV, or - for stdin (joints).")
    ],
    rate: Annotated[float, typer.Option("--rate", help="Frames per second (0: unpaced).")] = 100.0,
    encoding: Annotated[
        str, typer.Option("--encoding", help="binary, json or jointstate.")
    ] = "binary",
    name: Annotated[str, typer.Option("--name", help="Service name.")] = "hand",
    connect: Annotated[
        list[str] | None, typer.Option("--connect", help="Service endpoint (repeatable).")
    ] = None,
    units: Annotated[str, typer.Option("--units", help="A keypoint CSV's unit: m or mm.")] = "m",
    ros2: Annotated[
        str | None,
        typer.Option(
            "--ros2",
            help="Publish to this ROS 2 topic as an rmw_zenoh node does instead: a joint CSV "
            "as sensor_msgs/msg/JointState (its header's names), a keypoint CSV as "
            "geometry_msgs/msg/PoseArray (metres).",
        ),
    ] = None,
    ros_domain_id: RosDomainOption = None,
    tls_ca: TlsCaOption = None,
    tls_certificate: TlsCertificateOption = None,
    tls_key: TlsKeyOption = None,
) -> None:
    """Publish a master joint CSV, or a keypoint CSV, as a stream to a running `hhm serve`."""
    from hhm_cli.io.codecs import ENCODINGS
    from hhm_cli.io.csvio import JointCsvReader, open_stdin, read_joint_csv
    from hhm_cli.io.transport import fetch_info, send_rows

    tls = _client_tls(tls_ca, tls_certificate, tls_key)
    if ros2 is not None:
        _send_ros2(file, ros2, ros_domain_id, rate, connect, units, tls)
        return
    if encoding not in ENCODINGS:
        _run(
            lambda: (_ for _ in ()).throw(
                HhmError(f"unknown encoding '{encoding}' (valid: {', '.join(ENCODINGS)})")
            )
        )
    if file != "-" and _run(lambda: _is_keypoint_csv(file)):
        _send_keypoints(file, rate, encoding, name, connect, units, tls)
        return
    session, keys = _client(name, connect, tls)
    try:
        info = _run(lambda: fetch_info(session, keys))
        names = tuple(info["master_joint_names"])
        if file == "-":
            reader = _run(lambda: JointCsvReader(open_stdin(), "<stdin>", names))
            rows = (r.values for r in reader.rows())
        else:
            rows = _run(lambda: read_joint_csv(file, names))
        sent = _run(lambda: send_rows(session, keys, names, rows, rate, encoding))
    finally:
        session.close()
    typer.echo(f"hhm send: {sent} frames to {keys.master}", err=True)


def _send_ros2(file, topic, domain, rate, connect, units, tls) -> None:
    from hhm_cli.io.csvio import read_named_joint_csv
    from hhm_cli.io.keypoint_csv import convert_units, read_keypoint_csv
    from hhm_cli.io.ros2 import domain_id_from, qualified_topic
    from hhm_cli.io.transport import send_ros2

    domain_id = _run(lambda: domain_id_from(domain))
    topic = _run(lambda: qualified_topic(topic))
    if file == "-":
        _fail(HhmError("hhm send --ros2 reads a file, not standard input"))
    if _run(lambda: _is_keypoint_csv(file)):
        frames = _run(lambda: read_keypoint_csv(file))
        items, names = _run(lambda: convert_units(frames.points, units, "m")), None
    else:
        names, items = _run(lambda: read_named_joint_csv(file))
    session, _ = _client("hand", connect, tls)
    try:
        sent = _run(lambda: send_ros2(session, topic, domain_id, items, rate, names))
    finally:
        session.close()
    typer.echo(f"hhm send: {sent} frames to ROS 2 topic {topic} (domain {domain_id})", err=True)


def _is_keypoint_csv(file: str) -> bool:
    from hhm_cli.io.keypoint_csv import is_keypoint_csv

    return is_keypoint_csv(file)


def _send_keypoints(file, rate, encoding, name, connect, units, tls) -> None:
    from hhm_cli.io.keypoint_csv import convert_units, read_keypoint_csv
    from hhm_cli.io.transport import fetch_info, send_keypoints

    frames = _run(lambda: read_keypoint_csv(file))
    session, keys = _client(name, connect, tls)
    try:
        info = _run(lambda: fetch_info(session, keys))
        if info.get("input") != "keypoints":
            _fail(
                HhmError(
                    f"{file}: keypoints, but the service on {keys.info} maps joints (start it "
                    "with hhm serve --input keypoints)"
                )
            )
        points = _run(
            lambda: convert_units(frames.points, units, info.get("keypoint_units") or "m")
        )
        sent = _run(lambda: send_keypoints(session, keys, frames.layout, points, rate, encoding))
    finally:
        session.close()
    typer.echo(f"hhm send: {sent} keypoint frames to {keys.keypoints}", err=True)


@app.command("echo")
def echo_cmd(
    count: Annotated[int | None, typer.Option("--count", help="Stop after N frames.")] = None,
    encoding: Annotated[
        str | None, typer.Option("--encoding", help="Accept only this encoding (default: any).")
    ] = None,
    name: Annotated[str, typer.Option("--name", help="Service name.")] = "hand",
    connect: Annotated[
        list[str] | None, typer.Option("--connect", help="Service endpoint (repeatable).")
    ] = None,
    ros2: Annotated[
        str | None,
        typer.Option(
            "--ros2",
            help="Print sensor_msgs/msg/JointState from this ROS 2 topic instead (rmw_zenoh "
            "framing; header from the first message's names).",
        ),
    ] = None,
    ros_domain_id: RosDomainOption = None,
    tls_ca: TlsCaOption = None,
    tls_certificate: TlsCertificateOption = None,
    tls_key: TlsKeyOption = None,
) -> None:
    """Print the slave stream of a running `hhm serve` as CSV on stdout."""
    import signal
    import threading

    from hhm_cli.io.csvio import format_row
    from hhm_cli.io.transport import echo_rows, fetch_info

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    tls = _client_tls(tls_ca, tls_certificate, tls_key)
    if ros2 is not None:
        _echo_ros2(ros2, ros_domain_id, count, connect, stop, tls)
        return
    session, keys = _client(name, connect, tls)
    try:
        info = _run(lambda: fetch_info(session, keys))
        names = tuple(info["slave_joint_names"])
        typer.echo(",".join(names))
        sys.stdout.flush()

        def emit(message) -> None:
            sys.stdout.write(format_row(message.position) + "\n")
            sys.stdout.flush()

        received = _run(lambda: echo_rows(session, keys, names, emit, count, stop, encoding))
    finally:
        session.close()
    typer.echo(f"hhm echo: {received} frames from {keys.slave}", err=True)


def _echo_ros2(topic, domain, count, connect, stop, tls) -> None:
    from hhm_cli.io.csvio import format_row
    from hhm_cli.io.ros2 import domain_id_from, qualified_topic
    from hhm_cli.io.transport import echo_ros2

    domain_id = _run(lambda: domain_id_from(domain))
    topic = _run(lambda: qualified_topic(topic))
    header: list[tuple[str, ...]] = []

    def emit(names, message) -> None:
        if not header:
            header.append(names)
            sys.stdout.write(",".join(names) + "\n")
        sys.stdout.write(format_row(message.position) + "\n")
        sys.stdout.flush()

    session, _ = _client("hand", connect, tls)
    try:
        received, refused = _run(lambda: echo_ros2(session, topic, domain_id, emit, count, stop))
    finally:
        session.close()
    said = "".join(f", refused {n} {kind}" for kind, n in sorted(refused.items()))
    typer.echo(f"hhm echo: {received} frames from ROS 2 topic {topic}{said}", err=True)


@app.command("compare")
def compare_cmd(
    output: Annotated[Path, typer.Option("-o", "--output", help="Output folder.")],
    motion: Annotated[
        Path | None, typer.Option("--motion", help="Master CSV (default: 8000-frame tips-to-tips).")
    ] = None,
    pair: Annotated[Path | None, typer.Option("--pair", help="Pair file.")] = None,
    artifact: Annotated[Path | None, typer.Option("--artifact", help="Artifact.")] = None,
    poses: Annotated[
        bool, typer.Option("--poses", help="Also the gestures and grasps (Figs. 8-9).")
    ] = False,
) -> None:
    """Hybrid vs direct joint, direct Cartesian and virtual-object mappings (Figs. 6-7)."""
    from hhm_cli.evaluation.compare import run_comparison, run_poses, write_report
    from hhm_cli.evaluation.motion import tips_to_tips
    from hhm_cli.io.batch import load_mapper
    from hhm_cli.io.csvio import read_joint_csv

    progress, update = _progress()
    with progress:
        mapper = _run(lambda: load_mapper(artifact, pair, update))
        if motion is None:
            m = tips_to_tips(8000)
            q, labels, name = m.q, m.pair, "tips-to-tips, 8000 frames"
        else:
            q = _run(lambda: read_joint_csv(motion, mapper.master_joint_names))
            labels, name = None, motion.name
        title = f"{mapper.pair.name}: {name}"
        result = _run(lambda: run_comparison(mapper, q, labels, update))
        report = write_report(result, output, title)
        files = list(report.files)
        if poses:
            files += run_poses(mapper, output / "poses")[1]
    for f in files:
        typer.echo(str(f))


@app.command("track")
def track_cmd(
    video: Annotated[
        str | None, typer.Argument(help="Video file (any format OpenCV reads).")
    ] = None,
    camera: Annotated[
        int | None, typer.Option("--camera", help="Camera index instead of a video (0, 1, ...).")
    ] = None,
    output: CsvOutputOption = None,
    hand: HandOption = "right",
    mirrored: Annotated[
        bool,
        typer.Option(
            "--mirrored", help="The frames are a mirrored selfie view (MediaPipe's convention)."
        ),
    ] = False,
    frames: Annotated[
        int | None, typer.Option("--frames", help="Stop after this many frames.")
    ] = None,
) -> None:
    """Hand keypoints from a video or a camera (MediaPipe Hands world landmarks, metres) as a
    keypoint CSV: `hhm track VIDEO | hhm map - --input keypoints`. Needs hhm[track]."""
    from hhm_cli.atomic import atomic_text
    from hhm_cli.errors import InputDataError
    from hhm_cli.io.track import track

    if (video is None) == (camera is None):
        _fail(InputDataError("give a video file or --camera N (one of them)"))
    source = video if video is not None else camera
    import os

    # the tracker's native runtime has its fd 2 redirected while it runs: the progress
    # writes to the terminal's own copy
    terminal = os.fdopen(os.dup(2), "w")
    progress = _Progress(terminal)
    update = progress.update

    def run():
        if output is None:
            return track(source, sys.stdout, hand, mirrored, frames, step)
        with atomic_text(output) as sink:
            return track(source, sink, hand, mirrored, frames, step)

    def step(done: int, total: int | None) -> None:
        if total:
            update("tracking frames", min(1.0, done / total))

    with progress:
        report = _run(run)
    terminal.close()
    typer.echo(report.summary(), err=True)


@app.command("calibrate")
def calibrate_cmd(
    file: Annotated[Path, typer.Argument(help="Keypoint CSV (MediaPipe or OpenXR columns).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Operator hand file (YAML).")],
    master: Annotated[
        Path | None, typer.Option("--master", help="Master hand file (default: the seed's).")
    ] = None,
    units: Annotated[str, typer.Option("--units", help="Keypoint unit: m or mm.")] = "m",
) -> None:
    """Write a master hand file with the operator's segment lengths and finger bases."""
    from hhm_cli.io.keypoint_csv import calibrate_file

    result, path = _run(lambda: calibrate_file(file, output, master, units))
    for role, ratios in result.segment_ratio.items():
        shown = ", ".join(f"{r:.3f}" for r in ratios)
        typer.echo(
            f"hhm calibrate: {role}: segments x {shown}; base moved "
            f"{result.base_shift_m[role] * 1e3:.1f} mm",
            err=True,
        )
    typer.echo(
        f"hhm calibrate: {result.frames_used} frames used, {result.frames_skipped} left out",
        err=True,
    )
    typer.echo(str(path))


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
        size=_run(lambda: parse_size(size)),
        hide=tuple(hide or ()),
        tls=_client_tls(tls_ca, tls_certificate, tls_key),
    )
    stop = threading.Event()
    if screenshot is None:  # a session ends cleanly on Ctrl-C or SIGTERM; a screenshot unwinds
        for sig in (signal.SIGINT, signal.SIGTERM):  # (browser stopped, no partial PNG)
            signal.signal(sig, lambda *_: stop.set())

    def say(line: str) -> None:
        typer.echo(line, err=True)

    progress, update = _progress()
    with progress:
        report = _run(lambda: view(options, say, stop, update))
    if report.screenshot is not None:
        typer.echo(str(report.screenshot))
    if report.keep_up is not None:
        typer.echo(f"hhm view: {report.keep_up}", err=True)


def main() -> None:
    """Console-script entry point.

    ``SIGTERM`` and ``SIGHUP`` unwind like Ctrl-C (temporary files removed); a reader that
    goes away (``hhm map f.csv | head``) ends the command quietly, as for any Unix filter.
    """
    from hhm_cli.atomic import exit_on_signals

    exit_on_signals()
    try:
        app(prog_name="hhm")
    except BrokenPipeError:
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error at exit
        sys.exit(141)


if __name__ == "__main__":
    main()
    sys.exit(0)
