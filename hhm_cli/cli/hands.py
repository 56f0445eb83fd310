"""Hand, pair and certificate files: ``hhm hands``, ``hhm hand``, ``hhm pair``, ``hhm tls``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from hhm_cli.cli.common import (
    app,
    assignments,
    hand_app,
    or_exit,
    pair_app,
    stage_progress,
    tls_app,
)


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

    summary = or_exit(lambda: summarise_hand(file))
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

    tips = or_exit(lambda: assignments(tip, "--tip"))
    drivers = or_exit(lambda: assignments(driver, "--driver"))
    or_exit(lambda: check_writable(output))
    result = or_exit(lambda: init_hand(model, tips, output, base, drivers, name))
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

    fingers = or_exit(lambda: assignments(finger, "--finger")) or None
    or_exit(lambda: check_writable(output))
    progress, update = stage_progress()
    with progress:
        fit, _ = or_exit(lambda: init_pair(master, slave, output, fingers, name, update, settings))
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

    summary = or_exit(lambda: summarise_pair(file))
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

    made = or_exit(lambda: init_lab(folder, tuple(host or ()), operator, days))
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

    for path in or_exit(lambda: add_identity(folder, name, days)):
        typer.echo(str(path))
