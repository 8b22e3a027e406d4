"""The RoboNav-Arm browser GUI (viser): set a goal, watch the agent perceive, decide, plan and execute.

Layout: the control panel (docked left) holds the scene, goal, agent and playback controls; the
results panel (docked right) has tabs for the result metrics, the agent's decision trace, the
memory hits and the clearance-over-time plot. The 3D view shows the robot (animated along the
executed trajectory; the time slider scrubs it), the true objects (moving ones move with the
execution clock), the perceived objects and their inflated envelopes (translucent), the point
cloud, the camera frustum with its image, the planned and executed TCP paths and the goal marker.

Sessions: every browser tab is its own :class:`Session` (viser's per-client scene and GUI
handles): its own scene, goal, run and playback; the grid and the base frame are the server's.
At most ``MAX_RUNS`` runs go on at once across the server; beyond it a tab is told so.

Live runs: the agent runs with an observer (each decision as a table row when taken, with the
LLM's raw reply and the guardrail's corrections; after each perception the perceived objects,
cloud and camera image; after each plan its path and envelopes) and a
:class:`~robonav.execution.control.RunControl` (the arm and the moving obstacles as the executor
steps, paced to real time, and the clearance plot growing). **Cancel** sets its flag: the executor
brakes along the path and the run record says ``cancelled``. Data flows one way: the run calls the
GUI's observers, never the reverse.

Threads: viser serves the page on its own thread and runs GUI callbacks in its thread pool. Every
slow job (loading a scene, an episode) runs on the tab's worker thread, so the page stays
responsive; the observers run on that thread too. One playback thread advances every tab's time slider.
Every callback is guarded: an exception is shown in the page (status line + notification) and
logged to stderr, and the server keeps serving.
"""

from __future__ import annotations

import math
import sys
import threading
import time
import traceback
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from robonav.errors import InputError
from robonav.gui import geometry as geo
from robonav.gui import panels
from robonav.gui.goalcheck import GoalChecker, check_text
from robonav.execution.control import RunControl
from robonav.gui.episode import IMAGE_KINDS, EpisodeRequest, EpisodeView, agent_names, run_episode, state_layers
from robonav.planning.margins import SafetyMargins
from robonav.robot.kinematics import DEFAULT_TOOL_QUAT_WXYZ
from robonav.robot.model import load_robot
from robonav.world import workspace as ws
from robonav.world.scenarios import generate_scenario, scenario_names
from robonav.world.scene import GoalPose, Scene, load_scene
from robonav.world.simulator import CLEARANCE_RANGE_M, SimWorld, object_colour
from robonav.world.workspace import point_in_goal_region

#: The view a page opens with (base frame, metres): front-right of the robot, above the table.
INITIAL_CAMERA_POSITION = (1.30, -1.10, 0.95)
INITIAL_CAMERA_LOOK_AT = (0.30, 0.10, 0.12)
SOURCE_SCENARIO, SOURCE_FILE = "scenario", "scene file"
SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x")
#: Playback frame rate of the precomputed animation [Hz] and of the playback thread.
ANIMATION_HZ = 50.0
PLAYBACK_HZ = 30.0
#: Points of the clearance plot (the minimum is taken over every executed sample).
PLOT_SAMPLES = 600
MAX_CLOUD_POINTS = 40_000
#: Error notifications close themselves after this long [s] (the status line keeps the message).
ERROR_NOTICE_S = 20.0
#: Floor returns (below this height [m]) and points beyond this radius from the base [m] are not drawn
#: when the cloud includes the floor (they would cover the view).
FLOOR_POINTS_Z_M = 0.008
CLOUD_RADIUS_M = 1.4

#: Runs going on at once across the server (each tab runs one at a time).
MAX_RUNS = 2
#: A live run's execution is paced to this factor of real time (1.0: the arm moves as fast as the
#: real one would; the simulated motion is the same, only watchable and cancellable by hand).
LIVE_REALTIME = 1.0
#: The executor reports the arm every this many control steps (2 ms each: 25 Hz of execution time) ...
LIVE_MOTION_EVERY_STEPS = 20
#: ... and the page is updated at most this often [Hz].
LIVE_GUI_HZ = 15.0

COL_TRUE_OBJECT_ALPHA = 1.0
COL_PERCEIVED = (40, 110, 230)
COL_ENVELOPE = (255, 150, 30)
COL_PLANNED = (255, 120, 0)
COL_EXECUTED = (20, 170, 80)
COL_GOAL = (220, 30, 60)
COL_WORKSPACE = (120, 120, 200)
COL_OCCUPIED = (200, 40, 40)
COL_UNKNOWN = (150, 150, 160)
COL_MOVING_PATH = (160, 60, 200)
#: A moving obstacle's path is drawn over this much execution time [s] from the start.
MOVING_PATH_S = 20.0
#: The camera panel's image size (width, height) [px]: the frame decimated to about this.
IMAGE_PANEL_PX = (320, 240)
#: The layer checkboxes (all on but the labels).
LAYERS = ("true objects", "perceived objects", "inflated envelopes", "occupancy belief", "moving paths",
          "tracks", "point cloud", "camera", "camera image", "planned path", "executed path", "workspace")
#: The camera tracker's tracks during a live run: their volume (orange) and predicted travel.
COL_TRACK = (235, 120, 20)
#: A track primitive farther than this from the base is a reserved one parked unused [m].
TRACK_PARKED_M = 5.0
#: The margins' moving-obstacle horizon H [s] the tracks' predicted travel is drawn over.
TRACK_HORIZON_S = SafetyMargins().moving_horizon_s


@dataclass(frozen=True)
class SceneChoice:
    """Where the scene comes from: a scenario + seed, or a scene file."""

    scenario: str | None = "S4"
    seed: int = 0
    path: str | None = None

    @property
    def label(self) -> str:
        return f"file {Path(self.path).name}" if self.path else f"{self.scenario} seed {self.seed}"

    def load(self) -> Scene:
        if self.path:
            return load_scene(self.path)

        return generate_scenario(self.scenario, self.seed)


@dataclass
class _Animation:
    """The executed motion resampled at ``ANIMATION_HZ``: body poses and obstacle positions."""

    t: np.ndarray                                   # (F,) [s]
    bodies: dict[str, np.ndarray]                   # name -> (F, 7): x y z qw qx qy qz
    obstacles: dict[str, np.ndarray]                # moving object id -> (F, 3)
    clearance_t: np.ndarray                         # plot samples [s]
    clearance_true: np.ndarray                      # [m]

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0


@dataclass
class _Live:
    """A run going on: its decisions so far (JSON step records), its layers, the clearance samples."""

    view: EpisodeView
    decisions: list = field(default_factory=list)
    t: list = field(default_factory=list)             # execution clock [s]
    clearance: list = field(default_factory=list)     # true clearance there [m]
    shown_at: float = 0.0                             # time.monotonic() of the last page update
    tracks_shown_at: float = 0.0                      # ... and of the last tracks layer update


class RoboNavGui:
    """The viser server. ``start()`` returns once it listens; ``stop()`` shuts it down.

    Every browser tab (viser client) gets its own :class:`Session`: its own scene, goal, run and
    playback, drawn with the client's own scene and GUI handles. At most ``max_runs`` runs go on at
    once across the server (each an agent episode on its tab's worker thread); a tab that asks for
    one more is told so and nothing runs. ``replay``: a finished run every tab opens with."""

    def __init__(self, scene: Scene, choice: SceneChoice, *, agent: str = "rules", host: str = "127.0.0.1",
                 port: int = 8080, memory: str | None = None, velocity_scale: float | None = None,
                 episode_fn: Callable[[EpisodeRequest], EpisodeView] = run_episode, max_runs: int = MAX_RUNS,
                 replay: EpisodeView | None = None, realtime: float | None = LIVE_REALTIME):
        if int(max_runs) < 1:
            raise InputError(f"--max-runs must be >= 1, got {max_runs}")
        self.host, self.port = host, port
        self.agent, self.memory, self.velocity_scale = agent, memory, velocity_scale
        self.episode_fn = episode_fn
        self.scene, self.choice, self.replay = scene, choice, replay
        self.max_runs, self.realtime = int(max_runs), realtime
        self._runs = threading.BoundedSemaphore(self.max_runs)
        self._sessions: dict[int, Session] = {}
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self.robot_visuals = None
        self.server = None

    # ------------------------------------------------------------------------------ lifecycle
    def start(self) -> "RoboNavGui":
        try:
            import viser
        except ImportError as e:  # the optional GUI extra
            raise InputError("the GUI needs viser: pip install 'robonav[gui]'") from e
        self.viser = viser
        import contextlib
        import io

        with contextlib.redirect_stdout(io.StringIO()):   # viser prints its own URL box; the CLI prints ours
            self.server = viser.ViserServer(host=self.host, port=self.port, label="RoboNav-Arm", verbose=False)
        bound = self.server.get_port()
        if self.port != 0 and bound != self.port:
            # viser moves to the next free port silently; a user who asked for one port gets it or an error
            self.server.stop()
            raise InputError(f"--port {self.port}: already in use on {self.host} (choose another, or 0 for any free port)")
        self.port = bound
        self.server.scene.set_up_direction("+z")
        self.server.initial_camera.position = INITIAL_CAMERA_POSITION
        self.server.initial_camera.look_at = INITIAL_CAMERA_LOOK_AT
        sc = self.server.scene      # what every tab sees alike
        sc.add_grid("/grid", width=2.4, height=2.4, cell_size=0.1, section_size=0.5, position=(0.3, 0.0, 0.0),
                    plane_color=(245, 245, 245), plane_opacity=0.5)
        sc.add_frame("/base_frame", axes_length=0.12, axes_radius=0.004)
        self.robot_visuals = geo.robot_visuals(load_robot().model)
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        threading.Thread(target=self._playback_loop, name="robonav-gui-playback", daemon=True).start()
        return self

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"

    def stop(self) -> None:
        self._stop.set()
        with self._lock:
            sessions = list(self._sessions.values())
        for session in sessions:
            session.close()
        if self.server is not None:
            self.server.stop()

    def _on_connect(self, client) -> None:
        session = Session(self, client)
        with self._lock:
            self._sessions[client.client_id] = session
        try:
            session.start()
        except Exception as e:  # noqa: BLE001 - shown to that tab; the server keeps serving
            session._error(e)

    def _on_disconnect(self, client) -> None:
        with self._lock:
            session = self._sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    def try_start_run(self) -> bool:
        """Take one of the server's ``max_runs`` run slots (False: all are taken)."""
        return self._runs.acquire(blocking=False)

    def end_run(self) -> None:
        self._runs.release()

    def _playback_loop(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(1.0 / PLAYBACK_HZ):
            now = time.monotonic()
            dt, last = now - last, now
            with self._lock:
                sessions = list(self._sessions.values())
            for session in sessions:
                session.playback_tick(dt)


class Session:
    """One browser tab: its controls, panels and 3D scene (the client's own handles), its scene,
    goal, run and playback. Slow jobs run on the session's own worker thread, one at a time."""

    def __init__(self, app: RoboNavGui, client):
        self.app, self.client = app, client
        self._viser = app.viser
        self.agent, self.memory, self.velocity_scale = app.agent, app.memory, app.velocity_scale
        self.episode_fn = app.episode_fn
        self._scene, self._choice = app.scene, app.choice
        self._lock = threading.RLock()
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"robonav-gui-{client.client_id}")
        self._busy = False
        self._playing = False
        self._anim: _Animation | None = None
        self._view: EpisodeView | None = None
        self._control: RunControl | None = None
        self._live: _Live | None = None
        self._run_nodes: dict[str, object] = {}
        self._object_nodes: dict[str, object] = {}
        self._label_nodes: dict[str, object] = {}
        self._robot_frames: dict[str, object] = {}
        self._log_lines: list[str] = []
        self._pick_meshes: dict[str, geo.Mesh] = {}
        self._checker: GoalChecker | None = None
        self._check_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"robonav-goal-{client.client_id}")
        self._rgb: np.ndarray | None = None          # the camera image shown (the kind chosen)
        self._images: dict[str, np.ndarray] = {}     # the last perception's images by kind
        self._moving_nodes: list = []

    def start(self) -> None:
        self.client.gui.configure_theme(control_width="medium", show_share_button=False, show_logo=False,
                                        brand_color=(30, 100, 200))
        self._build_controls()
        self._build_results()
        self._build_static_scene()
        self._apply_scene(self._scene, self._choice)
        if self.app.replay is not None:
            self.goal_in.value = tuple(float(v) for v in self.app.replay.record["goal"])
            self._show_run(self.app.replay)
            self._status(f"Opened a finished run: {panels.result_headline(self.app.replay.record)[0]}. "
                         "Use the time slider to scrub.", "ok")

    def close(self) -> None:
        if self._control is not None:
            self._control.cancel()        # a tab that goes away stops its arm
        self._worker.shutdown(wait=False, cancel_futures=True)
        self._check_pool.shutdown(wait=False, cancel_futures=True)

    # ------------------------------------------------------------------------------- helpers
    def _guard(self, fn: Callable) -> Callable:
        """Wrap a GUI callback: any exception goes to the page and stderr, never kills the server."""

        def wrapped(*args, **kwargs):
            try:
                return fn(*args, **kwargs)
            except Exception as e:  # noqa: BLE001 - shown to the user
                self._error(e)

        return wrapped

    def _error(self, e: BaseException | str) -> None:
        if isinstance(e, BaseException):
            msg = str(e) if isinstance(e, InputError) else f"{type(e).__name__}: {e}"
            if not isinstance(e, InputError):
                traceback.print_exception(type(e), e, e.__traceback__, file=sys.stderr)
        else:
            msg = e
        print(f"robonav gui: error: {msg}", file=sys.stderr, flush=True)
        self._status(f"Error: {msg}", "error")
        for client in (self.client,):
            try:
                client.add_notification("Error", msg[:500], color="red", with_close_button=True,
                                        auto_close_seconds=ERROR_NOTICE_S)
            except Exception:  # noqa: BLE001 - a disconnected client
                pass

    def _status(self, text: str, kind: str = "info") -> None:
        self.status_html.content = panels.status_html(text, kind)

    def _submit(self, label: str, job: Callable[[], None]) -> Future | None:
        """Run ``job`` on the worker thread; one job at a time, buttons disabled meanwhile."""
        with self._lock:
            if self._busy:
                self._status("Busy: wait for the current job to finish.", "busy")
                return None
            self._busy = True
        self._set_controls_enabled(False)
        t0 = time.monotonic()
        self._status(f"{label} ...", "busy")
        self.progress.visible = True
        done = threading.Event()

        def ticker():
            while not done.wait(0.5):
                self._status(f"{label} ... {time.monotonic() - t0:.1f} s", "busy")

        threading.Thread(target=ticker, daemon=True).start()

        def run():
            try:
                job()
            except Exception as e:  # noqa: BLE001 - shown to the user
                done.set()
                self._error(e)
            else:
                done.set()
            finally:
                self.progress.visible = False
                with self._lock:
                    self._busy = False
                self._set_controls_enabled(True)

        return self._worker.submit(run)

    def _set_controls_enabled(self, enabled: bool) -> None:
        for h in (self.btn_plan, self.btn_reset, self.btn_load, self.source, self.scenario, self.seed_in,
                  self.file_in, self.agent_in):
            h.disabled = not enabled

    # --------------------------------------------------------------------------------- layout
    def _build_controls(self) -> None:
        gui = self.client.gui
        gui.main_panel.dock_left()
        gui.main_panel.set_width(330)
        with gui.add_folder("Scene"):
            self.source = gui.add_dropdown("Source", (SOURCE_SCENARIO, SOURCE_FILE),
                                           initial_value=SOURCE_FILE if self._choice.path else SOURCE_SCENARIO)
            self.scenario = gui.add_dropdown("Scenario", scenario_names(), initial_value=(self._choice.scenario or "S4").upper(),
                                             hint="S1 empty, S2 outside only, S3 sparse, S4 dense, S5 dense + moving")
            self.seed_in = gui.add_number("Seed", int(self._choice.seed), min=0, step=1,
                                          hint="scenario seed, also the run's seed")
            self.file_in = gui.add_text("Scene file", self._choice.path or "", hint="a robonav-scene/1 JSON file")
            self.btn_load = gui.add_button("Load scene", icon=self._viser.Icon.REFRESH)
            self.scene_info = gui.add_html("")
        with gui.add_folder("Goal"):
            self.goal_pick = gui.add_dropdown("Scene goal", ("custom",), initial_value="custom")
            self.goal_in = gui.add_vector3("Goal x y z [m]", (0.36, 0.64, 0.10), step=0.005,
                                           hint="TCP target in the base frame")
            self.btn_pick = gui.add_button("Pick goal in 3D", icon=self._viser.Icon.POINTER,
                                           hint="then click a surface in the 3D view (an object, the floor): the "
                                                f"goal goes {geo.PICK_STANDOFF_M * 100:.0f} cm off it along its normal")
            self.goal_note = gui.add_html("")
            self.goal_check_html = gui.add_html("")
        with gui.add_folder("Agent"):
            names = agent_names()
            self.agent_in = gui.add_dropdown("Agent", names, initial_value=self.agent if self.agent in names else names[0])
            self.vel_override = gui.add_checkbox(
                "Override velocity", self.velocity_scale is not None,
                hint="force the velocity scale instead of the agent's choice")
            self.vel_in = gui.add_slider("Velocity scale", 0.05, 1.0, 0.05,
                                         self.velocity_scale if self.velocity_scale is not None else 0.5,
                                         disabled=self.velocity_scale is None)
        self.btn_plan = gui.add_button("Plan & execute", color="green", icon=self._viser.Icon.PLAYER_PLAY)
        self.btn_cancel = gui.add_button("Cancel", color="red", icon=self._viser.Icon.PLAYER_STOP, disabled=True,
                                         hint="stop the arm safely (it brakes along its path) and end the run")
        self.btn_reset = gui.add_button("Reset", color="gray", icon=self._viser.Icon.ARROW_BACK_UP)
        self.progress = gui.add_progress_bar(100.0, animated=True, visible=False)
        self.status_html = gui.add_html(panels.status_html("Idle."))
        with gui.add_folder("Playback"):
            self.t_slider = gui.add_slider("Time [s]", 0.0, 1.0, 0.01, 0.0, disabled=True)
            self.btn_play = gui.add_button("Play", icon=self._viser.Icon.PLAYER_PLAY, disabled=True)
            self.speed_in = gui.add_dropdown("Speed", SPEEDS, initial_value="1x")
            self.loop_in = gui.add_checkbox("Loop", False)
            self.time_note = gui.add_html("")
        with gui.add_folder("Layers"):      # open: the operator toggles them while watching
            self.layers = {name: gui.add_checkbox(name, True) for name in LAYERS}
            self.layers["object labels"] = gui.add_checkbox("object labels", False)
            self.image_kind = gui.add_dropdown("Camera shows", IMAGE_KINDS, initial_value=IMAGE_KINDS[0],
                                               hint="the last perception's RGB image, its depth (near yellow, far "
                                                    "blue), or its mask (instances coloured, robot pixels blue-grey)")
            self.image_panel = gui.add_image(np.zeros((IMAGE_PANEL_PX[1], IMAGE_PANEL_PX[0], 3), np.uint8),
                                             label="camera", visible=False)
            self.cloud_note = gui.add_html("")
            self.layers_note = gui.add_html("")
            self.tracks_note = gui.add_html("")

        self.btn_load.on_click(self._guard(lambda _: self._on_load()))
        self.btn_plan.on_click(self._guard(lambda _: self._on_plan()))
        self.btn_reset.on_click(self._guard(lambda _: self._on_reset()))
        self.btn_cancel.on_click(self._guard(lambda _: self._on_cancel()))
        self.btn_pick.on_click(self._guard(lambda _: self._on_pick()))
        self.btn_play.on_click(self._guard(lambda _: self._toggle_play()))
        self.goal_pick.on_update(self._guard(lambda _: self._on_goal_pick()))
        self.goal_in.on_update(self._guard(lambda _: self._on_goal_changed()))
        self.vel_override.on_update(self._guard(lambda _: setattr(self.vel_in, "disabled", not self.vel_override.value)))
        self.t_slider.on_update(self._guard(lambda _: self._show_time(float(self.t_slider.value))))
        self.source.on_update(self._guard(lambda _: self._sync_source_fields()))
        for cb in self.layers.values():
            cb.on_update(self._guard(lambda _: self._apply_layers()))
        self.image_kind.on_update(self._guard(lambda _: self._show_image()))
        self._sync_source_fields()

    def _build_results(self) -> None:
        """Right side: the result (verdict, metrics, clearance plot) above the agent's trace and memory."""
        gui = self.client.gui
        uplot = self._viser.uplot
        top = gui.add_panel()
        top.dock_right()
        top.set_width(410)
        with top.add_tab("Result", self._viser.Icon.CHECKLIST):
            self.result_html = gui.add_html(panels.result_html(None))
            x = np.array([0.0, 1.0])
            self.plot = gui.add_uplot(
                (x, np.full(2, np.nan), np.full(2, np.nan), np.full(2, np.nan)),
                (uplot.Series(label="t"),
                 uplot.Series(label="true", stroke="#1a7f37", width=2),
                 uplot.Series(label="believed \u03c6", stroke="#0969da", width=1.5),
                 uplot.Series(label="\u03b4", stroke="#cf222e", width=1.5, dash=(6.0, 4.0))),
                legend=uplot.Legend(live=False),
                scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
                axes=(uplot.Axis(label="time [s]"), uplot.Axis(label="clearance [m]")),
                title="Clearance over time", aspect=2.2)
            self.clearance_note = gui.add_html('<div style="font-size:0.8em;color:#666">No run yet.</div>')
        bottom = gui.add_panel()
        bottom.dock_below(top)
        with bottom.add_tab("Decisions", self._viser.Icon.ROUTE):
            self.decisions_html = gui.add_html(panels.decisions_html(None))
            self.log_html = gui.add_html(panels.log_html([]))
        with bottom.add_tab("Memory", self._viser.Icon.DATABASE):
            self.memory_html = gui.add_html(panels.memory_html(None))
        self.results_panel, self.trace_panel = top, bottom

    def _build_static_scene(self) -> None:
        sc = self.client.scene      # this tab's own nodes (the grid and base frame are the server's)
        f = geo.camera_frustum()
        self.camera_node = sc.add_camera_frustum("/camera", fov=f.fov_rad, aspect=f.aspect, scale=0.12,
                                                 color=(60, 60, 60), position=f.position, wxyz=f.wxyz,
                                                 thickness=0.004)
        sc.add_label("/camera/label", "RGB-D camera", position=(0.0, -0.05, 0.0))
        # the goal region the scenarios draw goals from, drawn at z = 0 (radius 0.30-0.75 m, +-90 deg)

        segs = []
        for r in (ws.R_MIN_M, ws.R_MAX_M):
            a = np.linspace(-ws.AZIMUTH_MAX_RAD, ws.AZIMUTH_MAX_RAD, 64)
            p = np.stack([r * np.cos(a), r * np.sin(a), np.full_like(a, 0.002)], axis=1)
            segs.append(np.stack([p[:-1], p[1:]], axis=1))
        for a in (-ws.AZIMUTH_MAX_RAD, ws.AZIMUTH_MAX_RAD):
            d = np.array([math.cos(a), math.sin(a), 0.0])
            segs.append(np.array([[ws.R_MIN_M * d + [0, 0, 0.002], ws.R_MAX_M * d + [0, 0, 0.002]]]))
        self.workspace_node = sc.add_line_segments("/workspace", np.concatenate(segs), COL_WORKSPACE, thickness=0.003)
        # the robot: one frame per body, its visual geoms merged per colour underneath

        for bv in self.app.robot_visuals:
            frame = sc.add_frame(f"/robot/{bv.name}", show_axes=False)
            for k, (rgb, alpha, (v, fcs)) in enumerate(bv.meshes):
                sc.add_mesh_simple(f"/robot/{bv.name}/m{k}", v, fcs, color=rgb, opacity=None if alpha >= 1 else alpha,
                                   flat_shading=False)
            self._robot_frames[bv.name] = frame
        self.goal_node = sc.add_icosphere("/goal", radius=0.014, color=COL_GOAL, position=(0.36, 0.64, 0.10))
        self.goal_axes = sc.add_frame("/goal/axes", axes_length=0.06, axes_radius=0.0025)
        sc.on_click()(self._guard(self._on_scene_click))
        self._pick_active = False

    # ------------------------------------------------------------------------------ the scene
    def _apply_scene(self, scene: Scene, choice: SceneChoice) -> None:
        """Show a (new) scene: true objects, robot at the start, goals; clears the last run."""
        world = SimWorld(scene)
        replay = geo.Replay(world)
        start_q = scene.start_q(load_robot())
        with self._lock:
            self._scene, self._choice = scene, choice
            self._world, self._replay, self._start_q = world, replay, start_q
        self._clear_run()
        sc = self.client.scene
        for node in self._object_nodes.values():
            node.remove()
        self._object_nodes, self._label_nodes = {}, {}
        for node in self._moving_nodes:
            node.remove()
        self._moving_nodes = []
        pick_meshes = {}
        for i, obj in enumerate(scene.objects):
            drawn = geo.scene_object_shape(obj)      # primitives and mesh objects alike
            v, f = drawn.mesh
            pick_meshes[obj.id] = drawn.world_mesh
            rgb = tuple(int(255 * c) for c in object_colour(obj.label, i))
            frame = sc.add_frame(f"/objects/{obj.id}", show_axes=False, position=drawn.position, wxyz=drawn.wxyz)
            sc.add_mesh_simple(f"/objects/{obj.id}/mesh", v, f, color=rgb, flat_shading=drawn.flat_shading)
            label = f"{obj.id}: {obj.label}" + (" (moving)" if obj.moving else "")
            self._label_nodes[obj.id] = sc.add_label(f"/objects/{obj.id}/label", label[:60],
                                                     position=(0.0, 0.0, drawn.top_m + 0.02),
                                                     visible=self.layers["object labels"].value)
            self._object_nodes[obj.id] = frame
            if obj.moving:      # where it goes over the first MOVING_PATH_S of execution
                pts = np.array([obj.position_at(float(t)) for t in np.linspace(0.0, MOVING_PATH_S, 61)])
                pts[:, 2] += 0.003
                self._moving_nodes.append(sc.add_line_segments(f"/moving/{obj.id}", np.stack([pts[:-1], pts[1:]], axis=1),
                                                               COL_MOVING_PATH, thickness=0.004))
        with self._lock:
            self._pick_meshes, self._checker = pick_meshes, None
        self._show_robot_q(start_q)
        goals = [scene.goal(i) for i in range(len(scene.goals))]
        options = ["custom"] + [f"{i}: ({g.position[0]:.3f}, {g.position[1]:.3f}, {g.position[2]:.3f})"
                                for i, g in enumerate(goals)]
        self.goal_pick.value = "custom"           # before the options change: never an index the scene lacks
        self.goal_pick.options = tuple(options)
        if goals:
            self.goal_pick.value = options[1]
            self._on_goal_pick()                  # also when the value string did not change
        else:
            self._on_goal_changed()
        moving = len(scene.moving_objects)
        self.scene_info.content = (f'<div style="font-size:0.78em;color:#444">Loaded <b>{panels.esc(scene.name)}</b> '
                                   f'({panels.esc(choice.label)}): {len(scene.objects)} objects'
                                   f'{f", {moving} moving" if moving else ""}, {len(goals)} goals.</div>')
        self._apply_layers()
        self._status(f"Scene {scene.name} loaded. Set a goal and press Plan & execute.", "ok")

    def _sync_source_fields(self) -> None:
        from_file = self.source.value == SOURCE_FILE
        self.file_in.visible = from_file
        self.scenario.visible = not from_file

    def _choice_from_controls(self) -> SceneChoice:
        if self.source.value == SOURCE_FILE:
            path = self.file_in.value.strip()
            if not path:
                raise InputError("Scene file: enter the path of a robonav-scene/1 JSON file")
            return SceneChoice(scenario=None, seed=int(self.seed_in.value), path=path)
        seed = self.seed_in.value
        if not float(seed).is_integer() or seed < 0:
            raise InputError(f"Seed must be a non-negative integer, got {seed}")
        return SceneChoice(scenario=self.scenario.value, seed=int(seed))

    def _on_load(self) -> None:
        choice = self._choice_from_controls()
        self._submit(f"Loading {choice.label}", lambda: self._apply_scene(choice.load(), choice))

    # ------------------------------------------------------------------------------- the goal
    def _goal(self) -> GoalPose:
        x, y, z = (float(v) for v in self.goal_in.value)
        if not all(math.isfinite(v) for v in (x, y, z)):
            raise InputError(f"Goal: expected 3 finite numbers, got {self.goal_in.value}")
        if self.goal_pick.value != "custom":
            idx = int(self.goal_pick.value.split(":")[0])
            g = self._scene.goal(idx)
            if np.allclose(g.position, (x, y, z), atol=5e-4):
                return g        # keep the scene goal's own orientation, if it has one
        return GoalPose(position=(x, y, z))

    def _on_goal_pick(self) -> None:
        if self.goal_pick.value == "custom":
            return
        idx = int(self.goal_pick.value.split(":")[0])
        self.goal_in.value = tuple(float(v) for v in self._scene.goal(idx).position)

    def _on_goal_changed(self) -> None:
        p = np.array([float(v) for v in self.goal_in.value])
        self.goal_node.position = p
        g = None
        if self.goal_pick.value != "custom":
            g = self._scene.goal(int(self.goal_pick.value.split(":")[0]))
            if not np.allclose(g.position, p, atol=5e-4):
                self.goal_pick.value = "custom"
                g = None
        quat = g.quat_wxyz if g is not None and g.quat_wxyz is not None else DEFAULT_TOOL_QUAT_WXYZ
        self.goal_axes.wxyz = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
        if point_in_goal_region(p):
            self.goal_note.content = ""
        else:
            self.goal_note.content = ('<div style="font-size:0.78em;color:#bc4c00">Outside the goal region the '
                                      'scenarios use (r 0.30-0.75 m, z 0.05-0.40 m, in front): the agent may refuse it.</div>')
        self._check_goal()

    def _check_goal(self) -> None:
        """Show the goal's reachability and clearance (on the tab's goal-check thread; the latest goal wins)."""
        try:
            goal = self._goal()
        except InputError as e:
            self.goal_check_html.content = panels.status_html(str(e), "error")
            return
        self.goal_check_html.content = ('<div id="robonav-goalcheck" data-state="checking" '
                                        'style="font-size:0.78em;color:#666">Checking the goal ...</div>')

        def job():
            if not np.allclose(self._goal().position, goal.position):
                return              # a newer goal is queued
            with self._lock:
                checker, scene, start_q, seed = self._checker, self._scene, self._start_q, self._choice.seed
            if checker is None or checker.scene is not scene:
                checker = GoalChecker(scene, start_q, seed)
                with self._lock:
                    if self._scene is scene:
                        self._checker = checker
            c = checker.check(goal)
            if not np.allclose(self._goal().position, goal.position):
                return
            colour = "#1a7f37" if c.valid and (c.clearance_m is None or c.clearance_m > 0) else "#bc4c00"
            clear = "" if c.clearance_m is None else f'{c.clearance_m:.4f}'
            self.goal_check_html.content = (
                f'<div id="robonav-goalcheck" data-state="done" data-reachable="{int(c.reachable)}" '
                f'data-valid="{c.valid}" data-clearance="{clear}" style="font-size:0.78em;color:{colour}">'
                f'Goal {panels.esc(check_text(c), 400)}</div>')

        def guarded():
            try:
                job()
            except Exception as e:  # noqa: BLE001 - shown to the user
                self._error(e)

        self._check_pool.submit(guarded)

    def _on_pick(self) -> None:
        self._pick_active = not self._pick_active
        self.btn_pick.label = "Click in the 3D view (cancel)" if self._pick_active else "Pick goal in 3D"
        if self._pick_active:
            self._status("Click a surface in the 3D view (an object or the floor) to put the goal just off it.", "busy")

    def _on_scene_click(self, event) -> None:
        """A click in pick mode: the goal goes ``PICK_STANDOFF_M`` off the first surface the click's
        ray meets (a true object as shown, or the floor), along that surface's normal."""
        if not self._pick_active:
            return
        with self._lock:
            meshes = dict(self._pick_meshes) if self.layers["true objects"].value else {}
        hit = geo.pick_surface(event.ray_origin, event.ray_direction, meshes, floor_z=0.0)
        if hit is None:
            self._status("That click meets no surface (no object, not the floor); click on one.", "error")
            return
        p = hit.goal()
        self._pick_active = False
        self.btn_pick.label = "Pick goal in 3D"
        self.goal_pick.value = "custom"
        self.goal_in.value = tuple(round(float(v), 4) for v in p)
        what = "the floor" if hit.target == "floor" else f"object {hit.target}"
        self._status(f"Goal set {geo.PICK_STANDOFF_M * 100:.0f} cm off {what} at ({hit.point[0]:.3f}, "
                     f"{hit.point[1]:.3f}, {hit.point[2]:.3f}) m: ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m.", "ok")

    # -------------------------------------------------------------------------------- the run
    def _request(self, control: RunControl | None = None, observer: Callable | None = None) -> EpisodeRequest:
        velocity = float(self.vel_in.value) if self.vel_override.value else None
        return EpisodeRequest(scene=self._scene, goal=self._goal(), agent=self.agent_in.value,
                              seed=int(self._choice.seed), velocity_scale=velocity, memory=self.memory,
                              scenario=None if self._choice.path else self._choice.scenario, log=self._agent_log,
                              control=control, observer=observer)

    def _agent_log(self, msg: str) -> None:
        """The agent's progress lines (``robonav run``'s log), shown live in the page."""
        line = " ".join(str(msg).split())[:300]
        with self._lock:
            self._log_lines.append(line)
            lines = list(self._log_lines)[-40:]
        self.log_html.content = panels.log_html(lines)
        self._status(f"Agent: {line}", "busy")

    def _on_plan(self) -> None:
        choice = self._choice_from_controls()
        goal = self._goal()    # validate now, on the callback, so a bad goal is reported at once
        if self._busy:
            self._status("Busy: wait for the current job to finish.", "busy")
            return
        if not self.app.try_start_run():
            msg = (f"The server is running {self.app.max_runs} run(s) already, its limit (--max-runs); "
                   "press Plan & execute again when one has finished.")
            self._status(msg, "error")
            self.client.add_notification("Server busy", msg, color="orange", with_close_button=True,
                                         auto_close_seconds=ERROR_NOTICE_S)
            return

        def job():
            try:
                if choice != self._choice:    # the scene controls changed since the last load
                    self._apply_scene(choice.load(), choice)
                    self.goal_pick.value = "custom"
                    self.goal_in.value = tuple(goal.position)
                control = RunControl(on_motion=self._live_motion, on_tracks=self._live_tracks,
                                     motion_every_steps=LIVE_MOTION_EVERY_STEPS, realtime=self.app.realtime)
                request = self._request(control, self._live_step)
                self._clear_run()
                with self._lock:
                    self._log_lines = []
                    self._live = _Live(view=EpisodeView(record={}, executed_t=np.zeros(0), executed_q=np.zeros((0, 7))))
                    self._control = control
                self.btn_cancel.disabled = False
                self._status(f"Running the {request.agent} agent ...", "busy")
                t0 = time.monotonic()
                view = self.episode_fn(request)
                view.wall_time_s = time.monotonic() - t0
                with self._lock:
                    self._live, self._control = None, None
                self.btn_cancel.disabled = True
                self._show_run(view)
            finally:
                with self._lock:
                    self._live, self._control = None, None
                self.btn_cancel.disabled = True
                self.app.end_run()

        self._playing = False
        if self._submit(f"Perceiving, deciding, planning and executing ({self.agent_in.value})", job) is None:
            self.app.end_run()

    def _on_cancel(self) -> None:
        control = self._control
        if control is None:
            return
        control.cancel()
        self.btn_cancel.disabled = True
        self._status("Cancelling: the arm brakes along its path, then the run ends.", "busy")

    # ------------------------------------------------------------------- the run, live
    def _live_step(self, phase: str, rec, st) -> None:
        """The agent's observer (on the run's thread): a decision taken ("decided") or its tool done
        ("finished"): the decisions table gets the row; a perception or a plan redraws its layers."""
        live = self._live
        if live is None:
            return
        row = rec.to_json()
        with self._lock:
            if live.decisions and live.decisions[-1].get("step") == row.get("step"):
                live.decisions[-1] = row
            else:
                live.decisions.append(row)
            rows = list(live.decisions)
        self.decisions_html.content = panels.decisions_html({"decisions": rows})
        if phase == "finished" and rec.tool in ("env", "plan", "observe"):
            view = state_layers(live.view, st, rows)
            self._draw_layers(view)
            self._apply_layers()

    def _live_motion(self, t: float, q: np.ndarray) -> None:
        """The executor's motion observer (on the run's thread): the arm, the moving obstacles and
        the growing clearance plot, at most ``LIVE_GUI_HZ`` page updates a second."""
        live = self._live
        if live is None:
            return
        t_true = self._replay.true_clearance(q, t)
        live.t.append(t)
        live.clearance.append(t_true)
        now = time.monotonic()
        if now - live.shown_at < 1.0 / LIVE_GUI_HZ:
            return
        live.shown_at = now
        self._show_robot_q(q, t)
        self._move_obstacles(t)
        ct, cv = np.asarray(live.t), np.asarray(live.clearance)
        self._set_plot(ct, [cv], [self._viser.uplot.Series(label="true", stroke="#1a7f37", width=2)])
        self.clearance_note.content = (f'<div id="robonav-live" data-samples="{len(ct)}" data-t="{t:.4f}" '
                                       f'style="font-size:0.78em;color:#444">Live: t = {t:.2f} s, true clearance '
                                       f'{t_true * 1000:.1f} mm ({len(ct)} samples).</div>')

    def _live_tracks(self, t: float, prims: list) -> None:
        """The executor's obstacle updates (on the run's thread): the camera tracker's tracks as planning
        sees them -- each volume at the centre of its predicted sweep over the margins' horizon H, and
        the predicted travel over H (estimate - v H / 2 to + v H / 2) -- at most ``LIVE_GUI_HZ`` a second."""
        live = self._live
        if live is None:
            return
        now = time.monotonic()
        if now - live.tracks_shown_at < 1.0 / LIVE_GUI_HZ:
            return
        live.tracks_shown_at = now
        tracks = [p for p in prims if float(np.hypot(p.position[0], p.position[1])) < TRACK_PARKED_M]
        sc = self.client.scene
        self._remove_nodes(("/tracks",))
        visible = self.layers["tracks"].value
        words = []
        for k, p in enumerate(tracks):
            v, f = geo.object_world_mesh(p.shape, p.dims, p.position, float(p.yaw))
            self._keep(sc.add_mesh_simple(f"/tracks/t{k}", v, f, color=COL_TRACK, opacity=0.4, flat_shading=True,
                                          cast_shadow=False, visible=visible))
            vel = np.asarray(p.velocity, dtype=float)
            half = 0.5 * TRACK_HORIZON_S * vel
            c = np.asarray(p.position, dtype=float) + [0.0, 0.0, p.height + 0.01]
            self._keep(sc.add_line_segments(f"/tracks/v{k}", np.array([[c - half, c + half]]), COL_TRACK,
                                            thickness=0.006, visible=visible))
            words.append(f"{panels.esc(p.id, 24)} {float(np.hypot(vel[0], vel[1])):.2f} m/s "
                         f"&plusmn;{(p.track_std_m or 0.0) * 100:.1f} cm")
        self.tracks_note.content = (f'<div id="robonav-tracks" data-tracks="{len(tracks)}" data-t="{t:.3f}" '
                                    f'style="font-size:0.75em;color:#666">Tracks (camera) at t = {t:.2f} s: '
                                    + ("; ".join(words) or "none") + "</div>")

    def _on_reset(self) -> None:
        self._playing = False
        self._clear_run()
        self._show_robot_q(self._start_q)
        self._move_obstacles(0.0)
        self._status("Reset: the robot is at the start; the last run is cleared.", "info")

    def _remove_nodes(self, prefixes: tuple[str, ...] = ("/",)) -> None:
        with self._lock:
            names = [n for n in self._run_nodes if n.startswith(prefixes)]
            nodes = [self._run_nodes.pop(n) for n in names]
        for node in nodes:
            try:
                node.remove()
            except Exception:  # noqa: BLE001 - already gone
                pass

    def _keep(self, node) -> None:
        with self._lock:
            self._run_nodes[node.name] = node

    def _clear_run(self) -> None:
        self._remove_nodes()
        with self._lock:
            self._anim, self._view = None, None
        self._playing = False
        self.btn_play.label = "Play"
        self.btn_play.disabled = True
        self.t_slider.disabled = True
        self.t_slider.value = 0.0
        self.time_note.content = ""
        self.result_html.content = panels.result_html(None)
        self.decisions_html.content = panels.decisions_html(None)
        self.memory_html.content = panels.memory_html(None)
        self.clearance_note.content = '<div style="font-size:0.8em;color:#666">No run yet.</div>'
        self.cloud_note.content = ""
        self.layers_note.content = ""
        self.tracks_note.content = ""
        self._clear_plot()
        # every episode starts from the scene's start (as robonav run does): show the robot there
        self._show_robot_q(self._start_q)
        self._move_obstacles(0.0)

    def _clear_plot(self) -> None:
        n = len(self.plot.series)
        self.plot.data = (np.array([0.0, 1.0]),) + tuple(np.full(2, np.nan) for _ in range(n - 1))

    def _show_image(self) -> None:
        """The chosen kind of the last perception's camera image in the frustum and the camera panel."""
        img = self._images.get(self.image_kind.value) if self._images else None
        if img is None:
            return
        self._rgb = np.asarray(img, dtype=np.uint8)
        on = self.layers["camera image"].value
        if on:
            self.camera_node.image = self._rgb
        step = max(1, int(round(self._rgb.shape[1] / IMAGE_PANEL_PX[0])))
        self.image_panel.image = np.ascontiguousarray(self._rgb[::step, ::step])
        self.image_panel.visible = bool(on)

    def _draw_layers(self, view: EpisodeView) -> None:
        """Perceived objects, their inflated envelopes, the point cloud, the camera image and the
        planned TCP paths of ``view`` (replacing the ones drawn before)."""
        sc = self.client.scene
        self._remove_nodes(("/perceived", "/envelopes", "/belief", "/perception", "/paths/planned"))
        for k, obj in enumerate(view.perceived):
            shape, dims, yaw = geo.object_dims(obj)
            v, f = geo.object_world_mesh(shape, dims, obj["position"], yaw)
            self._keep(sc.add_mesh_simple(f"/perceived/p{k}", v, f, color=COL_PERCEIVED, opacity=0.45,
                                          flat_shading=(shape == "box"), cast_shadow=False))
        for k, (obj, sigma) in enumerate(view.envelopes):
            shape, dims, yaw = geo.object_dims(obj)
            v, f = geo.obstacle_mesh(shape, dims, inflation_m=float(sigma))
            v = geo.transform_points(v, obj["position"], geo.quat_from_yaw(yaw)).astype(np.float32)
            self._keep(sc.add_mesh_simple(f"/envelopes/e{k}", v, f, color=COL_ENVELOPE, opacity=0.18,
                                          side="double", cast_shadow=False, receive_shadow=False))
        if view.points is not None and len(view.points):
            pts = np.asarray(view.points, dtype=np.float32)
            keep = np.all(np.isfinite(pts), axis=1)
            if view.points_include_floor:
                # the floor returns fill the whole view; keep what stands on it (and a margin around the base)
                keep &= (pts[:, 2] > FLOOR_POINTS_Z_M) & (np.hypot(pts[:, 0], pts[:, 1]) < CLOUD_RADIUS_M)
            idx = np.flatnonzero(keep)
            idx = idx[geo.subsample_indices(len(idx), MAX_CLOUD_POINTS)]
            pts = pts[idx]
            if view.point_colors is not None and len(view.point_colors) == len(view.points):
                cols = np.asarray(view.point_colors)[idx].astype(np.uint8)
            else:
                zn = np.clip(pts[:, 2] / 0.4, 0, 1)[:, None]
                cols = (np.array([40, 90, 220]) * (1 - zn) + np.array([240, 200, 40]) * zn).astype(np.uint8)
            self._keep(sc.add_point_cloud("/perception/cloud", pts, cols, point_size=0.0045,
                                          point_shape="rounded", precision="float32"))
        for k, (kind, box) in enumerate(view.belief):
            shape, dims, yaw = geo.object_dims(box)
            v, f = geo.object_world_mesh(shape, dims, box["position"], yaw)
            occupied = kind == "occupied"
            self._keep(sc.add_mesh_simple(f"/belief/{kind}{k}", v, f, color=COL_OCCUPIED if occupied else COL_UNKNOWN,
                                          opacity=0.45 if occupied else 0.22, flat_shading=True, side="double",
                                          cast_shadow=False, receive_shadow=False))
        n_occ = sum(kind == "occupied" for kind, _ in view.belief)
        self.layers_note.content = (f'<div id="robonav-layers" data-occupied="{n_occ}" '
                                    f'data-unknown="{len(view.belief) - n_occ}" data-perceived="{len(view.perceived)}" '
                                    f'style="font-size:0.75em;color:#666">Occupancy belief: {n_occ} occupied box(es) '
                                    f'(red), {len(view.belief) - n_occ} unknown (grey); {len(view.perceived)} '
                                    'perceived objects.</div>')
        if view.images or view.rgb is not None:
            self._images = dict(view.images) if view.images else {"rgb": np.asarray(view.rgb, dtype=np.uint8)}
            self._show_image()
        self.cloud_note.content = (f'<div style="font-size:0.75em;color:#666">{panels.esc(view.cloud_note, 300)}</div>'
                                   if view.cloud_note else "")
        for k, path in enumerate(view.planned_paths):
            if path is not None and len(path) >= 2:
                tcp = self._replay.tcp_positions(geo.densify_joint_path(np.asarray(path, float)))
                self._keep(sc.add_line_segments(f"/paths/planned{k}", np.stack([tcp[:-1], tcp[1:]], axis=1),
                                                COL_PLANNED, thickness=0.009))

    def _show_run(self, view: EpisodeView) -> None:
        """Draw a finished episode and start playing it."""
        sc = self.client.scene
        record = view.record
        self._remove_nodes()
        self._draw_layers(view)
        anim = None
        if len(view.executed_q) >= 2:
            anim = self._animate(view)
            idx = geo.subsample_indices(len(view.executed_q), 800)
            tcp = self._replay.tcp_positions(view.executed_q[idx])
            self._keep(sc.add_line_segments("/paths/executed", np.stack([tcp[:-1], tcp[1:]], axis=1),
                                            COL_EXECUTED, thickness=0.004))
        with self._lock:
            self._view, self._anim = view, anim
        self._apply_layers()
        # panels
        self.result_html.content = panels.result_html(record, view.wall_time_s)
        self.decisions_html.content = panels.decisions_html(record)
        self.memory_html.content = panels.memory_html(record)
        self._update_plot(view, anim)
        verdict, _ = panels.result_headline(record)
        kind = "ok" if record.get("success") else "error"
        tail = "use the time slider to scrub." if anim is not None else "nothing was executed."
        self._status(f"{verdict}. Wall time {view.wall_time_s or 0:.1f} s; {tail}", kind)
        if anim is not None:
            self.t_slider.max = max(anim.duration, 0.01)
            self.t_slider.disabled = False
            self.btn_play.disabled = False
            self.t_slider.value = 0.0
            self._show_time(0.0)
            self._playing = True
            self.btn_play.label = "Pause"

    def _animate(self, view: EpisodeView) -> _Animation:
        t_all, q_all = view.executed_t, view.executed_q
        n_frames = max(2, int(math.ceil((t_all[-1] - t_all[0]) * ANIMATION_HZ)) + 1)
        t = np.linspace(t_all[0], t_all[-1], n_frames)
        idx = np.clip(np.searchsorted(t_all, t), 0, len(t_all) - 1)
        bodies: dict[str, list] = {}
        for ti, i in zip(t, idx):
            for name, (p, qw) in self._replay.body_poses(q_all[i], float(ti)).items():
                bodies.setdefault(name, []).append(np.concatenate([p, qw]))
        obstacles = {o.id: np.array([o.position_at(float(ti)) for ti in t]) for o in self._scene.moving_objects}
        pidx = geo.subsample_indices(len(t_all), PLOT_SAMPLES)
        clearance = np.array([self._replay.true_clearance(q_all[i], float(t_all[i])) for i in pidx])
        return _Animation(t=t, bodies={k: np.array(v) for k, v in bodies.items()}, obstacles=obstacles,
                          clearance_t=t_all[pidx], clearance_true=clearance)

    def _set_plot(self, t: np.ndarray, ys: list[np.ndarray], series: list) -> None:
        """The clearance plot: time ``t`` [s] against the curves ``ys`` [m] (one ``series`` each)."""
        uplot = self._viser.uplot
        if len(t) < 2:
            return
        allv = np.concatenate([np.atleast_1d(np.asarray(d, dtype=float)) for d in ys])
        allv = allv[np.isfinite(allv)]
        top = max(float(allv.max()), 0.02) if len(allv) else 0.02
        bottom = min(float(allv.min()), 0.0) if len(allv) else 0.0
        pad = 0.05 * (top - bottom)
        # explicit ranges: uPlot keeps a visible chart's old x range when only its data changes
        self.plot.scales = {"x": uplot.Scale(time=False, auto=False, range=(float(t[0]), float(t[-1]))),
                            "y": uplot.Scale(auto=False, range=(bottom - pad, top + pad))}
        self.plot.series = (uplot.Series(label="t"),) + tuple(series)
        self.plot.data = (np.asarray(t, dtype=float),) + tuple(np.asarray(d, dtype=float) for d in ys)

    def _update_plot(self, view: EpisodeView, anim: _Animation | None) -> None:
        uplot = self._viser.uplot
        if anim is None:
            self.clearance_note.content = '<div style="font-size:0.8em;color:#666">Nothing was executed.</div>'
            return
        t = anim.clearance_t
        series = [uplot.Series(label="true", stroke="#1a7f37", width=2)]
        ys = [anim.clearance_true]
        if view.believed is not None and len(view.believed[0]) >= 2:
            bt, phi = (np.asarray(a, dtype=float) for a in view.believed)
            ys.append(np.interp(t, bt, phi))
            series.append(uplot.Series(label="believed \u03c6", stroke="#0969da", width=1.5))
        if view.delta_m is not None:
            ys.append(np.full(len(t), float(view.delta_m)))
            series.append(uplot.Series(label="\u03b4", stroke="#cf222e", width=1.5, dash=(6.0, 4.0)))
        self._set_plot(t, ys, series)
        rec_min = view.record.get("min_clearance_m")
        note = (f"True clearance: robot to the real objects (MuJoCo signed distance, drawn up to 50 cm). "
                f"Recorded minimum over every executed step: {panels.fmt_num(rec_min, 'mm', 1000.0, 1)} "
                f"(the simulator reports distances up to {CLEARANCE_RANGE_M * 100:.0f} cm).")
        if view.believed is not None:
            note += (" Believed \u03c6 = distance to the inflated perceived obstacles (d\u1d62 \u2212 \u03c3\u1d62, "
                     "reported up to the planning scene's look-ahead), what the monitor watches")
            if view.delta_m is not None:
                note += f"; it stops the arm when \u03c6 < \u03b4 = {view.delta_m * 1000:.1f} mm"
            note += "."
        self.clearance_note.content = f'<div id="robonav-clearance" style="font-size:0.78em;color:#444">{note}</div>'

    # ------------------------------------------------------------------------------ animation
    def _show_robot_q(self, q, t: float = 0.0) -> None:
        poses = self._replay.body_poses(q, t)
        with self.client.atomic():
            for name, frame in self._robot_frames.items():
                if name in poses:
                    frame.position, frame.wxyz = poses[name]

    def _move_obstacles(self, t: float) -> None:
        for obj in self._scene.moving_objects:
            node = self._object_nodes.get(obj.id)
            if node is not None:
                node.position = obj.position_at(t)

    def _show_time(self, t: float) -> None:
        anim = self._anim
        if anim is None:
            return
        i = int(np.clip(np.searchsorted(anim.t, t), 0, len(anim.t) - 1))
        with self.client.atomic():
            for name, frame in self._robot_frames.items():
                pose = anim.bodies.get(name)
                if pose is not None:
                    frame.position, frame.wxyz = pose[i, :3], pose[i, 3:]
            for oid, pos in anim.obstacles.items():
                node = self._object_nodes.get(oid)
                if node is not None:
                    node.position = pos[i]
        j = int(np.clip(np.searchsorted(anim.clearance_t, t), 0, len(anim.clearance_t) - 1))
        self.time_note.content = (f'<div id="robonav-time" data-t="{anim.t[i]:.4f}" data-duration="{anim.duration:.4f}" '
                                  f'style="font-size:0.78em;color:#444">t = {anim.t[i]:.2f} / {anim.duration:.2f} s'
                                  f' \u00b7 true clearance {anim.clearance_true[j] * 1000:.1f} mm</div>')

    def _toggle_play(self) -> None:
        if self._anim is None:
            return
        if not self._playing and self.t_slider.value >= self._anim.duration - 1e-6:
            self.t_slider.value = 0.0
        self._playing = not self._playing
        self.btn_play.label = "Pause" if self._playing else "Play"

    def playback_tick(self, dt: float) -> None:
        """Advance this tab's time slider by ``dt`` wall seconds x the speed (the app's playback thread)."""
        anim = self._anim
        if self._playing and anim is not None:
            try:
                speed = float(self.speed_in.value.rstrip("x"))
                t = float(self.t_slider.value) + dt * speed
                if t >= anim.duration:
                    if self.loop_in.value:
                        t = 0.0
                    else:
                        t = anim.duration
                        self._playing = False
                        self.btn_play.label = "Play"
                self.t_slider.value = round(t, 4)
            except Exception as e:  # noqa: BLE001 - never let playback kill the app
                self._playing = False
                self._error(e)

    def _apply_layers(self) -> None:
        on = {k: cb.value for k, cb in self.layers.items()}
        for node in self._object_nodes.values():
            node.visible = on["true objects"]
        with self._lock:
            run_nodes = list(self._run_nodes.values())
        for node in run_nodes:
            name = node.name
            if name.startswith("/perceived"):
                node.visible = on["perceived objects"]
            elif name.startswith("/envelopes"):
                node.visible = on["inflated envelopes"]
            elif name.startswith("/belief"):
                node.visible = on["occupancy belief"]
            elif name.startswith("/perception"):
                node.visible = on["point cloud"]
            elif name.startswith("/paths/planned"):
                node.visible = on["planned path"]
            elif name.startswith("/paths/executed"):
                node.visible = on["executed path"]
            elif name.startswith("/tracks"):
                node.visible = on["tracks"]
        self.camera_node.visible = on["camera"]
        if self._rgb is not None and (self.camera_node.image is not None) != on["camera image"]:
            self.camera_node.image = self._rgb if on["camera image"] else None
        self.image_panel.visible = bool(on["camera image"] and self._rgb is not None)
        for node in self._moving_nodes:
            node.visible = on["moving paths"]
        self.workspace_node.visible = on["workspace"]
        for node in self._label_nodes.values():
            node.visible = on["object labels"]


def serve_forever(app: RoboNavGui) -> None:
    """Block until Ctrl-C or SIGTERM, then stop the server."""
    import signal

    stop = threading.Event()

    def on_signal(signum, frame):  # noqa: ARG001
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        while not stop.wait(0.5):
            pass
    finally:
        app.stop()
