"""The viewer: a viser server beside the service, drawing one session's event stream.

Threads and loops
-----------------
viser runs its own websocket server and event loop in a thread, and calls GUI and click
callbacks on its thread pool. Everything the viewer owns — the :class:`~web.state.ViewState`,
the drawer, the editor — lives on the *service's* event loop: a callback only posts a command
there (:meth:`Viewer.post`) and returns. Exceptions in commands and callbacks are logged,
kept in :attr:`Viewer.errors` and shown in the status line; viser would only print them.

On that loop one task folds the watched session's messages into the view state and another
draws it at most ``fps`` times a second, each frame in one ``server.atomic()`` block. Scene
state lives in ``server.scene``, so every tab shows the same picture and a tab opened late
gets all of it replayed at once.

Starting it with the service::

    app = create_app(settings, hooks=[viewer_hook])

The viewer listens on ``settings.host:settings.viewer_port`` (8080 by default; 0 picks a free
port) and refuses to start if viser had to move to another port because that one was busy.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import json
import logging
import math
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Coroutine, Mapping
from concurrent.futures import Future
from typing import Any, TypeVar

import numpy as np
import viser
from fastapi import FastAPI

from core.geometry import Pose2
from core.scenario import Scenario
from server import export
from server.settings import Settings
from web import controls
from web.editor import Draft, EditError, Editor, floor_point, screen_ray
from web.editor_scene import EditorDrawer
from web.scene import LAYERS, SceneDrawer
from web.source import EventSource, Rejected, ServiceSource
from web.state import ViewState

log = logging.getLogger(__name__)
T = TypeVar("T")

#: The plan a fresh viewer starts exploring, so that a newcomer sees a robot at work.
DEMO_PLAN = "paper_floor"
#: Its rate [events/s].
DEMO_RATE = 60.0
#: What the editor shows when there is nothing to edit yet (x0, y0, x1, y1) [m].
EMPTY_FLOOR = (0.0, 0.0, 12.0, 8.0)


class ViewerPortBusy(RuntimeError):
    """The configured viewer port was taken (viser would have moved to another one)."""


class Viewer:
    """The 3-D viewer of the service's sessions.

    Parameters
    ----------
    source : EventSource
        The sessions and plans (:class:`~web.source.ServiceSource` in the service).
    settings : Settings
        ``host`` and ``viewer_port`` are used.
    demo : str or None
        A plan id to start exploring at ``demo_rate`` as soon as the viewer is up; None: wait.
    fps : float
        Most frames per second sent to the browsers.
    follow_new : bool
        Start watching each session created elsewhere (through the API) as it appears.
    poll_seconds : float
        How often the session list and the watched session's status are read.
    """

    def __init__(
        self,
        source: EventSource,
        settings: Settings,
        *,
        demo: str | None = DEMO_PLAN,
        demo_rate: float = DEMO_RATE,
        fps: float = 30.0,
        follow_new: bool = True,
        poll_seconds: float = 0.5,
    ) -> None:
        if not 0 < fps <= 60:
            raise ValueError(f"fps must be in (0, 60], got {fps!r}")
        self.source = source
        self.settings = settings
        self.demo = demo
        self.demo_rate = demo_rate
        self.fps = fps
        self.follow_new = follow_new
        self.poll_seconds = poll_seconds
        self.state = ViewState()
        self.editor = Editor()
        self.session_id: str | None = None
        self.status = ""
        self.session_status = ""
        self.errors: collections.deque[str] = collections.deque(maxlen=100)
        self.frames_sent = 0
        self.draw_seconds = 0.0  # time spent drawing frames (the viewer's cost on the loop)
        self.edit_mode = False
        self.layer_visible = dict.fromkeys(LAYERS, True)
        self._server: viser.ViserServer | None = None
        self._drawer: SceneDrawer | None = None
        self._editor_drawer: EditorDrawer | None = None
        self._controls: controls.Controls | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._tasks: list[asyncio.Task[None]] = []
        self._consumer: asyncio.Task[None] | None = None
        self._known_sessions: set[str] = set()
        self._editor_dirty = True
        self._world_drawn: Scenario | None = None
        self._frame_hold = False

    # ---- lifecycle ----------------------------------------------------------------------------

    @property
    def server(self) -> viser.ViserServer:
        if self._server is None:
            raise RuntimeError("the viewer is not started")
        return self._server

    @property
    def port(self) -> int:
        return int(self.server.get_port())

    @property
    def url(self) -> str:
        host = self.settings.host
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{shown}:{self.port}/"

    async def start(self) -> None:
        """Start the viser server, the GUI and the drawing tasks (on the running loop).

        Raises
        ------
        ViewerPortBusy
            ``settings.viewer_port`` is in use.
        """
        self._loop = asyncio.get_running_loop()
        wanted = self.settings.viewer_port
        server = await asyncio.to_thread(
            viser.ViserServer,
            host=self.settings.host,
            port=wanted,
            label="roomgraph",
            verbose=False,
        )
        if wanted != 0 and server.get_port() != wanted:
            got = server.get_port()
            await asyncio.to_thread(server.stop)
            raise ViewerPortBusy(
                f"viewer port {wanted} is in use (the next free one was {got}); stop whatever "
                "holds it or choose another with --viewer-port / ROOMGRAPH_VIEWER_PORT"
            )
        self._server = server
        server.gui.configure_theme(control_width="large")
        # Plain lights, no shadows and no environment map: a software-rendered browser (a
        # laptop without a GPU, headless Chromium in CI) then draws its first frame in about a
        # second instead of twenty.
        server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        server.scene.configure_environment_map(None)
        with server.atomic():
            self._drawer = SceneDrawer(server.scene)
            self._editor_drawer = EditorDrawer(server.scene)
            self._controls = controls.build(self)
        server.scene.on_click()(self._on_scene_click)
        server.scene.on_rect_select(modifier="shift")(self._on_scene_drag)
        self._known_sessions = set(self.source.session_ids())
        self._tasks = [
            asyncio.create_task(self._frames(), name="roomgraph-viewer-frames"),
            asyncio.create_task(self._poll(), name="roomgraph-viewer-poll"),
        ]
        log.info("viewer at %s", self.url)
        if self.demo is not None:
            await self._guard("demo", self._start_demo)

    async def stop(self) -> None:
        """Stop the tasks and the viser server."""
        tasks = [*self._tasks, *([self._consumer] if self._consumer else [])]
        for task in tasks:
            await _cancel(task)
        self._tasks, self._consumer = [], None
        if self._server is not None:
            server, self._server = self._server, None
            await asyncio.to_thread(server.stop)

    async def _start_demo(self) -> str:
        assert self.demo is not None
        sid = await self.source.create_session(self.demo, {})
        self._known_sessions.add(sid)
        await self.watch(sid)
        await self.source.run(sid, self.demo_rate)
        return f"exploring {self.demo} at {self.demo_rate:g} events/s"

    # ---- the bridge from viser's threads ------------------------------------------------------

    def post(self, what: str, command: Callable[[], Awaitable[str | None]]) -> None:
        """Run ``command()`` on the service's loop (from any thread); errors are recorded."""
        self.submit(what, command)

    def submit(self, what: str, command: Callable[[], Awaitable[str | None]]) -> Future[None]:
        """:meth:`post`, returning the future of the command's completion."""
        if self._loop is None:
            raise RuntimeError("the viewer is not started")
        return asyncio.run_coroutine_threadsafe(self._guard(what, command), self._loop)

    def call(self, command: Callable[[], Coroutine[Any, Any, T]]) -> Future[T]:
        """Run ``command()`` on the service's loop from another thread; its result's future
        (errors are not recorded: the caller gets them)."""
        if self._loop is None:
            raise RuntimeError("the viewer is not started")
        return asyncio.run_coroutine_threadsafe(command(), self._loop)

    async def _guard(self, what: str, command: Callable[[], Awaitable[str | None]]) -> None:
        try:
            message = await command()
        except (Rejected, EditError) as exc:  # the user asked for something refused: say why
            problems = getattr(exc, "problems", None) or [str(exc)]
            self.set_status(f"{what}: " + "; ".join(problems))
        except asyncio.CancelledError:
            raise
        except Exception as exc:
            self.record_error(what, exc)
        else:
            if message:
                self.set_status(message)

    def record_error(self, what: str, exc: BaseException) -> None:
        """Keep and show an unexpected exception of a command or callback."""
        log.error("viewer: %s failed", what, exc_info=exc)
        text = f"{what} failed: {type(exc).__name__}: {exc}"
        self.errors.append(text)
        self.set_status(text)

    def set_status(self, text: str) -> None:
        self.status = text
        if self._controls is not None:
            self._controls.show_status(text)

    # ---- watching a session -------------------------------------------------------------------

    async def watch(self, session_id: str) -> str:
        """Show ``session_id`` from its first event on (replacing what was shown)."""
        if self._consumer is not None:
            await _cancel(self._consumer)
        world = self.source.session_world(session_id)
        initial = await self.source.state(session_id)
        self.session_id = session_id
        self.state.clear(world, session=session_id)
        self.state.generation = int(initial.get("generation", 0))
        self.session_status = str(initial.get("status", ""))
        if self._controls is not None and initial.get("plan") != "inline":
            self._controls.show_plans(self.source.plans(), str(initial.get("plan")))
            self._controls.offer_to_edit(str(initial.get("plan")))
        if self._drawer is not None:
            self._drawer.clear()
        if world is not self._world_drawn:
            self._world_drawn = world
            self._aim_cameras(world.bounds())
        if self._controls is not None:
            self._controls.show_sessions(self.source.session_ids(), session_id)
        self._consumer = asyncio.create_task(
            self._consume(session_id), name=f"roomgraph-viewer-{session_id}"
        )
        return f"watching {session_id} ({world.name})"

    async def _consume(self, session_id: str) -> None:
        # A stream that always has the next message ready never suspends: let the frames
        # (and everything else on the loop) in every few milliseconds.
        budget = 0.25 / self.fps
        since = time.perf_counter()
        try:
            async for message in self.source.subscribe(session_id):
                if self.state.apply(message):
                    await self._fetch_frame(session_id)
                if time.perf_counter() - since > budget:
                    await asyncio.sleep(0)
                    since = time.perf_counter()
        except Rejected:
            pass  # the session is gone
        except Exception as exc:
            self.record_error(f"watching {session_id}", exc)
            return
        if self.session_id == session_id:
            self.session_status = "ended"
            self.state.dirty.add("panel")

    async def _fetch_frame(self, session_id: str) -> None:
        """Fetch ``map_to_world`` once the map frame is fixed (see :mod:`web.state`)."""
        self._frame_hold = True
        try:
            state = await self.source.state(session_id)
            if int(state.get("generation", 0)) == self.state.generation:
                snap = state["snapshot"]
                corrected = (snap.get("poses") or {}).get("corrected")
                self.state.set_map_to_world(
                    Pose2.from_dict(snap["map"]["map_to_world"]),
                    Pose2.from_dict(corrected) if corrected else None,
                )
        finally:
            self._frame_hold = False

    async def _frames(self) -> None:
        period = 1.0 / self.fps
        while True:
            await asyncio.sleep(period)
            try:
                self.draw_frame()
            except Exception as exc:
                self.record_error("drawing", exc)
                await asyncio.sleep(1.0)

    def draw_frame(self) -> bool:
        """Send what changed since the last frame, in one atomic block; whether it sent."""
        if self._server is None or self._drawer is None or self._frame_hold:
            return False
        editor_due = self._editor_dirty and self._editor_drawer is not None
        if not self.state.dirty and not editor_due:
            return False
        started = time.perf_counter()
        panel_due = "panel" in self.state.dirty
        self.state.update_score()
        with self._server.atomic():
            self._drawer.draw(self.state)
            if editor_due and self._editor_drawer is not None:
                self._editor_drawer.draw(self.editor)
                self._editor_dirty = False
        if panel_due and self._controls is not None:
            self._controls.show_panel(self.state.panel, self.session_status)
        self.frames_sent += 1
        self.draw_seconds += time.perf_counter() - started
        return True

    async def _poll(self) -> None:
        while True:
            await asyncio.sleep(self.poll_seconds)
            try:
                await self._poll_once()
            except Exception as exc:
                self.record_error("polling sessions", exc)

    async def _poll_once(self) -> None:
        ids = self.source.session_ids()
        new = [s for s in ids if s not in self._known_sessions]
        self._known_sessions = set(ids)
        if self._controls is not None:
            self._controls.show_sessions(ids, self.session_id)
        if new and self.follow_new:
            sid = new[-1]

            async def follow() -> str:
                await self.watch(sid)
                return f"following new session {sid}"

            await self._guard("follow", follow)
        elif self.session_id is not None and self.session_id in ids:
            status = await self.source.status(self.session_id)
            if status != self.session_status:
                self.session_status = status
                self.state.dirty.add("panel")
                if status == "done":
                    self.set_status(f"{self.state.panel.plan}: explored; reset to run it again")

    def _aim_cameras(self, bounds: tuple[float, float, float, float]) -> None:
        """Point every camera (and new tabs') at the floor within (x0, y0, x1, y1) [m]: from
        above in edit mode (north up), obliquely otherwise."""
        if self._server is None:
            return
        x0, y0, x1, y1 = bounds
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        span = max(x1 - x0, y1 - y0, 4.0)
        # The GUI panel covers about a third of a laptop's page on the right: aim right of
        # the centre, so that the floor lies in the part of the page left of the panel, and
        # far enough that all of it fits there.
        if self.edit_mode:
            look_at = (cx + 0.3 * span, cy, 0.0)
            position = (look_at[0], cy - 0.001, 1.35 * span)
        else:
            look_at = (cx + 0.22 * span, cy + 0.05 * span, 0.0)
            position = (look_at[0], cy - 0.78 * span, 0.72 * span)
        cam = self._server.initial_camera
        cam.position, cam.look_at = position, look_at
        for client in self._server.get_clients().values():
            client.camera.position, client.camera.look_at = position, look_at

    # ---- commands (run on the service's loop) -------------------------------------------------

    def _watched(self) -> str:
        if self.session_id is None:
            raise Rejected("no session is being watched; start one with “new session”")
        return self.session_id

    async def new_session(self, plan: str | Mapping[str, Any], options: Mapping[str, Any]) -> str:
        sid = await self.source.create_session(plan, options)
        self._known_sessions.add(sid)
        await self.watch(sid)
        return f"new session {sid}, paused: step it or press run"

    async def watch_chosen(self, session_id: str) -> str | None:
        """Watch the session picked in the list (unless it is the one shown)."""
        if session_id in ("", controls.NO_SESSION) or session_id == self.session_id:
            return None
        return await self.watch(session_id)

    async def set_follow(self, on: bool) -> None:
        self.follow_new = on

    async def refresh_plans(self) -> str:
        plans = self.source.plans()
        if self._controls is not None:
            self._controls.show_plans(plans, self._controls.chosen_plan())
        return f"{len(plans)} plans"

    async def change_rate(self, rate: float | None) -> str | None:
        """A new speed: applied at once if the session is running."""
        if self.session_status != "running":
            return None
        return await self.run(rate)

    async def step(self, events: int | None = None, until: str | None = None) -> str:
        sid = self._watched()
        n = await self.source.step(sid, events, until)
        self.session_status = await self.source.status(sid)
        return f"stepped {n} event{'s' if n != 1 else ''}"

    async def run(self, rate: float | None) -> str:
        sid = self._watched()
        await self.source.run(sid, rate)
        self.session_status = "running"
        return f"running at {rate:g} events/s" if rate else "running flat out"

    async def pause(self) -> str:
        await self.source.pause(self._watched())
        self.session_status = "paused"
        return "paused"

    async def reset(self) -> str:
        await self.source.reset(self._watched())
        self.session_status = "paused"
        return "reset: the exploration starts over"

    async def map_file(self, fmt: str) -> tuple[str, bytes]:
        """The watched session's map as ``("map.json" | "map.svg", content)``."""
        data = await self.source.map(self._watched())
        if fmt == "svg":
            return "roomgraph-map.svg", export.to_svg(data).encode()
        return "roomgraph-map.json", json.dumps(data, indent=1, allow_nan=False).encode()

    async def download(self, client: viser.ClientHandle | None, fmt: str) -> str:
        name, content = await self.map_file(fmt)
        targets = [client] if client is not None else list(self.server.get_clients().values())
        for target in targets:
            target.send_file_download(name, content)
        return f"sent {name} ({len(content)} bytes)"

    async def set_layer(self, layer: str, visible: bool) -> str | None:
        self.layer_visible[layer] = visible
        if self._drawer is not None and not self.edit_mode:
            self._drawer.set_visible(layer, visible)
        return None

    async def set_edit_mode(self, on: bool) -> str:
        self.edit_mode = on
        if self._drawer is not None:
            for layer in LAYERS:
                keep = self.layer_visible[layer] and (not on or layer == "walls")
                self._drawer.set_visible(layer, keep)
        if self._editor_drawer is not None:
            self._editor_drawer.visible = on
        self._editor_dirty = True
        rooms = self.editor.draft.rooms if on else ()
        if rooms:
            corners = np.concatenate([r.corners() for r in rooms])
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            self._aim_cameras((float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))
        elif self._world_drawn is not None:
            self._aim_cameras(self._world_drawn.bounds())
        else:
            self._aim_cameras(EMPTY_FLOOR)
        if on:
            return "editing: click the floor (tool: room, two clicks or shift-drag)"
        return "editing off"

    # ---- the editor ---------------------------------------------------------------------------

    def _edited(self, message: str) -> str:
        self._editor_dirty = True
        if self._controls is not None:
            self._controls.show_problems(self.editor.draft.problems(), self.editor)
        return message

    async def editor_click(self, x: float, y: float) -> str:
        return self._edited(self.editor.click(x, y))

    async def editor_drag(self, a: tuple[float, float], b: tuple[float, float]) -> str:
        return self._edited(self.editor.drag(a, b))

    async def editor_tool(self, tool: str) -> str:
        self.editor.set_tool(tool)
        return self._edited(f"tool: {tool}")

    async def editor_door_width(self, width: float) -> None:
        self.editor.door_width = float(width)

    async def editor_undo(self) -> str:
        return self._edited(self.editor.undo())

    async def editor_delete(self) -> str:
        return self._edited(self.editor.delete_selected())

    async def editor_clear(self) -> str:
        return self._edited(self.editor.clear())

    async def editor_rename(self, name: str) -> None:
        if name and name != self.editor.draft.name:
            self.editor.rename(name)
            self._edited("")

    async def editor_load(self, plan_id: str) -> str:
        plan = self.source.plan(plan_id)
        builtin = next((p.builtin for p in self.source.plans() if p.id == plan_id), False)
        self.editor.load(Draft.from_plan(plan), None if builtin else plan_id)
        if self._controls is not None:
            self._controls.show_plan_name(plan.name)
        if self.edit_mode:
            self._aim_cameras(plan.bounds())
        where = "a copy of the built-in plan" if builtin else "stored plan"
        return self._edited(f"editing {where} {plan_id}")

    async def editor_save(self) -> str:
        problems = self.editor.draft.problems()
        if problems:
            raise Rejected("the plan is not valid", problems)
        plan_id = await self.source.save_plan(self.editor.draft.to_dict(), self.editor.plan_id)
        self.editor.plan_id = plan_id
        if self._controls is not None:
            self._controls.show_plans(self.source.plans(), plan_id)
        return self._edited(f"saved as {plan_id}")

    async def editor_explore(self, options: Mapping[str, Any]) -> str:
        problems = self.editor.draft.problems()
        if problems:
            raise Rejected("the plan is not valid", problems)
        message = await self.new_session(self.editor.draft.to_dict(), options)
        if self.edit_mode:
            if self._controls is not None:
                self._controls.set_edit_mode(False)
            await self.set_edit_mode(False)
        return message

    # ---- scene callbacks (viser's threads) ----------------------------------------------------

    def _on_scene_click(self, event: viser.SceneClickEvent) -> None:
        try:
            if not self.edit_mode:
                return
            point = floor_point(event.ray_origin, event.ray_direction)
            if point is not None:
                self.post("editor", lambda: self.editor_click(*point))
        except Exception as exc:
            self.record_error("click", exc)

    def _on_scene_drag(self, event: viser.SceneRectSelectEvent) -> None:
        try:
            if not self.edit_mode:
                return
            cam = event.client.camera
            aspect = cam.image_width / max(cam.image_height, 1)
            a = _screen_floor(cam, aspect, event.screen_min)
            b = _screen_floor(cam, aspect, event.screen_max)
            if a is not None and b is not None:
                self.post("editor", lambda: self.editor_drag(a, b))
        except Exception as exc:
            self.record_error("drag", exc)


async def _cancel(task: asyncio.Task[None]) -> None:
    """Cancel ``task`` and wait for it to end.

    Cancelled again until it does: on Python 3.11 ``asyncio.wait_for`` (which the session
    streams use) can swallow a cancellation that arrives as its inner wait completes.
    """
    while not task.done():
        task.cancel()
        await asyncio.wait({task}, timeout=0.1)
    if not task.cancelled() and task.exception() is not None:
        log.error("viewer task %s failed", task.get_name(), exc_info=task.exception())


def _screen_floor(
    cam: viser.CameraHandle, aspect: float, uv: tuple[float, float]
) -> tuple[float, float] | None:
    if not math.isfinite(aspect) or aspect <= 0:
        return None
    return floor_point(cam.position, screen_ray(cam.wxyz, cam.fov, aspect, uv[0], uv[1]))


def make_viewer_hook(
    **options: Any,
) -> Callable[[FastAPI], contextlib.AbstractAsyncContextManager[None]]:
    """A lifespan hook for :func:`server.app.create_app` starting a :class:`Viewer` with
    ``options``; the viewer is at ``app.state.viewer``."""

    @contextlib.asynccontextmanager
    async def hook(app: FastAPI) -> AsyncIterator[None]:
        source = ServiceSource(app.state.sessions, app.state.plans, app.state.maps)
        viewer = Viewer(source, app.state.settings, **options)
        await viewer.start()
        app.state.viewer = viewer
        try:
            yield
        finally:
            await viewer.stop()

    return hook


#: The viewer as ``roomgraph serve`` starts it (with the demo exploration).
viewer_hook = make_viewer_hook()
