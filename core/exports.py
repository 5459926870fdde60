"""The map (SPEC §5) as GeoJSON and as a ROS ``map_server`` occupancy map.

GeoJSON
-------
:func:`map_to_geojson` gives a ``FeatureCollection`` (RFC 7946 [1]_): one ``Polygon`` feature
per space, its exterior ring counter-clockwise and closed (the first position repeated at the
end), and one ``Point`` feature per passage at its centre. ``properties.kind`` tells them
apart (``"space"``, ``"passage"``); a space carries ``id``, ``width``, ``height``, ``theta``,
``votes`` (and ``x``, ``y``, ``points``), a passage ``id``, ``from``, ``to``, ``wall``,
``offset``, ``width`` (and ``traversable``). Feature ids are ``"space/<id>"`` and
``"passage/<id>"``.

Coordinates are **local metres**, not longitude and latitude: x and y of the ``map`` frame
(origin at the first space's centre, REP-103 axes), or of the ``world`` frame with
``frame="world"`` (carried there by the map's ``map_to_world``; ``theta`` is then the world
heading). RFC 7946 §4 allows other coordinate reference systems only "by prior arrangement";
this is that arrangement, and the collection says so in a foreign member::

    "roomgraph": {"format": "roomgraph.geojson/1", "frame": "map", "units": "m", ...}

Spec-strict tools (GDAL with ``RFC7946=TRUE``, geojsonlint) will read the numbers as degrees.
Positions are rounded to the micrometre.

Occupancy map
-------------
:func:`rasterise_map` draws the map on a grid (default 0.05 m/pixel) and
:func:`write_map_server` saves it as the YAML + PGM pair that ROS ``map_server`` (and
:func:`core.occupancy.load_occupancy`) reads, in the form ROS's ``map_saver`` writes: a binary
``P5`` PGM, top row first, free 254, occupied 0, unknown 205; YAML with ``negate: 0``,
``occupied_thresh: 0.65``, ``free_thresh: 0.196``, ``mode: trinary`` and ``origin`` the pose
of the lower-left pixel's lower-left corner (yaw 0: the grid's axes are the frame's).

Pixels are classified by their centres, in this order, each step overriding the last:

1. everything is unknown;
2. a pixel inside a space's rectangle is free;
3. a pixel outside a rectangle but within ``wall_px`` pixels of it (a band hugging the
   rectangle's sides, corners included) is occupied: the wall's inner face is the side, so the
   free space read back is the rectangle itself;
4. each passage is cut free: a box ``width`` wide along its wall, reaching from its wall line
   through the wall band and, for an explored passage, across the gap to the destination
   space (at most :data:`MAX_PASSAGE_REACH`) and through that space's wall band, wherever
   it lies (back inside the passage's own space when the two are closer than the band or
   overlap); an unexplored passage opens on unknown space.

Walls win over free space where two spaces overlap (what the robot saw as a wall stays one);
the grid covers every rectangle and its walls plus ``margin`` on each side.

References
----------
.. [1] H. Butler et al., "The GeoJSON Format", RFC 7946, IETF, 2016.
.. [2] ROS ``map_server`` / ``map_saver`` (ros-planning/navigation), the YAML + PGM format.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import stat
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from core.geometry import FloatArray, Pose2, wrap_angle
from core.metrics import rectangle_polygon
from core.occupancy import FREE, OCCUPIED, UNKNOWN
from core.validate import as_array as _list
from core.validate import as_object as _mapping
from core.validate import required as _get

Int8Array = npt.NDArray[np.int8]
Frame = Literal["map", "world"]

#: The map document's ``format``.
MAP_FORMAT = "roomgraph.map/1"
#: The ``format`` named in the GeoJSON collection's ``roomgraph`` member.
GEOJSON_FORMAT = "roomgraph.geojson/1"
#: PGM grey levels of ROS ``map_saver``.
PGM_FREE, PGM_OCCUPIED, PGM_UNKNOWN = 254, 0, 205
#: Thresholds written to the YAML (ROS 1 ``map_saver``).
OCCUPIED_THRESH, FREE_THRESH = 0.65, 0.196
#: Farthest a passage cut reaches beyond its wall towards its destination space [m].
MAX_PASSAGE_REACH = 1.0
#: Largest grid written, in pixels (rows × columns).
MAX_PIXELS = 100_000_000
_WALLS = ("right", "top", "left", "bottom")
_NORMALS = {"right": (1.0, 0.0), "top": (0.0, 1.0), "left": (-1.0, 0.0), "bottom": (0.0, -1.0)}
_DECIMALS = 6


# --------------------------------------------------------------------------------------------
# Reading the map document


@dataclass(frozen=True)
class _Space:
    id: int
    x: float
    y: float
    width: float
    height: float
    theta: float
    votes: int
    points: int

    def pose(self) -> Pose2:
        return Pose2(self.x, self.y, self.theta)


@dataclass(frozen=True)
class _Passage:
    id: int
    origin: int
    to: int | None
    wall: str | None
    offset: float | None
    width: float
    x: float
    y: float
    traversable: bool


def _number(value: object, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{path}: must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{path}: must be finite, got {out!r}")
    return out


def _whole(value: object, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{path}: must be an integer, got {value!r}")
    return int(value)


def _parse(data: object) -> tuple[tuple[_Space, ...], tuple[_Passage, ...], Pose2, str]:
    doc = _mapping(data, "$")
    if doc.get("format") != MAP_FORMAT:
        raise ValueError(f"format: must be {MAP_FORMAT!r}, got {doc.get('format')!r}")
    spaces = []
    for i, raw in enumerate(_list(_get(doc, "rooms", ""), "rooms")):
        path = f"rooms[{i}]"
        room = _mapping(raw, path)
        space = _Space(
            id=_whole(_get(room, "id", path), f"{path}.id"),
            x=_number(_get(room, "x", path), f"{path}.x"),
            y=_number(_get(room, "y", path), f"{path}.y"),
            width=_number(_get(room, "width", path), f"{path}.width"),
            height=_number(_get(room, "height", path), f"{path}.height"),
            theta=_number(room.get("theta", 0.0), f"{path}.theta"),
            votes=_whole(room.get("votes", 0), f"{path}.votes"),
            points=_whole(room.get("points", 0), f"{path}.points"),
        )
        if not (space.width > 0 and space.height > 0):
            raise ValueError(f"{path}: width and height must be > 0")
        spaces.append(space)
    ids = [s.id for s in spaces]
    if len(set(ids)) != len(ids):
        raise ValueError(f"rooms: duplicate room ids in {ids}")
    passages = []
    for i, raw in enumerate(_list(_get(doc, "passages", ""), "passages")):
        path = f"passages[{i}]"
        p = _mapping(raw, path)
        origin = _whole(_get(p, "from", path), f"{path}.from")
        to_raw = p.get("to")
        to = None if to_raw is None else _whole(to_raw, f"{path}.to")
        for end, value in (("from", origin), ("to", to)):
            if value is not None and value not in ids:
                raise ValueError(f"{path}.{end}: unknown room {value}")
        wall = p.get("wall")
        if wall is not None and wall not in _WALLS:
            raise ValueError(f"{path}.wall: must be one of {', '.join(_WALLS)}, got {wall!r}")
        offset = None if p.get("offset") is None else _number(p["offset"], f"{path}.offset")
        width = _number(_get(p, "width", path), f"{path}.width")
        if width <= 0:
            raise ValueError(f"{path}.width: must be > 0, got {width!r}")
        passages.append(
            _Passage(
                id=_whole(_get(p, "id", path), f"{path}.id"),
                origin=origin,
                to=to,
                wall=wall,
                offset=offset,
                width=width,
                x=_number(_get(p, "x", path), f"{path}.x"),
                y=_number(_get(p, "y", path), f"{path}.y"),
                traversable=bool(p.get("traversable", True)),
            )
        )
    m2w_raw = _mapping(doc.get("map_to_world", {"x": 0.0, "y": 0.0, "theta": 0.0}), "map_to_world")
    m2w = Pose2(
        _number(_get(m2w_raw, "x", "map_to_world"), "map_to_world.x"),
        _number(_get(m2w_raw, "y", "map_to_world"), "map_to_world.y"),
        _number(m2w_raw.get("theta", 0.0), "map_to_world.theta"),
    )
    name = doc.get("name")
    return tuple(spaces), tuple(passages), m2w, name if isinstance(name, str) else ""


def _frame(frame: str, m2w: Pose2) -> Pose2:
    if frame == "map":
        return Pose2.identity()
    if frame == "world":
        return m2w
    raise ValueError(f"frame must be 'map' or 'world', got {frame!r}")


def _round(value: float) -> float:
    out = round(float(value), _DECIMALS)
    return 0.0 if out == 0 else out  # no "-0.0"


# --------------------------------------------------------------------------------------------
# GeoJSON


def map_to_geojson(map: Mapping[str, Any], *, frame: Frame = "map") -> dict[str, Any]:
    """The map as a GeoJSON ``FeatureCollection`` in local metres.

    Parameters
    ----------
    map : dict
        The SPEC §5 map document (``"format": "roomgraph.map/1"``).
    frame : {"map", "world"}
        The frame of the coordinates: the map's own (default) or the world's, through
        ``map_to_world``.

    Returns
    -------
    dict
        Plain JSON: spaces as ``Polygon`` features (closed counter-clockwise rings, corners
        from the space's (−w/2, −h/2) corner), passages as ``Point`` features; see the module
        notes for the properties and the coordinate convention.

    Raises
    ------
    ValueError
        A malformed map (the message starts with the JSON path of the problem) or an unknown
        ``frame``.
    """
    spaces, passages, m2w, name = _parse(map)
    to_frame = _frame(frame, m2w)
    features: list[dict[str, Any]] = []
    for s in spaces:
        pose = to_frame @ s.pose()
        corners = rectangle_polygon(pose.x, pose.y, s.width, s.height, pose.theta)
        ring = [[_round(x), _round(y)] for x, y in corners.tolist()]
        ring.append(list(ring[0]))
        features.append(
            {
                "type": "Feature",
                "id": f"space/{s.id}",
                "geometry": {"type": "Polygon", "coordinates": [ring]},
                "properties": {
                    "kind": "space",
                    "id": s.id,
                    "x": _round(pose.x),
                    "y": _round(pose.y),
                    "width": s.width,
                    "height": s.height,
                    "theta": float(wrap_angle(pose.theta)),
                    "votes": s.votes,
                    "points": s.points,
                },
            }
        )
    for p in passages:
        x, y = (float(v) for v in to_frame.apply((p.x, p.y)).reshape(2))
        features.append(
            {
                "type": "Feature",
                "id": f"passage/{p.id}",
                "geometry": {"type": "Point", "coordinates": [_round(x), _round(y)]},
                "properties": {
                    "kind": "passage",
                    "id": p.id,
                    "from": p.origin,
                    "to": p.to,
                    "wall": p.wall,
                    "offset": p.offset,
                    "width": p.width,
                    "traversable": p.traversable,
                },
            }
        )
    return {
        "type": "FeatureCollection",
        "name": name,
        "roomgraph": {
            "format": GEOJSON_FORMAT,
            "source": MAP_FORMAT,
            "frame": frame,
            "units": "m",
            "coordinates": f"x, y in metres in the {frame} frame (not longitude, latitude)",
            "map_to_world": m2w.to_dict(),
        },
        "features": features,
    }


def write_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    A reader sees the old file or the new one, never part of one. A new file ends up readable
    by everyone (mode 0644), as a plain ``open`` would leave it under the usual umask; a file
    replaced keeps its mode. A symbolic link is followed (its target is replaced, the link
    stays), and a path that is no regular file (``/dev/stdout``, a named pipe) is written
    through, as a shell redirection would.

    Raises
    ------
    OSError
        The folder is missing or not writable, or ``path`` is a folder; nothing is left
        behind.
    """
    target = Path(os.path.realpath(path))
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        mode = None
    if mode is not None and stat.S_ISDIR(mode):
        raise IsADirectoryError(errno.EISDIR, "is a folder", str(path))
    if mode is not None and not stat.S_ISREG(mode):
        with open(target, "wb") as fh:
            fh.write(data)
        return
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.fchmod(fd, 0o644 if mode is None else stat.S_IMODE(mode))
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_geojson(
    map: Mapping[str, Any], path: str | os.PathLike[str], *, frame: Frame = "map"
) -> Path:
    """Write :func:`map_to_geojson` to a file, atomically (temporary file, then rename).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        As :func:`map_to_geojson`.
    OSError
        The folder cannot be written.
    """
    doc = map_to_geojson(map, frame=frame)
    out = Path(path)
    write_atomic(out, (json.dumps(doc, allow_nan=False, indent=1) + "\n").encode("utf-8"))
    return out


# --------------------------------------------------------------------------------------------
# Occupancy map


@dataclass(frozen=True, eq=False)
class RasterMap:
    """A map drawn on a grid, bottom row first (as a ROS ``OccupancyGrid``).

    Attributes
    ----------
    data : (H, W) int8
        :data:`core.occupancy.FREE` (0), ``OCCUPIED`` (100) or ``UNKNOWN`` (−1); row 0 is the
        bottom row; cell ``(i, j)`` covers ``[j, j + 1] × [i, i + 1]`` times the resolution
        from ``origin``.
    resolution : float, m
        Side of a pixel.
    origin : Pose2
        The lower-left corner of cell (0, 0), in the chosen frame (yaw 0).
    frame : {"map", "world"}
    """

    data: Int8Array
    resolution: float
    origin: Pose2
    frame: str = "map"

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W): rows and columns."""
        h, w = self.data.shape
        return int(h), int(w)

    def pgm_bytes(self) -> bytes:
        """The grid as a binary (P5) PGM, top row first, in ``map_saver``'s grey levels."""
        grey = np.full(self.data.shape, PGM_UNKNOWN, dtype=np.uint8)
        grey[self.data == FREE] = PGM_FREE
        grey[self.data == OCCUPIED] = PGM_OCCUPIED
        h, w = self.shape
        header = f"P5\n# CREATOR: roomgraph {self.resolution:.3f} m/pix\n{w} {h}\n255\n"
        return header.encode("ascii") + np.ascontiguousarray(grey[::-1]).tobytes()

    def yaml_text(self, image: str) -> str:
        """The ``map_server`` YAML describing this grid stored in ``image``."""
        return (
            f"image: {image}\n"
            f"resolution: {self.resolution!r}\n"
            f"origin: [{self.origin.x!r}, {self.origin.y!r}, 0.0]\n"
            "negate: 0\n"
            f"occupied_thresh: {OCCUPIED_THRESH}\n"
            f"free_thresh: {FREE_THRESH}\n"
            "mode: trinary\n"
        )


def _entry(space: _Space, point: FloatArray, direction: FloatArray) -> float | None:
    """Signed distance along ``direction`` from ``point`` to where the line through it enters
    ``space`` [m]: negative when ``point`` is already inside, that far past the side the line
    came in by; None when the ray forward from ``point`` misses ``space``."""
    local_p = space.pose().inverse().apply(point).reshape(2)
    c, s = math.cos(space.theta), math.sin(space.theta)
    d = np.array([c * direction[0] + s * direction[1], -s * direction[0] + c * direction[1]])
    lo, hi = -math.inf, math.inf
    for k, half in ((0, space.width / 2), (1, space.height / 2)):
        if abs(d[k]) < 1e-12:
            if abs(local_p[k]) >= half:
                return None
            continue
        t0, t1 = (-half - local_p[k]) / d[k], (half - local_p[k]) / d[k]
        lo, hi = max(lo, min(t0, t1)), min(hi, max(t0, t1))
    if hi < max(lo, 0.0):
        return None
    return lo


def _outward(space: _Space, passage: _Passage) -> tuple[FloatArray, FloatArray]:
    """Outward normal and tangent of the wall a passage lies on (map frame)."""
    wall = passage.wall
    if wall is None:  # the nearest wall of its space
        u, v = space.pose().inverse().apply((passage.x, passage.y)).reshape(2)
        gaps = {
            "right": abs(space.width / 2 - u),
            "left": abs(space.width / 2 + u),
            "top": abs(space.height / 2 - v),
            "bottom": abs(space.height / 2 + v),
        }
        wall = min(_WALLS, key=lambda w: gaps[w])
    nx, ny = _NORMALS[wall]
    c, s = math.cos(space.theta), math.sin(space.theta)
    n = np.array([c * nx - s * ny, s * nx + c * ny])
    return n, np.array([-n[1], n[0]])


def _pixel_centres(
    x0: float, y0: float, res: float, rows: slice, cols: slice
) -> tuple[FloatArray, FloatArray]:
    ys = y0 + (np.arange(rows.start, rows.stop) + 0.5) * res
    xs = x0 + (np.arange(cols.start, cols.stop) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    return gx, gy


def _window(
    corners: FloatArray, pad: float, x0: float, y0: float, res: float, shape: tuple[int, int]
) -> tuple[slice, slice]:
    lo = corners.min(axis=0) - pad
    hi = corners.max(axis=0) + pad
    j0 = max(math.floor((lo[0] - x0) / res), 0)
    j1 = min(math.ceil((hi[0] - x0) / res) + 1, shape[1])
    i0 = max(math.floor((lo[1] - y0) / res), 0)
    i1 = min(math.ceil((hi[1] - y0) / res) + 1, shape[0])
    return slice(i0, max(i0, i1)), slice(j0, max(j0, j1))


def rasterise_map(
    map: Mapping[str, Any],
    *,
    resolution: float = 0.05,
    wall_px: int = 2,
    margin: float = 0.5,
    frame: Frame = "map",
) -> RasterMap:
    """Draw the map's spaces, walls and passages on an occupancy grid.

    Parameters
    ----------
    map : dict
        The SPEC §5 map document.
    resolution : float, m
        Pixel side, in [0.005, 1].
    wall_px : int
        Wall thickness in pixels, ≥ 1.
    margin : float, m
        Unknown border around everything drawn, ≥ 0.
    frame : {"map", "world"}
        The grid's frame: the map's (default) or the world's (rectangles carried there by
        ``map_to_world``; the grid stays axis-aligned with the world).

    Returns
    -------
    RasterMap
        See the module notes for how each pixel is classified. A map without spaces gives a
        1 × 1 unknown grid at the frame's origin.

    Raises
    ------
    ValueError
        A malformed map, a parameter out of range, or a grid of more than
        :data:`MAX_PIXELS` pixels.
    """
    res = _number(resolution, "resolution")
    if not 0.005 <= res <= 1.0:
        raise ValueError(f"resolution must be in [0.005, 1] m, got {res!r}")
    if isinstance(wall_px, bool) or not isinstance(wall_px, int) or not 1 <= wall_px <= 100:
        raise ValueError(f"wall_px must be a whole number in [1, 100], got {wall_px!r}")
    pad = _number(margin, "margin")
    if pad < 0:
        raise ValueError(f"margin must be >= 0, got {pad!r}")
    spaces, passages, m2w, _ = _parse(map)
    to_frame = _frame(frame, m2w)
    placed = [
        _Space(s.id, p.x, p.y, s.width, s.height, p.theta, s.votes, s.points)
        for s, p in ((s, to_frame @ s.pose()) for s in spaces)
    ]
    if not placed:
        return RasterMap(np.full((1, 1), UNKNOWN, dtype=np.int8), res, Pose2.identity(), frame)
    thick = wall_px * res
    corners = [rectangle_polygon(s.x, s.y, s.width, s.height, s.theta) for s in placed]
    every = np.concatenate(corners)
    lo = every.min(axis=0) - thick - pad
    hi = every.max(axis=0) + thick + pad
    x0 = math.floor(lo[0] / res) * res
    y0 = math.floor(lo[1] / res) * res
    cols = max(1, math.ceil((hi[0] - x0) / res - 1e-9))
    rows = max(1, math.ceil((hi[1] - y0) / res - 1e-9))
    if rows * cols > MAX_PIXELS:
        span = hi - lo
        raise ValueError(
            f"the map spans {span[0]:.4g} × {span[1]:.4g} m, {float(cols):.4g} × "
            f"{float(rows):.4g} pixels at {res:g} m per pixel (more than {MAX_PIXELS}): use a "
            "coarser resolution"
        )
    shape = (rows, cols)
    free = np.zeros(shape, dtype=bool)
    wall = np.zeros(shape, dtype=bool)
    for s, c in zip(placed, corners, strict=True):
        r, q = _window(c, thick, x0, y0, res, shape)
        gx, gy = _pixel_centres(x0, y0, res, r, q)
        cos, sin = math.cos(s.theta), math.sin(s.theta)
        u = np.abs((gx - s.x) * cos + (gy - s.y) * sin)
        v = np.abs(-(gx - s.x) * sin + (gy - s.y) * cos)
        inside = (u < s.width / 2) & (v < s.height / 2)
        band = ~inside & (u < s.width / 2 + thick) & (v < s.height / 2 + thick)
        free[r, q] |= inside
        wall[r, q] |= band
    data = np.full(shape, UNKNOWN, dtype=np.int8)
    data[free] = FREE
    data[wall] = OCCUPIED
    by_id = {s.id: s for s in placed}
    for p in passages:
        origin = by_id[p.origin]
        centre = to_frame.apply((p.x, p.y)).reshape(2)
        normal, tangent = _outward(origin, p)
        # From the passage's centre on the wall line: a little back into its space, out
        # through its wall band and, when it leads somewhere, into the destination space,
        # through that space's wall band too, which reaches back into this space where the
        # two stand closer than a band's width apart or overlap.
        behind = res / 4
        ahead = thick + res / 4
        if p.to is not None and p.to in by_id:
            entry = _entry(by_id[p.to], centre, normal)
            if entry is not None and -MAX_PASSAGE_REACH <= entry <= MAX_PASSAGE_REACH:
                ahead = max(ahead, entry + res / 4)
                behind = max(behind, thick - entry + res / 4)
        mid = centre + normal * (ahead - behind) / 2
        half_across = (ahead + behind) / 2
        half_along = max(p.width, res) / 2
        box = np.array(
            [
                mid + normal * a * half_across + tangent * b * half_along
                for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))
            ]
        )
        r, q = _window(box, 0.0, x0, y0, res, shape)
        gx, gy = _pixel_centres(x0, y0, res, r, q)
        a = np.abs((gx - mid[0]) * normal[0] + (gy - mid[1]) * normal[1])
        b = np.abs((gx - mid[0]) * tangent[0] + (gy - mid[1]) * tangent[1])
        cut = (a <= half_across) & (b <= half_along)
        data[r, q][cut] = FREE
    data.setflags(write=False)
    return RasterMap(data, res, Pose2(x0, y0, 0.0), frame)


def write_map_server(
    map: Mapping[str, Any],
    directory: str | os.PathLike[str],
    *,
    name: str = "map",
    resolution: float = 0.05,
    wall_px: int = 2,
    margin: float = 0.5,
    frame: Frame = "map",
) -> Path:
    """Save the map as a ROS ``map_server`` occupancy map: ``<name>.yaml`` + ``<name>.pgm``.

    Parameters
    ----------
    map : dict
        The SPEC §5 map document.
    directory : str or path-like
        Created if missing.
    name : str
        File stem: letters, digits, ``-``, ``_`` and ``.``, not starting with a dot.
    resolution, wall_px, margin, frame
        As for :func:`rasterise_map`.

    Returns
    -------
    Path
        The YAML file; :func:`core.occupancy.load_occupancy` reads it back.

    Raises
    ------
    ValueError
        As for :func:`rasterise_map`, or a bad ``name``.
    OSError
        The folder cannot be created or written.

    Notes
    -----
    Each file is written to a temporary file in ``directory`` and renamed into place, the image
    first, so a reader never sees a YAML naming a missing or half-written image.
    """
    if (
        not isinstance(name, str)
        or not name
        or name.startswith(".")
        or not all(ch.isalnum() or ch in "-_." for ch in name)
    ):
        raise ValueError(f"name must be a plain file stem (letters, digits, -, _, .), got {name!r}")
    raster = rasterise_map(map, resolution=resolution, wall_px=wall_px, margin=margin, frame=frame)
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    image = f"{name}.pgm"
    write_atomic(folder / image, raster.pgm_bytes())
    yaml_path = folder / f"{name}.yaml"
    write_atomic(yaml_path, raster.yaml_text(image).encode("utf-8"))
    return yaml_path
