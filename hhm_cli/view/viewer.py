"""``hhm view``: both hands, the contact hulls and the transition, live in the browser.

A viser server (https://viser.studio) holds the scene; :mod:`hhm_cli.view.scene` says where
everything goes. One thread, :meth:`HandViewer.run`, owns the scene: the browser's callbacks
(buttons, sliders) only leave requests for it, so a slider dragged during playback never
races a frame being drawn. The loop draws at a fixed display rate and skips the ticks it
misses instead of queueing them, so it never falls behind; :class:`KeepUp` counts what it
showed against what was due.

Sources, one at a time: a recording (:mod:`hhm_cli.view.recording`: play, pause, scrub,
speed), a running ``hhm serve`` (:mod:`hhm_cli.view.live`), or the master joint sliders (the
slave follows through the mapper, as a stream). Touching a slider pauses the recording.
"""

from __future__ import annotations

import contextlib
import io
import logging
import socket
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from hhm_cli.errors import ViewerError
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.view.colours import pair_colour, rgb
from hhm_cli.view.playback import KeepUp, Playback
from hhm_cli.view.recording import Recording
from hhm_cli.view.scene import HandFigure, hand_home, quat_from_matrix, side_by_side

MASTER_COLOUR = (226, 168, 122)
"""Skin."""
SLAVE_COLOUR = (104, 132, 178)
"""Metal."""
KEYPOINT_COLOUR = (20, 20, 20)
TRAIL_FRAMES = 90
H_OPACITY = (0.2, 0.6)
"""Opacity of H at k = 0 and at k = 1 (a pair lights up as its transition rises); at 0.12
the hulls at rest were hard to see on a white background."""
HS_OPACITY = 0.07
"""Opacity of H_s, fainter than H's: it surrounds H and would hide it."""
DEFAULT_FPS = 60.0
SLIDER_PERIOD_S = 0.1
PRECOMPUTE_FRAMES = 20_000
"""Recordings up to this long get every frame's geometry computed at load (seed pair: 0.38 ms
and 6.7 KB a frame), so playing only sends; longer ones compute each frame as it is drawn."""
SPEEDS = ("0.25", "0.5", "1", "2", "4")
LAYERS = {
    "links": "Links (capsules)",
    "meshes": "Model meshes",
    "hulls": "Hulls H",
    "scaled": "Transition start H_s",
    "frames": "Centroids and {G}",
    "tips": "Tip frames",
    "trails": "Tip trails",
}
"""The layers a person can hide (``--hide``), and their labels in the panel."""
_PALE = np.array((235.0, 235.0, 235.0))


def check_port(host: str, port: int) -> None:
    """Fail in one line when ``port`` cannot be bound (viser would quietly take the next)."""
    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            raise ViewerError(
                f"cannot serve on {host}:{port} ({exc.strerror or exc}); choose another port "
                f"with --port, or --port 0 for any free one"
            ) from None


FILL = 0.65
"""Share of the view's width or height (whichever binds) the hands fill at the start: at the
old fixed distance they filled about a third of a 1280x720 screenshot."""
VIEW_ASPECT = 16 / 9
"""The aspect the initial camera is framed for: a screenshot's default and most screens."""
ELEVATION_RAD = 0.34
"""The initial camera looks at the hands from about 20 degrees above their plane."""


@dataclass(frozen=True)
class Shown:
    """What one drawn frame shows."""

    q_master: np.ndarray
    q_slave: np.ndarray | None
    k: np.ndarray | None
    """(P,) per pair of the artifact."""
    label: str
    keypoints_in_hand_m: np.ndarray | None = None
    trails: tuple[np.ndarray, np.ndarray] | None = None
    """(T, F, 3) master and slave tips of the frames before, scene frame; None: the viewer's
    own history of drawn frames (live sources)."""
    geometry: tuple | None = None
    """Precomputed (capsules, tip frames) of master and slave; None: computed when drawn."""


class _HandNodes:
    """One hand's moving nodes: capsule links and joints, the model's own meshes (if it has
    them), tip frames, tip trails."""

    def __init__(
        self, scene, prefix: str, figure: HandFigure, colour, trail_frames: int, found
    ) -> None:
        import trimesh

        self.figure = figure
        home = hand_home(figure.hand)
        self.mesh_note = found.note
        self.mesh_parts = found.meshes
        self.meshes = []
        poses = self._mesh_poses(home)
        for i, (part, (wxyz, pos)) in enumerate(zip(self.mesh_parts, poses)):
            self.meshes.append(
                scene.add_mesh_simple(
                    f"{prefix}/meshes/{i}",
                    part.vertices_m,
                    part.faces,
                    color=colour,
                    wxyz=wxyz,
                    position=pos,
                )
            )
        self._moving = [i for i, p in enumerate(self.mesh_parts) if p.role is not None]
        caps = figure.capsules(home)
        cyl = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=14)
        ball = trimesh.creation.icosphere(subdivisions=2, radius=figure.radius_m)
        self.links = scene.add_batched_meshes_simple(
            f"{prefix}/links",
            cyl.vertices,
            cyl.faces,
            caps.link_wxyzs,
            caps.link_positions_m,
            batched_scales=caps.link_scales,
            batched_colors=np.tile(colour, (len(caps.link_scales), 1)),
            lod="off",
        )
        n_joints = len(caps.joint_positions_m)
        self.joints = scene.add_batched_meshes_simple(
            f"{prefix}/joints",
            ball.vertices,
            ball.faces,
            np.tile([1.0, 0.0, 0.0, 0.0], (n_joints, 1)),
            caps.joint_positions_m,
            batched_colors=np.tile(colour, (n_joints, 1)),
            lod="off",
        )
        tips = figure.tip_frames(home)
        reach = float(np.median([c.reach_m() for c in figure.hand.fingers]))
        self.tips = scene.add_batched_axes(
            f"{prefix}/tip_frames",
            tips.wxyzs,
            tips.positions_m,
            axes_length=0.15 * reach,
            axes_radius=0.012 * reach,
        )
        self.history: deque[np.ndarray] = deque(maxlen=trail_frames)
        self.trail_frames = trail_frames
        colours = np.array(
            [rgb(pair_colour(r)) if r != "thumb" else (60, 60, 60) for r in figure.roles]
        )
        self._trail_colours = np.repeat(
            np.tile(colours, (trail_frames - 1, 1))[:, None, :], 2, axis=1
        ).astype(np.uint8)
        self.trail = scene.add_line_segments(
            f"{prefix}/trails",
            self._segments(np.repeat(tips.positions_m[None], trail_frames, axis=0)),
            colors=self._trail_colours,
            thickness=0.15 * figure.radius_m,
        )
        self.names = [f"{prefix}/{n}" for n in ("links", "joints", "tip_frames", "trails")]
        self.names += [f"{prefix}/meshes/{i}" for i in range(len(self.meshes))]
        palm = figure.palm()
        if palm is not None:
            scene.add_mesh_simple(f"{prefix}/palm", *palm, color=colour, opacity=0.85)
            self.names.append(f"{prefix}/palm")

    def _segments(self, trail: np.ndarray) -> np.ndarray:
        """(T, F, 3) tips, oldest first -> ((T-1) F, 2, 3) segments; a short history repeats
        its oldest point, so the segment count (and the browser's buffer) never changes."""
        t = self.trail_frames
        if len(trail) < t:
            trail = np.concatenate([np.repeat(trail[:1], t - len(trail), axis=0), trail])
        trail = trail[-t:]
        return np.stack([trail[:-1], trail[1:]], axis=2).reshape(-1, 2, 3)

    def _mesh_poses(self, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(wxyz, position) of every mesh in the scene frame."""
        if not self.mesh_parts:
            return []
        from hhm_cli.view.meshes import mesh_poses

        poses = mesh_poses(self.figure.hand, self.mesh_parts, q)
        wxyz = quat_from_matrix(self.figure.rotation @ poses[:, :3, :3])
        pos = self.figure.to_scene(poses[:, :3, 3])
        return list(zip(wxyz, pos))

    def geometry(self, q: np.ndarray) -> tuple:
        """Everything that moves, for one configuration: (capsules, tip frames, mesh poses)."""
        return self.figure.capsules(q), self.figure.tip_frames(q), self._mesh_poses(q)

    def show(self, q: np.ndarray, trail: np.ndarray | None, geometry: tuple | None = None) -> None:
        caps, tips, mesh_poses = geometry if geometry is not None else self.geometry(q)
        for i in self._moving:
            self.meshes[i].wxyz, self.meshes[i].position = mesh_poses[i]
        self.links.batched_positions = caps.link_positions_m
        self.links.batched_wxyzs = caps.link_wxyzs
        self.links.batched_scales = caps.link_scales
        self.joints.batched_positions = caps.joint_positions_m
        self.tips.batched_positions = tips.positions_m
        self.tips.batched_wxyzs = tips.wxyzs
        self.history.append(tips.positions_m)
        if trail is None:
            trail = np.array(self.history)
        else:
            trail = np.concatenate([trail, tips.positions_m[None]])
        self.trail.points = self._segments(trail)


class HandViewer:
    """The viewer's server, scene and controls for one mapper (pair artifact)."""

    def __init__(
        self,
        mapper: HybridMapper,
        host: str = "127.0.0.1",
        port: int = 8080,
        recording: Recording | None = None,
        fps: float = DEFAULT_FPS,
        rate_hz: float = DEFAULT_FPS,
        trail_frames: int = TRAIL_FRAMES,
        hidden: tuple[str, ...] = (),
    ) -> None:
        unknown = [h for h in hidden if h not in LAYERS]
        if unknown:
            raise ViewerError(f"--hide {unknown[0]}: no such layer (layers: {', '.join(LAYERS)})")
        self.hidden = frozenset(hidden)
        if not fps > 0 or not rate_hz > 0:
            raise ViewerError(f"--fps and --rate must be positive (got {fps:g}, {rate_hz:g})")
        check_port(host, port)
        import viser

        for name in ("websockets", "websockets.server", "websockets.asyncio.server"):
            logging.getLogger(name).setLevel(logging.CRITICAL)  # a closed browser tab is not news
        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner even when quiet
            self.server = viser.ViserServer(host=host, port=port, verbose=False, label="hhm view")
        if port and self.server.get_port() != port:
            self.stop()
            raise ViewerError(f"cannot serve on {host}:{port} (taken); choose another with --port")
        self.host, self.port = host, self.server.get_port()
        try:
            self._setup(mapper, recording, fps, rate_hz, trail_frames)
        except BaseException:  # a server half set up is stopped, not left serving
            self.stop()
            raise

    def _setup(self, mapper, recording, fps, rate_hz, trail_frames) -> None:
        self.mapper = mapper
        self.recording = recording
        self.fps = fps
        self.playback = Playback(recording.frames, rate_hz) if recording is not None else None
        self.pairs = mapper.pair_fingers
        from hhm_cli.view.meshes import hand_meshes, mesh_points_at_home

        self._found = (hand_meshes(mapper.master), hand_meshes(mapper.slave))
        extents = tuple(
            mesh_points_at_home(hand, found.meshes)
            for hand, found in zip((mapper.master, mapper.slave), self._found)
        )
        self.master_fig, self.slave_fig = side_by_side(mapper.master, mapper.slave, extents)
        self._extents = extents
        self._lock = threading.Lock()
        self._requests: dict[str, object] = {}
        self._k_drawn = np.full(len(self.pairs), -1.0)
        self.nodes: list[str] = []
        self.current_row = 0
        self._trail_tips = None
        if recording is not None:
            self._trail_tips = (
                self.master_fig.tip_positions(recording.q_master),
                self.slave_fig.tip_positions(recording.q_slave),
            )
        self._build_scene(trail_frames)
        self._build_controls()
        self._geometry = None
        if recording is not None and recording.frames <= PRECOMPUTE_FRAMES:
            self._geometry = (
                [self.master.geometry(q) for q in recording.q_master],
                [self.slave.geometry(q) for q in recording.q_slave],
            )

    # ----------------------------------------------------------------- scene
    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    def _add(self, name: str) -> str:
        self.nodes.append(name)
        return name

    def _build_scene(self, trail_frames: int) -> None:
        scene = self.server.scene
        scene.world_axes.visible = False
        # viser's default image-based light is an HDRI fetched over the network: offline it
        # never arrives and the scene renders dark, some runs and not others. Plain lights
        # render the same everywhere.
        scene.configure_environment_map(None)
        scene.configure_default_lights(True, cast_shadow=False)
        scene.add_light_hemisphere("/lights/sky", intensity=1.2)
        scene.add_light_directional("/lights/key", intensity=1.5, position=(-1.0, -2.0, 3.0))
        self.master = _HandNodes(
            scene, "/master", self.master_fig, MASTER_COLOUR, trail_frames, self._found[0]
        )
        self.slave = _HandNodes(
            scene, "/slave", self.slave_fig, SLAVE_COLOUR, trail_frames, self._found[1]
        )
        self.nodes += self.master.names + self.slave.names
        self.notes = [
            f"{side} meshes not drawn: {nodes.mesh_note}"
            for side, nodes in (("master", self.master), ("slave", self.slave))
            if nodes.mesh_note
        ]
        self.hulls: dict[tuple[str, str], object] = {}
        self.scaled_hulls: list = []
        self.g_frames: list = []
        for p in self.mapper.artifact.pairs:
            colour = rgb(pair_colour(p.finger))
            for side_name, side, fig in (
                ("master", p.master, self.master_fig),
                ("slave", p.slave, self.slave_fig),
            ):
                base = f"/hulls/{side_name}/{p.finger}"
                v, f = fig.hull(side, scaled=False)
                self.hulls[(side_name, p.finger)] = scene.add_mesh_simple(
                    self._add(f"{base}/H"), v, f, color=colour, opacity=H_OPACITY[0], side="double"
                )
                v, f = fig.hull(side, scaled=True)
                self.scaled_hulls.append(
                    scene.add_mesh_simple(
                        self._add(f"{base}/H_s"), v, f, color=colour, opacity=HS_OPACITY
                    )
                )
                wxyz, g = fig.g_frame(side)
                size = float(np.cbrt(max(side.hull.volume_m3, 1e-12)))
                self.g_frames.append(
                    scene.add_frame(
                        self._add(f"{base}/G"),
                        wxyz=wxyz,
                        position=g,
                        axes_length=0.6 * size,
                        axes_radius=0.03 * size,
                        origin_radius=0.08 * size,
                        origin_color=colour,
                    )
                )
        top = max(
            float(np.vstack([*fig.points(hand_home(fig.hand)), fig.to_scene(extra)])[:, 2].max())
            for fig, extra in zip((self.master_fig, self.slave_fig), self._extents)
        )
        for name, fig in (("master", self.master_fig), ("slave", self.slave_fig)):
            scene.add_label(
                self._add(f"/labels/{name}"),
                f"{name}: {fig.hand.hand.name}",
                position=(fig.offset_m[0], 0.0, top * 1.15 + 0.01),
                anchor="bottom-center",
            )
        self.keypoints = None
        if self.recording is not None and self.recording.keypoints_in_hand_m is not None:
            pts = self.master_fig.to_scene(self.recording.keypoints_in_hand_m[0])
            self.keypoints = scene.add_point_cloud(
                self._add("/master/keypoints"),
                pts,
                colors=KEYPOINT_COLOUR,
                point_size=1.2 * self.master_fig.radius_m,
                point_shape="circle",
            )
        # The camera in front of both hands, as near as shows all of them (skeletons and
        # meshes) whatever their sizes: their width and height fill FILL of a 16:9 view
        # at viser's field of view, seen from a little above.
        everything = np.vstack(
            [
                np.vstack([*fig.points(hand_home(fig.hand)), fig.to_scene(extra)])
                for fig, extra in zip((self.master_fig, self.slave_fig), self._extents)
            ]
        )
        low, high = everything.min(axis=0), everything.max(axis=0)
        centre = (low + high) / 2
        half_tan = float(np.tan(self.server.initial_camera.fov / 2))
        distance = (
            max(
                (high[2] - low[2]) / (2 * half_tan),
                (high[0] - low[0]) / (2 * half_tan * VIEW_ASPECT),
            )
            / FILL
            + (high[1] - low[1]) / 2
        )
        self.server.initial_camera.position = tuple(
            centre + distance * np.array([0.0, -np.cos(ELEVATION_RAD), np.sin(ELEVATION_RAD)])
        )
        self.server.initial_camera.look_at = tuple(centre)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)

    # -------------------------------------------------------------- controls
    def _request(self, key: str, value: object) -> None:
        with self._lock:
            self._requests[key] = value

    def _from_user(self, event, key: str, value: object) -> None:
        """A control's change made in the browser (viser also calls back, synchronously and
        with no client, when this process sets a control's value: those are not requests)."""
        if event.client is not None:
            self._request(key, value)

    def _take_requests(self) -> dict[str, object]:
        with self._lock:
            out, self._requests = self._requests, {}
        return out

    def _build_controls(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Show"):
            for key, handles in (
                (
                    "links",
                    [self.master.links, self.master.joints, self.slave.links, self.slave.joints],
                ),
                ("meshes", self.master.meshes + self.slave.meshes),
                ("hulls", list(self.hulls.values())),
                ("scaled", self.scaled_hulls),
                ("frames", self.g_frames),
                ("tips", [self.master.tips, self.slave.tips]),
                ("trails", [self.master.trail, self.slave.trail]),
            ):
                if not handles:
                    continue
                shown = key not in self.hidden
                box = gui.add_checkbox(LAYERS[key], shown)
                for h in handles:
                    h.visible = shown

                def toggle(_event, box=box, handles=handles) -> None:
                    for h in handles:
                        h.visible = box.value

                box.on_update(toggle)
        self.k_bars = []
        self.k_numbers = []
        with gui.add_folder("Transition k (eq. 15)"):
            for finger in self.pairs:
                self.k_numbers.append(gui.add_number(f"thumb-{finger}", 0.0, disabled=True))
                self.k_bars.append(gui.add_progress_bar(0.0, color=rgb(pair_colour(finger))))
        self.frame_slider = None
        if self.playback is not None:
            with gui.add_folder("Playback"):
                self.play_button = gui.add_button("Play / pause")
                self.play_button.on_click(lambda _e: self._request("toggle", True))
                self.frame_slider = gui.add_slider("Frame", 0, self.playback.frames - 1, 1, 0)
                self.frame_slider.on_update(
                    lambda e: self._from_user(e, "seek", int(self.frame_slider.value))
                )
                speed = gui.add_dropdown("Speed", SPEEDS, initial_value="1")
                speed.on_update(lambda e: self._from_user(e, "speed", float(speed.value)))
        self.joint_sliders = []
        master = self.mapper.master
        home = hand_home(master)
        with gui.add_folder("Pose (master joints, deg)", expand_by_default=False):
            for i, name in enumerate(master.joint_names):
                lo, hi = np.degrees(master.lower_rad[i]), np.degrees(master.upper_rad[i])
                s = gui.add_slider(name, float(lo), float(hi), 0.5, float(np.degrees(home[i])))
                s.on_update(lambda e: self._from_user(e, "pose", True))
                self.joint_sliders.append(s)

    def _sliders_to(self, q_master: np.ndarray) -> None:
        for s, v in zip(self.joint_sliders, np.degrees(q_master)):
            s.value = float(np.clip(v, s.min, s.max))

    def _slider_pose(self) -> np.ndarray:
        q = np.radians([s.value for s in self.joint_sliders])
        return np.clip(q, self.mapper.master.lower_rad, self.mapper.master.upper_rad)

    # ------------------------------------------------------------------ draw
    def show(self, frame: Shown) -> None:
        """Move the hands to one frame (scene thread only)."""
        trails = frame.trails
        with self.server.atomic():
            geo = frame.geometry or (None, None)
            self.master.show(frame.q_master, None if trails is None else trails[0], geo[0])
            if frame.q_slave is not None:
                self.slave.show(frame.q_slave, None if trails is None else trails[1], geo[1])
            if self.keypoints is not None and frame.keypoints_in_hand_m is not None:
                self.keypoints.points = self.master_fig.to_scene(frame.keypoints_in_hand_m)
            if frame.k is not None:
                self._show_k(np.asarray(frame.k, dtype=float))

    def _show_k(self, k: np.ndarray) -> None:
        for j, finger in enumerate(self.pairs):
            kj = float(np.clip(k[j], 0.0, 1.0))
            if abs(kj - self._k_drawn[j]) < 0.005:
                continue
            self._k_drawn[j] = kj
            colour = np.array(rgb(pair_colour(finger)), dtype=float)
            tint = tuple(int(c) for c in np.round(_PALE + kj * (colour - _PALE)))
            opacity = H_OPACITY[0] + kj * (H_OPACITY[1] - H_OPACITY[0])
            for side in ("master", "slave"):
                hull = self.hulls[(side, finger)]
                hull.color = tint
                hull.opacity = opacity
            self.k_numbers[j].value = round(kj, 3)
            self.k_bars[j].value = 100.0 * kj

    def recorded(self, row: int) -> Shown:
        rec = self.recording
        assert rec is not None and self._trail_tips is not None
        start = max(0, row - self.master.trail_frames + 1)
        trails = (self._trail_tips[0][start:row], self._trail_tips[1][start:row])
        keypoints = None if rec.keypoints_in_hand_m is None else rec.keypoints_in_hand_m[row]
        geometry = None
        if self._geometry is not None:
            geometry = (self._geometry[0][row], self._geometry[1][row])
        return Shown(
            rec.q_master[row],
            rec.q_slave[row],
            rec.k[row],
            f"frame {row}",
            keypoints,
            trails,
            geometry,
        )

    def posed(self, q_master: np.ndarray) -> Shown:
        """The slave's answer to a master pose, mapped as the next frame of a stream."""
        result = self.mapper.map(q_master)
        k = np.array([result.k[p] for p in self.pairs])
        return Shown(q_master, result.q_slave, k, "pose")

    # ------------------------------------------------------------------ loop
    def _apply_requests(self, now: float) -> Shown | None:
        req = self._take_requests()
        pb = self.playback
        pose = None
        if pb is not None:
            if "speed" in req:
                pb.set_speed(float(req["speed"]), now)
            if "seek" in req:
                pb.pause(now)
                pb.seek(int(req["seek"]), now)
                self._sliders_to(self.recording.q_master[pb.row(now)])
            if req.get("toggle"):
                if pb.playing:
                    pb.pause(now)
                    self._sliders_to(self.recording.q_master[pb.row(now)])
                else:
                    pb.play(now)
        if req.get("pose"):
            if pb is not None:
                pb.pause(now)
            pose = self.posed(self._slider_pose())
        return pose

    def run(
        self,
        stop: threading.Event,
        live=None,
        play: bool = False,
        once: bool = False,
        start_row: int = 0,
    ) -> KeepUp:
        """Draw until ``stop`` (or, with ``once``, until the recording has played through).

        ``live``: a source with ``latest() -> Shown | None`` (a running service)."""
        start = time.monotonic()
        keep = KeepUp(self.fps, start)
        pb = self.playback
        if pb is not None:
            pb.seek(start_row, start)
            self.current_row = start_row
            last_row = -1  # the loop's first tick draws the start row
            if play or once:
                pb.loop = not once
                pb.play(start)
        else:
            self.show(self.posed(hand_home(self.mapper.master)))
            last_row = -1
        slider_s = -np.inf
        while not stop.is_set():
            now = time.monotonic()
            shown = self._apply_requests(now)
            if shown is None and live is not None:
                shown = live.latest()
            if shown is None and pb is not None:
                if once and pb.finished(now):
                    break
                row = pb.row(now)
                if row != last_row:
                    shown = self.recorded(row)
                    last_row = row
                    self.current_row = row
            if shown is not None:
                t0 = time.perf_counter()
                self.show(shown)
                keep.draw_s.append(time.perf_counter() - t0)
                keep.shown += 1
                if (
                    self.frame_slider is not None
                    and shown.label.startswith("frame")
                    and now - slider_s >= SLIDER_PERIOD_S
                ):  # the panel redraws on every change: a few times a second is enough
                    self.frame_slider.value = self.current_row
                    slider_s = now
            wait = keep.next_tick_s(time.monotonic()) - time.monotonic()
            if wait > 0:
                stop.wait(wait)
        keep.end_s = time.monotonic()
        return keep

    def stop(self) -> None:
        with contextlib.redirect_stdout(io.StringIO()):  # viser says "Server stopped" on stdout
            self.server.stop()
