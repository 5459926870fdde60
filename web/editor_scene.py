"""Drawing the floor-plan editor's draft into a viser scene, under ``/editor``.

``/editor/rooms/<id>`` (outline, floor, label), ``/editor/doors/<id>``, ``/editor/start`` (the
robot's start pose), ``/editor/pending`` (the first corner of a room being drawn) and a 0.1 m
``/editor/grid``. The whole draft is redrawn on each change (drafts are small).
"""

from __future__ import annotations

import math

import numpy as np
import viser

from core.floorplan import Door
from web.editor import Draft, Editor
from web.scene import lift, polyline_segments, rectangle_segments, yaw_wxyz

ROOM_COLOR = (60, 120, 200)
SELECTED_COLOR = (240, 140, 20)
DOOR_COLOR = (30, 170, 80)
ROOT = "/editor"


def door_segment(draft: Draft, door: Door) -> np.ndarray:
    """The door as a (1, 2, 3) segment along the wall it is in."""
    room = draft.room(door.between[0])
    theta = room.theta if room is not None else 0.0
    if room is not None:
        pos = room.wall_at(door.x, door.y, tolerance=1.0)
        if pos is not None and pos.side in ("left", "right"):
            theta += math.pi / 2
    d = np.array([math.cos(theta), math.sin(theta)]) * door.width / 2
    c = np.array([door.x, door.y])
    return polyline_segments(np.array([c - d, c + d]), 0.06)


class EditorDrawer:
    """Draws an :class:`~web.editor.Editor`'s draft."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self.scene = scene
        self.root = scene.add_frame(ROOT, show_axes=False, visible=False)
        self._drawn: list[str] = []

    @property
    def visible(self) -> bool:
        return bool(self.root.visible)

    @visible.setter
    def visible(self, on: bool) -> None:
        self.root.visible = on

    def draw(self, editor: Editor) -> None:
        """Redraw the draft, its selection and the half-drawn room."""
        for name in self._drawn:
            self.scene.remove_by_name(name)
        self._drawn = []
        draft, sel, scene = editor.draft, editor.selection, self.scene
        corners = np.concatenate([r.corners() for r in draft.rooms] or [np.zeros((1, 2))])
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        size = float(max(20.0, *(hi - lo + 10.0)))
        centre = np.round((lo + hi) / 2)
        scene.add_grid(
            self._name("grid"),
            width=size,
            height=size,
            cell_size=0.1,
            section_size=1.0,
            position=(float(centre[0]), float(centre[1]), -0.002),
            cell_color=(225, 225, 230),
            section_color=(170, 170, 180),
        )
        for room in draft.rooms:
            chosen = sel is not None and sel.kind == "room" and sel.id == room.id
            color = SELECTED_COLOR if chosen else ROOM_COLOR
            name = self._name(f"rooms/{room.id}")
            outline = rectangle_segments(room.pose, room.width, room.height, 0.03)
            scene.add_line_segments(name, outline, color, thickness=0.06)
            scene.add_box(
                f"{name}/floor",
                color=color,
                dimensions=(room.width, room.height, 0.01),
                opacity=0.18,
                position=(room.x, room.y, 0.005),
                wxyz=yaw_wxyz(room.theta),
                cast_shadow=False,
                receive_shadow=False,
            )
            scene.add_label(
                f"{name}/label",
                f"{room.id}  {room.width:.1f} × {room.height:.1f} m",
                position=(room.x, room.y, 0.05),
            )
        for door in draft.doors:
            chosen = sel is not None and sel.kind == "door" and sel.id == door.id
            scene.add_line_segments(
                self._name(f"doors/{door.id}"),
                door_segment(draft, door),
                SELECTED_COLOR if chosen else DOOR_COLOR,
                thickness=0.16,
            )
        start = draft.start_pose()
        scene.add_frame(
            self._name("start"),
            axes_length=0.4,
            axes_radius=0.03,
            position=(start.x, start.y, 0.02),
            wxyz=yaw_wxyz(start.theta),
        )
        if editor.pending is not None:
            scene.add_icosphere(
                self._name("pending"),
                radius=0.08,
                color=SELECTED_COLOR,
                position=lift([editor.pending], 0.05)[0],
            )

    def _name(self, name: str) -> str:
        full = f"{ROOT}/{name}"
        self._drawn.append(full)
        return full
