"""The map (SPEC §5) in other formats: a networkx room graph (GraphML, node-link JSON) and SVG.

The room graph
--------------
An undirected multigraph in the ``map`` frame [m, rad]: one node per space, id ``"r<id>"``
(``kind="room"``, centre ``cx, cy``, sides ``w, h``, ``yaw``, ``votes``, ``points``), one edge
per explored passage (``kind="passage"``, ``id``, the paper's ``wall``/``offset``/``width``, the
centre ``x, y``), keyed by passage id so two doors between the same rooms stay two edges. A
passage found but not explored leads to a node of its own, ``"p<id>"``
(``kind="frontier"``). Graph attributes: ``format``, ``frame_id="map"``, ``units="m"``, and
``map_to_world_x/_y/_theta``. Every value is a number or a string (GraphML has no lists).

SVG
---
``viewBox`` in metres with y flipped (SVG's y points down): a map point (x, y) is drawn at
(x, −y). Rooms are outlined rectangles, passages short thick segments on their wall, labelled
with their ids.
"""

from __future__ import annotations

import io
import math
from typing import Any
from xml.sax.saxutils import escape

import networkx as nx


def room_graph(map_data: dict[str, Any]) -> nx.MultiGraph[str]:
    """The map as a networkx multigraph (see the module notes)."""
    to_world = map_data.get("map_to_world") or {}
    graph: nx.MultiGraph[str] = nx.MultiGraph(
        format=str(map_data.get("format", "roomgraph.map/1")),
        frame_id="map",
        units="m",
        map_to_world_x=float(to_world.get("x", 0.0)),
        map_to_world_y=float(to_world.get("y", 0.0)),
        map_to_world_theta=float(to_world.get("theta", 0.0)),
    )
    for room in map_data.get("rooms", []):
        graph.add_node(
            f"r{room['id']}",
            kind="room",
            room=int(room["id"]),
            cx=float(room["x"]),
            cy=float(room["y"]),
            w=float(room["width"]),
            h=float(room["height"]),
            yaw=float(room.get("theta", 0.0)),
            votes=int(room.get("votes", 0)),
            points=int(room.get("points", 0)),
        )
    for passage in map_data.get("passages", []):
        origin = f"r{passage['from']}"
        if passage.get("to") is None:
            target = f"p{passage['id']}"
            graph.add_node(
                target,
                kind="frontier",
                passage=int(passage["id"]),
                cx=float(passage["x"]),
                cy=float(passage["y"]),
            )
        else:
            target = f"r{passage['to']}"
        graph.add_edge(
            origin,
            target,
            key=int(passage["id"]),
            kind="passage",
            id=int(passage["id"]),
            wall=str(passage["wall"]),
            offset=float(passage["offset"]),
            width=float(passage["width"]),
            x=float(passage["x"]),
            y=float(passage["y"]),
            explored="false" if passage.get("to") is None else "true",
        )
    return graph


def to_graphml(map_data: dict[str, Any]) -> bytes:
    """GraphML (UTF-8) of the room graph, written by networkx."""
    buffer = io.BytesIO()
    nx.write_graphml(room_graph(map_data), buffer, encoding="utf-8", prettyprint=True)
    return buffer.getvalue()


def to_node_link(map_data: dict[str, Any]) -> dict[str, Any]:
    """networkx node-link JSON of the room graph (edge list under ``"edges"``)."""
    data: dict[str, Any] = nx.node_link_data(room_graph(map_data), edges="edges")
    return data


def _num(value: float) -> str:
    return f"{value:.4f}".rstrip("0").rstrip(".") if math.isfinite(value) else "0"


def _room_corners(room: dict[str, Any]) -> list[tuple[float, float]]:
    c, s = math.cos(room.get("theta", 0.0)), math.sin(room.get("theta", 0.0))
    hw, hh = room["width"] / 2, room["height"] / 2
    out = []
    for u, v in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh)):
        out.append((room["x"] + u * c - v * s, room["y"] + u * s + v * c))
    return out


def _passage_segment(
    passage: dict[str, Any], rooms: dict[Any, dict[str, Any]]
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The passage as a segment along its wall, centred on (x, y) [m]."""
    theta = float(rooms.get(passage["from"], {}).get("theta", 0.0))
    if passage["wall"] in ("left", "right"):
        theta += math.pi / 2
    half = passage["width"] / 2
    dx, dy = half * math.cos(theta), half * math.sin(theta)
    x, y = passage["x"], passage["y"]
    return (x - dx, y - dy), (x + dx, y + dy)


def to_svg(map_data: dict[str, Any], margin: float = 0.5) -> str:
    """A drawing of the map: ``viewBox`` in metres, y up (see the module notes)."""
    rooms = list(map_data.get("rooms", []))
    passages = list(map_data.get("passages", []))
    by_id = {room["id"]: room for room in rooms}
    xs: list[float] = []
    ys: list[float] = []
    for room in rooms:
        for x, y in _room_corners(room):
            xs.append(x)
            ys.append(y)
    for passage in passages:
        xs.append(passage["x"])
        ys.append(passage["y"])
    if not xs:
        xs, ys = [0.0], [0.0]
    x0, x1 = min(xs) - margin, max(xs) + margin
    y0, y1 = min(ys) - margin, max(ys) + margin
    width, height = x1 - x0, y1 - y0
    stroke = max(width, height) / 400
    font = max(0.15, min(width, height) / 40)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{_num(x0)} {_num(-y1)} '
        f'{_num(width)} {_num(height)}" width="{_num(width * 50)}" '
        f'height="{_num(height * 50)}">',
        "<title>roomgraph map (map frame, metres, y up)</title>",
        f'<g fill="none" stroke="#1f4e79" stroke-width="{_num(stroke * 2)}">',
    ]
    for room in rooms:
        points = " ".join(f"{_num(x)},{_num(-y)}" for x, y in _room_corners(room))
        lines.append(f'<polygon id="room-{escape(str(room["id"]))}" points="{points}"/>')
    lines.append("</g>")
    lines.append(f'<g stroke-width="{_num(stroke * 6)}" stroke-linecap="butt">')
    for passage in passages:
        (ax, ay), (bx, by) = _passage_segment(passage, by_id)
        colour = "#c0392b" if passage.get("to") is None else "#27ae60"
        lines.append(
            f'<line id="passage-{escape(str(passage["id"]))}" x1="{_num(ax)}" y1="{_num(-ay)}" '
            f'x2="{_num(bx)}" y2="{_num(-by)}" stroke="{colour}"/>'
        )
    lines.append("</g>")
    lines.append(
        f'<g font-family="sans-serif" font-size="{_num(font)}" fill="#333" '
        'text-anchor="middle" dominant-baseline="middle">'
    )
    for room in rooms:
        lines.append(
            f'<text x="{_num(room["x"])}" y="{_num(-room["y"])}">{escape(str(room["id"]))}</text>'
        )
    lines.append("</g>")
    lines.append("</svg>")
    return "\n".join(lines) + "\n"
