"""A real browser on the viewer: Debian's headless Chromium, driven by Playwright.

A session is made and stepped through the HTTP API; the browser must then hold the scene
nodes of the rooms, the robot and the room graph, a tab opened late must get the same scene at
once, and the screenshot must not be blank. The screenshot is kept in ``tests/artifacts/``;
with ``ROOMGRAPH_UPDATE_SCREENSHOT=1`` (``make screenshot``) it is also copied to
``docs/viewer.png`` for the README, so an ordinary test run leaves the tree as it was.

Without Chromium or Playwright the test is skipped on a laptop; with ``CI`` set it fails.
Playwright never downloads a browser here: it drives ``/usr/bin/chromium`` (the ``chromium``
package) with SwiftShader for WebGL.
"""

from __future__ import annotations

import importlib.util
import io
import os
import shutil
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from .conftest import Service

CHROMIUM = Path("/usr/bin/chromium")
ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "tests" / "artifacts"
README_COPY = ROOT / "docs" / "viewer.png"
LAUNCH_ARGS = [
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--no-sandbox",
    "--disable-background-networking",
]
#: The software-WebGL notice viser shows in headless Chromium would cover the scene.
HIDE_NOTICES = ".mantine-Notifications-root { display: none !important; }"
SCENE_NAMES = "() => Object.keys(window.__viserSceneTree.getState())"
WIDTH, HEIGHT = 1280, 720


def _require_browser() -> None:
    missing = []
    if importlib.util.find_spec("playwright") is None:
        missing.append("the playwright package (pip install playwright==1.65.2)")
    if not CHROMIUM.exists():
        missing.append(f"{CHROMIUM} (apt-get install chromium)")
    if missing:
        reason = "the browser test needs " + " and ".join(missing)
        if os.environ.get("CI"):
            pytest.fail(reason + "; it is required in CI")
        pytest.skip(reason)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    _require_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def tabs(browser: Any) -> Iterator[Any]:
    """A fresh browser context; its tabs are closed after the test (an open tab keeps
    rendering and would slow the next test down)."""
    context = browser.new_context(viewport={"width": WIDTH, "height": HEIGHT})
    try:
        yield context
    finally:
        context.close()


def open_viewer(tabs: Any, url: str) -> Any:
    page = tabs.new_page()
    page.goto(url)
    page.add_style_tag(content=HIDE_NOTICES)
    page.wait_for_function("() => window.__viserSceneTree !== undefined", timeout=30_000)
    return page


def wait_for_nodes(page: Any, names: list[str], timeout: float = 20.0) -> set[str]:
    """Wait until the browser's scene tree holds every node in ``names``; all its names."""
    deadline = time.monotonic() + timeout
    while True:
        held = set(page.evaluate(SCENE_NAMES))
        if set(names) <= held:
            return held
        if time.monotonic() > deadline:
            missing = sorted(set(names) - held)
            raise AssertionError(f"the browser's scene lacks {missing}")
        time.sleep(0.25)


def settled_screenshot(page: Any, path: Path, timeout: float = 20.0) -> bytes:
    """A screenshot once the scene has faded in: two in a row nearly equal."""
    time.sleep(2.0)
    previous = page.screenshot()
    deadline = time.monotonic() + timeout
    while True:
        time.sleep(0.7)
        shot = page.screenshot()
        if _difference(previous, shot) < 0.002 or time.monotonic() > deadline:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(shot)
            return bytes(shot)
        previous = shot


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    with Image.open(io.BytesIO(png)) as image:
        return np.asarray(image.convert("RGB"), dtype=np.int16)


def _difference(a: bytes, b: bytes) -> float:
    """Share of pixels that differ between two screenshots."""
    pa, pb = _pixels(a), _pixels(b)
    return float((np.abs(pa - pb).max(axis=2) > 16).mean())


def test_the_browser_shows_a_session_stepped_through_the_api(
    tabs: Any, service: Callable[..., AbstractContextManager[Service]]
) -> None:
    with service(fps=30.0) as s:
        url = s.viewer.url
        first = open_viewer(tabs, url)
        sid = s.create("paper_floor", seed=2)
        s.wait(lambda: s.viewer.session_id == sid)
        for _ in range(2):
            r = s.client.post(f"/sessions/{sid}/step", json={"until": "space"})
            assert r.status_code == 200, r.text
        state = s.client.get(f"/sessions/{sid}").json()
        rooms = [r["id"] for r in state["snapshot"]["map"]["rooms"]]
        passages = [p["id"] for p in state["snapshot"]["map"]["passages"]]
        assert len(rooms) >= 2 and passages
        s.wait(lambda: s.viewer.state.panel.seq == state["next_seq"] - 1)
        s.wait(lambda: not s.viewer.state.dirty)

        expected = [
            "/truth/walls/mesh",
            "/truth/robot/body",
            "/map/robot/body",
            "/map/graph/edges",
            *(f"/map/rooms/{r}" for r in rooms),
            *(f"/map/graph/node/{r}" for r in rooms),
            *(f"/map/passages/{p}" for p in passages),
        ]
        held = wait_for_nodes(first, expected)
        assert any(n.startswith("/echoes/0/") for n in held)

        # A tab opened now gets the whole scene at once, the same as the first one.
        late = open_viewer(tabs, url)
        late_held = wait_for_nodes(late, expected, timeout=10.0)
        session_nodes = {n for n in held if n.startswith(("/map/", "/truth/", "/echoes/"))}
        assert session_nodes <= late_held

        shot = settled_screenshot(first, ARTIFACTS / "viewer.png")
        pixels = _pixels(shot)
        assert pixels.shape[:2] == (HEIGHT, WIDTH)
        coloured = (pixels.max(axis=2) - pixels.min(axis=2)) > 40
        assert coloured.mean() > 0.01, "the screenshot is (nearly) blank"
        assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 200
        if os.environ.get("ROOMGRAPH_UPDATE_SCREENSHOT") == "1":
            shutil.copyfile(ARTIFACTS / "viewer.png", README_COPY)


def test_a_room_drawn_with_two_clicks_is_explored(
    tabs: Any, service: Callable[..., AbstractContextManager[Service]]
) -> None:
    with service(fps=30.0, follow_new=False) as s:
        page = open_viewer(tabs, s.viewer.url)
        wait_for_nodes(page, ["/editor", "/truth/walls"])
        page.get_by_text("Editor", exact=True).click()
        page.get_by_text("edit mode (top-down)").click()
        s.wait(lambda: s.viewer.edit_mode)
        time.sleep(1.0)  # the camera turns to look straight down
        # Two clicks on the canvas, left of the GUI panel: opposite corners of a room.
        for x, y in [(250, 200), (550, 500)]:
            page.mouse.click(x, y)
            time.sleep(0.5)
        s.wait(lambda: len(s.viewer.editor.draft.rooms) == 1)
        (room,) = s.viewer.editor.draft.rooms
        assert room.width > 3 and room.height > 3  # a floor-sized room, not a sliver
        assert round(room.width, 1) == room.width  # corners snapped to the 0.1 m grid
        wait_for_nodes(page, [f"/editor/rooms/{room.id}"])
        page.get_by_text("explore this plan").click()
        s.wait(lambda: s.viewer.state.scenario is not None and not s.viewer.edit_mode)
        sid = s.viewer.session_id
        assert sid is not None
        r = s.client.post(f"/sessions/{sid}/step", json={"until": "space"})
        assert r.status_code == 200, r.text
        wait_for_nodes(page, ["/map/rooms/0", "/map/graph/node/0", "/map/robot/body"])
