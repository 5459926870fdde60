"""Occupancy-map worlds: ROS ``map_server`` maps as walls, free space and ground truth.

A floor can be a ROS ``map_server`` map (SPEC §3): a YAML file naming an image (PGM or PNG,
top row first) with its ``resolution`` [m/pixel], ``origin`` ``[x, y, yaw]`` (the pose of the
lower-left pixel's lower-left corner in the world) and thresholds. :func:`load_occupancy` reads
it into an :class:`OccupancyMap`, :func:`world_from_occupancy` turns it into a
:class:`~core.world.World` the simulator can run in, :func:`truth_from_segmentation` derives
the rooms and doors to score a map against from the optional ``ground_truth`` segmentation
image, and :func:`start_pose` picks where a robot can start.

Pixels
------
As in ``map_server``, a pixel's colour channels are averaged to an intensity ``x`` in [0, 1]
and its occupancy probability is ``p = 1 − x`` (``p = x`` when ``negate`` is set).
``mode: trinary`` (the default) gives occupied (100) for ``p > occupied_thresh``, free (0)
for ``p < free_thresh`` and unknown (−1) otherwise; ``mode: scale`` gives the same two
extremes, ``1 + 98 (p − free_thresh) / (occupied_thresh − free_thresh)`` rounded in between
and unknown for a pixel that is not fully opaque; ``mode: raw`` keeps the pixel value (0–255,
after ``negate``) as the cell value when it is at most 100 and unknown above. Alpha is
otherwise ignored. :attr:`OccupancyMap.data` is stored **bottom row first**, like a ROS
``OccupancyGrid``: cell ``(i, j)`` covers ``[j, j + 1] × [i, i + 1]`` times the resolution
in the map frame, which the origin pose places in the world.

Walls
-----
A robot can only stand on free cells and a sonar must see something where the map knows
nothing, so walls are the boundary between free cells and all others (occupied or unknown).
A free cell is one the map calls free that is also white (``free_thresh`` of
:func:`world_from_occupancy`, default :data:`WHITE_THRESH`): drawn maps paint walls in light
greys that ``map_server``'s usual threshold of 0.196 calls free (the walls of the ipa
Freiburg52 floor are grey 211); ROS-saved maps (free 254) are the same either way. The
boundary is traced as closed loops of pixel edges, free space on the left (outer boundaries
counter-clockwise, obstacles clockwise); straight runs become single axis-aligned segments,
and with ``simplify`` > 0 each loop is simplified (Douglas–Peucker [2]_, closed) so that
staircases become slanted walls and scan noise straight ones. A loop vertex turning by at
least ``corner_angle``, both at the vertex and between the outline's points ``corner_scale``
before and after it, is a corner: concave when it turns towards the free side (its bisector
points into the free space, its half-angle is half the free angle), convex otherwise. The
steps of a staircase turn back at once and are no corners; the two corners of a door jamb in
a thin wall are. Free regions smaller than ``min_free_area`` (pockets inside walls, specks
outside the building) are dropped: nothing can reach or see them.

The world is an :class:`OccupancyWorld`, a :class:`~core.world.World` whose collision query
looks the disc's centre up in the free-cell grid and measures only the wall segments in the
buckets the disc overlaps; its ``free_boxes`` hold the same free cells merged into
rectangles, so a plain ``World`` built from its fields gives the same answers, only slower.
:func:`start_pose` takes the free cell farthest from everything else (an exact Euclidean
distance transform [3]_).

Ground truth
------------
The ``ground_truth`` image (ipa room-segmentation benchmark convention, Bormann et al. [1]_)
is the map with a line drawn across every doorway, so every room is a connected region of
white pixels. Here *white* means an occupancy probability below ``white_thresh`` (0.02: grey
level ≥ 250 of 255; the images are anti-aliased, and a lower level lets pale line pixels leak
one room into the next). Rooms are the 4-connected white regions of at least
``min_room_area``, numbered in raster order from the image's top row (the numbering of
``ground-truth/*.json``). A room whose pixels fill at least ``rectangle_fill`` of their
axis-aligned (or else minimum-area) bounding rectangle is that rectangle; any other room is
its exact pixel outline, holes joined to the outside by zero-width bridges (a ring corridor
keeps the rooms inside it out of its polygon; areas, centroids and clipping by convex polygons
stay exact). Door lines are the pixels white in the plain map but not in the segmentation,
grouped 8-connected; a line touching (4-neighbours) exactly two rooms is a door between them,
centred at the line's pixel centroid (``door_centre="box"``: its bounding box's centre), as
wide as its bounding box's longer side. A line touching three or more rooms (a corridor split
at a junction) or only one is not a door.

Agreement with ``ground-truth/*.json``
--------------------------------------
:func:`compare_with_reference` on the twelve ipa floors, rooms matched one to one by
bounding-box IoU ≥ 0.8, doors by centre distance ≤ 0.2 m ("box": with ``door_centre="box"``;
"bench": rooms kept by :func:`benchmark_truth`, here / in the reference):

===============  =====  =======  =====  =====  =======  ===  =========  =====
floor            rooms  matched  doors  found  matched  box  worst [m]  bench
===============  =====  =======  =====  =====  =======  ===  =========  =====
Freiburg52_scan  10     10       11     11     11       11   0.035      9/9
Freiburg79_scan  18     18       17     15     15       15   0.060      16/15
lab_a_scan       46     46       45     45     45       45   0.049      45/45
lab_b_scan       24     24       25     24     21       24   0.053      21/21
lab_c_scan       17     17       17     17     17       17   0.077      15/15
lab_d_scan       15     15       22     21     21       21   0.068      10/10
lab_intel        26     26       25     24     24       24   0.091      19/19
office_a         27     27       35     34     34       34   0.049      24/24
office_b         30     30       37     37     37       37   0.058      28/28
office_d         25     25       29     29     29       29   0.051      24/24
office_f         27     27       28     28     28       28   0.035      26/26
office_h         21     21       20     20     20       20   0.066      20/20
total            286    286      311    305    302      305             257/256
===============  =====  =======  =====  =====  =======  ===  =========  =====

Every room is the same set of pixels, so the same box, area and fill; one slanted room of
Freiburg79 fills 0.955 of its minimum-area rectangle but 0.893 of its axis-aligned box, so
here it is that rectangle (box IoU 0.96) and counts for the benchmark, there it does not.
The doors differ because:

* the reference puts a door's centre at its pixels' lower-left corners, half a pixel
  each way (0.035 m) from the pixel centres used here, and at its bounding box's centre rather than
  its centroid (anti-aliased fringe pixels move a centroid by up to 0.09 m);
* three corridor splits in lab_b are bent lines whose centroid lies more than 0.2 m from their
  box's centre (with ``door_centre="box"`` every derived door matches);
* the reference's lines seem to take in the pixels drawn over walls too (where the
  segmentation differs from the map), so a line may reach a room behind a wall: two lines it
  lists with three rooms (lab_intel, office_a) are no doors here, three lab_c doors get a
  third room there, and a lab_b line of two pieces joined across a wall pixel (4.7 m) is here
  a piece along the corridor touching one room only;
* here a line is 8-connected, so diagonal fringe pixels and slivers join it: four doors of
  lab_b, lab_c and lab_d are one or two pixels wider, and the reference's slivers (two of
  0.2 m in Freiburg79, cut off by a noise pixel of the map, one of 0.1 m in lab_d) touch one
  room here or are part of their line.

Derive the truth of a ``*_furnitures`` floor from the plain floor's YAML: furniture standing in
a doorway is not white in the map, so it cuts the door line (from lab_b_scan_furnitures.yaml
only 16 of the 25 reference doors match).

References
----------
.. [1] R. Bormann, F. Jordan, W. Li, J. Hampp, M. Hägele, "Room Segmentation: Survey,
   Implementation, and Analysis", ICRA 2016.
.. [2] D. H. Douglas, T. K. Peucker, "Algorithms for the reduction of the number of points
   required to represent a digitized line or its caricature", Cartographica 10(2), 1973.
.. [3] P. F. Felzenszwalb, D. P. Huttenlocher, "Distance Transforms of Sampled Functions",
   Theory of Computing 8, 2012.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import yaml
from numba import njit
from PIL import Image, UnidentifiedImageError

from core.geometry import (
    BoolArray,
    FloatArray,
    Pose2,
    as_points,
    points_in_any_box,
    points_in_polygon,
)
from core.metrics import Truth, min_area_rectangle, rectangle_polygon
from core.world import World

IntArray = npt.NDArray[np.int64]
Int8Array = npt.NDArray[np.int8]
Int32Array = npt.NDArray[np.int32]

#: Cell values, as in a ROS ``nav_msgs/OccupancyGrid``.
FREE, OCCUPIED, UNKNOWN = 0, 100, -1
MODES = ("trinary", "scale", "raw")
#: Occupancy probability below which a pixel is white (grey level ≥ 250 of 255).
WHITE_THRESH = 0.02
#: Room area and fill of the benchmark rule (issue 6): rooms scored are at least this large
#: [m²] and fill at least this much of their bounding rectangle.
BENCHMARK_MIN_AREA = 4.0
BENCHMARK_MIN_FILL = 0.9

_REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
#: Pixel sides a map may have [m]: finer than 5 mm no robot's room fits a sane image; coarser
#: than 1 m a pixel is wider than a door.
RESOLUTION_RANGE = (0.005, 1.0)
#: Largest image read [pixels] (a 20 km² floor at 0.02 m), and farthest origin [m].
MAX_IMAGE_PIXELS = 50_000_000
MAX_ORIGIN = 1e6


# --------------------------------------------------------------------------------------------
# Loading


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A ROS ``map_server`` occupancy map, bottom row first.

    Parameters
    ----------
    data : (H, W) int8
        Cell values: 0 free, 100 occupied, −1 unknown, 1–99 partly occupied (``scale`` and
        ``raw`` modes). Row 0 is the bottom row of the image.
    occupancy : (H, W) float32
        Occupancy probability ``p`` of every pixel in [0, 1], before thresholding.
    resolution : float, m
        Side of a cell.
    origin : Pose2
        Pose of the lower-left corner of cell (0, 0) in the world frame [m, m, rad].
    occupied_thresh, free_thresh : float
        The YAML thresholds on ``p``.
    negate : bool
    mode : {"trinary", "scale", "raw"}
    image : Path
        The image file.
    ground_truth : Path or None
        The segmentation image named by the YAML's ``ground_truth`` key.
    name : str
        For messages: the YAML file's stem.
    """

    data: Int8Array
    occupancy: npt.NDArray[np.float32]
    resolution: float
    origin: Pose2
    occupied_thresh: float
    free_thresh: float
    negate: bool = False
    mode: str = "trinary"
    image: Path = Path()
    ground_truth: Path | None = None
    name: str = "map"

    def __post_init__(self) -> None:
        data = np.array(self.data, dtype=np.int8)
        occupancy = np.array(self.occupancy, dtype=np.float32)
        if data.ndim != 2 or data.size == 0:
            raise ValueError(f"data must be a non-empty 2-D array, got shape {data.shape}")
        if occupancy.shape != data.shape:
            raise ValueError(f"occupancy has shape {occupancy.shape}, data {data.shape}")
        res = self.resolution
        if isinstance(res, bool) or not isinstance(res, int | float) or not res > 0:
            raise ValueError(f"resolution must be a number > 0, got {res!r}")
        if not math.isfinite(res):
            raise ValueError(f"resolution must be finite, got {res!r}")
        if not isinstance(self.origin, Pose2):
            raise ValueError(f"origin must be a Pose2, got {type(self.origin).__name__}")
        for array in (data, occupancy):
            array.setflags(write=False)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "occupancy", occupancy)
        object.__setattr__(self, "resolution", float(res))

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W): rows and columns of cells."""
        h, w = self.data.shape
        return int(h), int(w)

    @property
    def free(self) -> BoolArray:
        """(H, W) bool: free cells (value 0)."""
        return np.asarray(self.data == FREE)

    @property
    def occupied(self) -> BoolArray:
        """(H, W) bool: occupied cells (value 100)."""
        return np.asarray(self.data == OCCUPIED)

    @property
    def unknown(self) -> BoolArray:
        """(H, W) bool: unknown cells (value −1)."""
        return np.asarray(self.data == UNKNOWN)

    def to_world(self, cells: npt.ArrayLike) -> FloatArray:
        """Map-frame positions in cell units (x = column, y = row) to the world frame.

        Parameters
        ----------
        cells : (N, 2) float
            ``(x, y)`` in cells: cell ``(i, j)`` spans ``[j, j + 1] × [i, i + 1]``, so its
            centre is ``(j + 0.5, i + 0.5)``.

        Returns
        -------
        (N, 2) float, m
        """
        pts = np.asarray(cells, dtype=np.float64).reshape(-1, 2) * self.resolution
        return self.origin.apply(pts).reshape(-1, 2)

    def to_cells(self, points: npt.ArrayLike) -> FloatArray:
        """World-frame points [m] to map-frame cell units (the inverse of :meth:`to_world`)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return self.origin.inverse().apply(pts).reshape(-1, 2) / self.resolution


def _fail(path: Path, message: str) -> ValueError:
    return ValueError(f"{path}: {message}")


def _number(doc: Mapping[str, Any], key: str, path: Path) -> float:
    value = doc[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(path, f"{key} must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise _fail(path, f"{key} must be finite, got {value!r}")
    return out


class _MapYamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading ``5e-2`` and ``1e3`` as numbers, and refusing a key
    given twice in one mapping.

    YAML 1.1 wants a dot in a float, so PyYAML takes an exponent without one for a string;
    ``map_server`` (yaml-cpp) reads it as the number it looks like, and so does this. PyYAML
    keeps the last of two equal keys without a word; which one a reader takes is anyone's
    guess, so such a file is refused, as a JSON plan with a duplicate key is.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, str | int | float | bool) and key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"the key {key!r} is given twice", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_MapYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _read_yaml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise _fail(path, "no such map file")
    try:
        doc = yaml.load(path.read_text(encoding="utf-8"), Loader=_MapYamlLoader)  # a SafeLoader
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise _fail(path, f"not a readable YAML file: {exc}") from None
    if not isinstance(doc, dict):
        raise _fail(path, f"a map file must be a YAML mapping, got {type(doc).__name__}")
    missing = [key for key in _REQUIRED if key not in doc]
    if missing:
        raise _fail(path, f"missing key(s): {', '.join(missing)}")
    return doc


def _image_path(doc: Mapping[str, Any], key: str, path: Path) -> Path:
    value = doc[key]
    if not isinstance(value, str) or not value.strip():
        raise _fail(path, f"{key} must be a file name, got {value!r}")
    image = Path(value)
    return image if image.is_absolute() else path.parent / image


def _read_pixels(image: Path, path: Path, key: str) -> tuple[FloatArray, BoolArray]:
    """Intensity in [0, 1] and opacity of every pixel, bottom row first."""
    if not image.is_file():
        raise _fail(path, f"{key}: no such image {image}")
    try:
        with Image.open(image) as opened:
            width, height = opened.size
    except (OSError, UnidentifiedImageError, ValueError, Image.DecompressionBombError) as exc:
        raise _fail(path, f"{key}: cannot read image {image}: {exc}") from None
    if width * height > MAX_IMAGE_PIXELS:
        raise _fail(
            path,
            f"{key}: {image} is {width}×{height} pixels, more than {MAX_IMAGE_PIXELS:,} "
            "(use a coarser map)",
        )
    try:
        with Image.open(image) as opened:
            opened.load()
            im: Image.Image = opened
            if im.mode in ("P", "PA"):
                im = opened.convert("RGBA")
            elif im.mode == "1":
                im = opened.convert("L")
            pixels = np.asarray(im)
            mode = im.mode
    except (OSError, UnidentifiedImageError, ValueError, Image.DecompressionBombError) as exc:
        raise _fail(path, f"{key}: cannot read image {image}: {exc}") from None
    if pixels.ndim == 2 and mode in ("L", "I;16", "I;16B", "I;16L"):
        top = 255.0 if mode == "L" else 65535.0
        intensity = pixels.astype(np.float64) / top
        opaque = np.ones(pixels.shape, dtype=bool)
    elif pixels.ndim == 3 and pixels.shape[2] in (2, 3, 4) and pixels.dtype == np.uint8:
        colour = pixels[..., :1] if pixels.shape[2] == 2 else pixels[..., :3]
        intensity = colour.astype(np.float64).mean(axis=2) / 255.0
        has_alpha = pixels.shape[2] in (2, 4)
        opaque = pixels[..., -1] == 255 if has_alpha else np.ones(pixels.shape[:2], dtype=bool)
    else:
        raise _fail(path, f"{key}: unsupported image mode {mode} in {image}")
    if intensity.size == 0:
        raise _fail(path, f"{key}: empty image {image}")
    return np.ascontiguousarray(intensity[::-1]), np.ascontiguousarray(opaque[::-1])


def load_occupancy(yaml_path: str | os.PathLike[str]) -> OccupancyMap:
    """Read a ROS ``map_server`` map: its YAML file and the image it names.

    Parameters
    ----------
    yaml_path : str or path-like
        The YAML file. ``image`` and ``ground_truth`` are relative to its folder.

    Returns
    -------
    OccupancyMap
        Cells bottom row first, in the world frame given by ``origin``.

    Raises
    ------
    ValueError
        The message starts with the file's path and names the key at fault: a missing file,
        bad YAML, a missing key, a wrong type, a ``resolution`` outside
        :data:`RESOLUTION_RANGE`, an ``origin`` farther than :data:`MAX_ORIGIN` or turned
        more than a full turn, thresholds outside [0, 1] or with
        ``free_thresh > occupied_thresh``, an unknown ``mode``, an unreadable image or one of
        more than :data:`MAX_IMAGE_PIXELS` pixels, or a ``ground_truth`` image of another
        size.
    """
    path = Path(yaml_path)
    doc = _read_yaml(path)
    resolution = _number(doc, "resolution", path)
    if resolution <= 0:
        raise _fail(path, f"resolution must be > 0, got {resolution!r}")
    lo, hi = RESOLUTION_RANGE
    if not lo <= resolution <= hi:
        raise _fail(path, f"resolution must be in [{lo}, {hi}] m per pixel, got {resolution!r}")
    origin = doc["origin"]
    if (
        not isinstance(origin, list)
        or len(origin) != 3
        or any(isinstance(v, bool) or not isinstance(v, int | float) for v in origin)
        or not all(math.isfinite(float(v)) for v in origin)
    ):
        raise _fail(
            path, f"origin must be a list of three finite numbers [x, y, yaw], got {origin!r}"
        )
    if (
        max(abs(float(origin[0])), abs(float(origin[1]))) > MAX_ORIGIN
        or abs(float(origin[2])) > 2 * math.pi
    ):
        raise _fail(
            path,
            f"origin must lie within {MAX_ORIGIN:g} m of (0, 0) with a yaw within ±2π, "
            f"got {origin!r}",
        )
    occ_t = _number(doc, "occupied_thresh", path)
    free_t = _number(doc, "free_thresh", path)
    for key, value in (("occupied_thresh", occ_t), ("free_thresh", free_t)):
        if not 0.0 <= value <= 1.0:
            raise _fail(path, f"{key} must be in [0, 1], got {value!r}")
    if free_t > occ_t:
        raise _fail(path, f"free_thresh ({free_t}) must not exceed occupied_thresh ({occ_t})")
    negate = doc["negate"]
    if negate not in (0, 1) or (isinstance(negate, float)):
        raise _fail(path, f"negate must be 0 or 1, got {negate!r}")
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise _fail(path, f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    image = _image_path(doc, "image", path)
    intensity, opaque = _read_pixels(image, path, "image")
    p = intensity if negate else 1.0 - intensity
    data = _cell_values(p, intensity, opaque, mode, occ_t, free_t, bool(negate))
    ground_truth = None
    if doc.get("ground_truth") is not None:
        ground_truth = _image_path(doc, "ground_truth", path)
        if not ground_truth.is_file():
            raise _fail(path, f"ground_truth: no such image {ground_truth}")
        try:
            with Image.open(ground_truth) as im:
                gt_size = im.size
        except (OSError, UnidentifiedImageError, Image.DecompressionBombError) as exc:
            raise _fail(path, f"ground_truth: cannot read image {ground_truth}: {exc}") from None
        if gt_size != (data.shape[1], data.shape[0]):
            raise _fail(
                path,
                f"ground_truth: {ground_truth.name} is {gt_size[0]}×{gt_size[1]} pixels but "
                f"{image.name} is {data.shape[1]}×{data.shape[0]}",
            )
    return OccupancyMap(
        data=data,
        occupancy=p.astype(np.float32),
        resolution=resolution,
        origin=Pose2(float(origin[0]), float(origin[1]), float(origin[2])),
        occupied_thresh=occ_t,
        free_thresh=free_t,
        negate=bool(negate),
        mode=str(mode),
        image=image,
        ground_truth=ground_truth,
        name=path.stem,
    )


def _cell_values(
    p: FloatArray,
    intensity: FloatArray,
    opaque: BoolArray,
    mode: str,
    occ_t: float,
    free_t: float,
    negate: bool,
) -> Int8Array:
    """The ``map_server`` cell value of every pixel (see the module notes)."""
    data = np.full(p.shape, UNKNOWN, dtype=np.int8)
    if mode == "raw":
        value = np.round((1.0 - intensity if negate else intensity) * 255.0)
        keep = value <= 100
        data[keep] = value[keep].astype(np.int8)
        return data
    data[p > occ_t] = OCCUPIED
    data[p < free_t] = FREE
    if mode == "scale":
        between = (p >= free_t) & (p <= occ_t)
        span = max(occ_t - free_t, 1e-12)
        data[between] = np.round(1.0 + 98.0 * (p[between] - free_t) / span).astype(np.int8)
        data[~opaque] = UNKNOWN
    return data


# --------------------------------------------------------------------------------------------
# Compiled kernels (raster scans over cell grids)


@njit(cache=True)
def _label_kernel(mask: BoolArray, eight: bool, labels: Int32Array) -> int:  # pragma: no cover
    """Connected components of ``mask``, numbered 1, 2, … in raster order; returns the count."""
    h, w = mask.shape
    stack = np.empty(h * w, dtype=np.int64)
    n = 0
    for i0 in range(h):
        for j0 in range(w):
            if not mask[i0, j0] or labels[i0, j0] != 0:
                continue
            n += 1
            labels[i0, j0] = n
            stack[0] = i0 * w + j0
            top = 1
            while top > 0:
                top -= 1
                i, j = divmod(stack[top], w)
                for di in range(-1, 2):
                    for dj in range(-1, 2):
                        if (di == 0 and dj == 0) or (not eight and di != 0 and dj != 0):
                            continue
                        a, b = i + di, j + dj
                        if 0 <= a < h and 0 <= b < w and mask[a, b] and labels[a, b] == 0:
                            labels[a, b] = n
                            stack[top] = a * w + b
                            top += 1
    return n


def label_components(mask: npt.ArrayLike, *, eight: bool = False) -> tuple[Int32Array, int]:
    """Connected components of a boolean grid.

    Parameters
    ----------
    mask : (H, W) bool
    eight : bool
        8-connectivity (diagonal neighbours join) instead of 4-connectivity.

    Returns
    -------
    labels : (H, W) int32
        0 outside ``mask``, else the component's number, 1, 2, … in raster order (row 0
        first, then column).
    count : int
    """
    grid = np.ascontiguousarray(mask, dtype=np.bool_)
    if grid.ndim != 2:
        raise ValueError(f"mask must be a 2-D array, got shape {grid.shape}")
    labels = np.zeros(grid.shape, dtype=np.int32)
    n = int(_label_kernel(grid, eight, labels)) if grid.size else 0
    return labels, n


@njit(cache=True)
def _trace_kernel(mask: BoolArray) -> tuple[Int32Array, IntArray]:  # pragma: no cover
    """Boundary loops of ``mask`` as corner vertices (x, y) in cells, inside on the left.

    Returns the vertices of all loops one after the other and the start index of each loop
    (plus the total at the end). At a vertex where two inside cells touch diagonally the loop
    turns towards the inside, so inside regions are 4-connected.
    """
    h, w = mask.shape
    out = np.zeros((h + 1, w + 1), dtype=np.uint8)
    n_edges = 0
    for i in range(h + 1):
        for j in range(w + 1):
            if j < w:  # the horizontal edge y = i, x from j to j + 1
                above = i < h and mask[i, j]
                below = i > 0 and mask[i - 1, j]
                if above and not below:
                    out[i, j] |= 1  # east
                    n_edges += 1
                elif below and not above:
                    out[i, j + 1] |= 4  # west
                    n_edges += 1
            if i < h:  # the vertical edge x = j, y from i to i + 1
                left = j > 0 and mask[i, j - 1]
                right = j < w and mask[i, j]
                if left and not right:
                    out[i, j] |= 2  # north
                    n_edges += 1
                elif right and not left:
                    out[i + 1, j] |= 8  # south
                    n_edges += 1
    used = np.zeros_like(out)
    verts = np.empty((n_edges + 1, 2), dtype=np.int32)
    starts = np.empty(n_edges + 1, dtype=np.int64)
    nv = 0
    nl = 0
    dx = (1, 0, -1, 0)
    dy = (0, 1, 0, -1)
    for i0 in range(h + 1):
        for j0 in range(w + 1):
            while out[i0, j0] & ~used[i0, j0]:
                rem = out[i0, j0] & ~used[i0, j0]
                d0 = 0
                while not rem & (1 << d0):
                    d0 += 1
                starts[nl] = nv
                nl += 1
                first = nv
                verts[nv, 0] = j0
                verts[nv, 1] = i0
                nv += 1
                x, y, d = j0, i0, d0
                while True:
                    used[y, x] |= 1 << d
                    x += dx[d]
                    y += dy[d]
                    o = out[y, x]
                    nd = -1
                    for turn in (1, 0, 3):  # left, straight, right
                        c = (d + turn) % 4
                        if o & (1 << c):
                            nd = c
                            break
                    if used[y, x] & (1 << nd):
                        if nd == d:  # the start vertex lies on a straight run: drop it
                            for k in range(first, nv - 1):
                                verts[k, 0] = verts[k + 1, 0]
                                verts[k, 1] = verts[k + 1, 1]
                            nv -= 1
                        break
                    if nd != d:
                        verts[nv, 0] = x
                        verts[nv, 1] = y
                        nv += 1
                    d = nd
    starts[nl] = nv
    return verts[:nv], starts[: nl + 1]


@njit(cache=True)
def _simplify_kernel(
    verts: FloatArray, starts: IntArray, tol: float, keep: BoolArray
) -> None:  # pragma: no cover
    """Douglas–Peucker on each closed loop: mark the vertices to keep (at least 3 a loop)."""
    stack = np.empty((verts.shape[0] + 2, 2), dtype=np.int64)
    for loop in range(starts.shape[0] - 1):
        s, e = starts[loop], starts[loop + 1]
        n = e - s
        if n <= 3:
            for k in range(s, e):
                keep[k] = True
            continue
        # Anchors: the first vertex and the vertex farthest from it.
        ax, ay = verts[s, 0], verts[s, 1]
        far = 1
        best = -1.0
        for k in range(1, n):
            d = (verts[s + k, 0] - ax) ** 2 + (verts[s + k, 1] - ay) ** 2
            if d > best:
                best = d
                far = k
        keep[s] = True
        keep[s + far] = True
        top = 0
        stack[top, 0], stack[top, 1] = 0, far
        top += 1
        stack[top, 0], stack[top, 1] = far, n
        top += 1
        while top > 0:
            top -= 1
            a, b = stack[top, 0], stack[top, 1]
            if b - a < 2:
                continue
            px, py = verts[s + a, 0], verts[s + a, 1]
            qx, qy = verts[s + b % n, 0], verts[s + b % n, 1]
            ex, ey = qx - px, qy - py
            length = math.hypot(ex, ey)
            worst = -1.0
            at = -1
            for k in range(a + 1, b):
                rx, ry = verts[s + k, 0] - px, verts[s + k, 1] - py
                d = abs(rx * ey - ry * ex) / length if length > 0 else math.hypot(rx, ry)
                if d > worst:
                    worst = d
                    at = k
            if worst > tol:
                keep[s + at] = True
                stack[top, 0], stack[top, 1] = a, at
                top += 1
                stack[top, 0], stack[top, 1] = at, b
                top += 1
        count = 0
        for k in range(s, e):
            if keep[k]:
                count += 1
        if count < 3:  # a speck smaller than the tolerance: keep it as it is
            for k in range(s, e):
                keep[k] = True


@njit(cache=True)
def _boxes_kernel(mask: BoolArray) -> Int32Array:  # pragma: no cover
    """Free cells as rectangles (i0, i1, j0, j1), half-open: equal row runs stacked upwards."""
    h, w = mask.shape
    cap = 16
    boxes = np.empty((cap, 4), dtype=np.int32)
    nb = 0
    # Open boxes of the previous row: run start, run end, first row, in column order.
    open_j0 = np.empty(w + 1, dtype=np.int64)
    open_j1 = np.empty(w + 1, dtype=np.int64)
    open_i0 = np.empty(w + 1, dtype=np.int64)
    n_open = 0
    new_j0 = np.empty(w + 1, dtype=np.int64)
    new_j1 = np.empty(w + 1, dtype=np.int64)
    new_i0 = np.empty(w + 1, dtype=np.int64)
    for i in range(h + 1):
        n_new = 0
        j = 0
        while i < h and j < w:
            if not mask[i, j]:
                j += 1
                continue
            j1 = j
            while j1 < w and mask[i, j1]:
                j1 += 1
            new_j0[n_new] = j
            new_j1[n_new] = j1
            new_i0[n_new] = i
            n_new += 1
            j = j1
        # Runs that continue an open box keep its first row; open boxes not continued close.
        a = 0
        for b in range(n_new):
            while a < n_open and open_j0[a] < new_j0[b]:
                if nb == cap:
                    cap *= 2
                    grown = np.empty((cap, 4), dtype=np.int32)
                    grown[:nb] = boxes[:nb]
                    boxes = grown
                boxes[nb, 0], boxes[nb, 1] = open_i0[a], i
                boxes[nb, 2], boxes[nb, 3] = open_j0[a], open_j1[a]
                nb += 1
                a += 1
            if a < n_open and open_j0[a] == new_j0[b] and open_j1[a] == new_j1[b]:
                new_i0[b] = open_i0[a]
                a += 1
        while a < n_open:
            if nb == cap:
                cap *= 2
                grown = np.empty((cap, 4), dtype=np.int32)
                grown[:nb] = boxes[:nb]
                boxes = grown
            boxes[nb, 0], boxes[nb, 1] = open_i0[a], i
            boxes[nb, 2], boxes[nb, 3] = open_j0[a], open_j1[a]
            nb += 1
            a += 1
        for b in range(n_new):
            open_j0[b], open_j1[b], open_i0[b] = new_j0[b], new_j1[b], new_i0[b]
        n_open = n_new
    return boxes[:nb]


@njit(cache=True)
def _edt_1d(f: FloatArray, out: FloatArray, v: IntArray, z: FloatArray) -> None:  # pragma: no cover
    """Squared distance transform of one sampled function (lower envelope of parabolas)."""
    n = f.shape[0]
    k = -1
    for q in range(n):
        if f[q] == np.inf:
            continue
        if k < 0:
            k = 0
            v[0] = q
            z[0] = -np.inf
            z[1] = np.inf
            continue
        s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * (q - v[k]))
        while s <= z[k]:
            k -= 1
            s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * (q - v[k]))
        k += 1
        v[k] = q
        z[k] = s
        z[k + 1] = np.inf
    if k < 0:
        for q in range(n):
            out[q] = np.inf
        return
    k = 0
    for q in range(n):
        while z[k + 1] < q:
            k += 1
        out[q] = (q - v[k]) ** 2 + f[v[k]]


@njit(cache=True)
def _edt_kernel(blocked: BoolArray) -> FloatArray:  # pragma: no cover
    """Euclidean distance [cells] from every cell centre to the nearest blocked cell centre."""
    h, w = blocked.shape
    n = max(h, w)
    f = np.empty(n)
    g = np.empty(n)
    v = np.empty(n, dtype=np.int64)
    z = np.empty(n + 1)
    d2 = np.empty((h, w))
    for j in range(w):
        for i in range(h):
            f[i] = 0.0 if blocked[i, j] else np.inf
        _edt_1d(f[:h], g[:h], v, z)
        for i in range(h):
            d2[i, j] = g[i]
    for i in range(h):
        for j in range(w):
            f[j] = d2[i, j]
        _edt_1d(f[:w], g[:w], v, z)
        for j in range(w):
            d2[i, j] = math.sqrt(g[j])
    return d2


# --------------------------------------------------------------------------------------------
# Boundaries


def boundary_loops(mask: npt.ArrayLike, *, simplify: float = 0.0) -> list[FloatArray]:
    """The boundary of a boolean grid as closed loops, inside on the left.

    Parameters
    ----------
    mask : (H, W) bool
        Row 0 at the bottom; cell ``(i, j)`` spans ``[j, j + 1] × [i, i + 1]``.
    simplify : float, cells
        Douglas–Peucker tolerance; 0 keeps the exact pixel outline (straight runs merged).

    Returns
    -------
    list of (K, 2) float, cells
        One loop per boundary, vertices ``(x, y)`` in order, not repeated at the end: outer
        boundaries counter-clockwise, holes clockwise. Cells touching at a corner only belong
        to different loops (4-connectivity).
    """
    grid = np.ascontiguousarray(mask, dtype=np.bool_)
    if grid.ndim != 2:
        raise ValueError(f"mask must be a 2-D array, got shape {grid.shape}")
    verts, starts = _trace_kernel(grid)
    pts = verts.astype(np.float64)
    if simplify > 0 and len(pts):
        keep = np.zeros(len(pts), dtype=np.bool_)
        _simplify_kernel(pts, starts, float(simplify), keep)
        lengths = np.add.reduceat(keep.astype(np.int64), starts[:-1])
        pts = pts[keep]
        starts = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    return [pts[starts[k] : starts[k + 1]] for k in range(len(starts) - 1)]


# --------------------------------------------------------------------------------------------
# Worlds


#: Side of the buckets :class:`OccupancyWorld` sorts wall segments into [m].
BUCKET_SIZE = 1.0


@dataclass(frozen=True, eq=False)
class OccupancyWorld(World):
    """A :class:`~core.world.World` traced from an occupancy map, with fast collision tests.

    Parameters
    ----------
    free_grid : (H, W) bool
        Free cells, row 0 at the bottom (see :class:`OccupancyMap`).
    grid_origin : Pose2
        Pose of the lower-left corner of cell (0, 0) in the world frame.
    grid_resolution : float, m
        Side of a cell.

    Notes
    -----
    Every other field is a :class:`~core.world.World`'s. :meth:`collides_many` answers as the
    base class does with ``free_boxes`` (the free cells merged into rectangles), but looks the
    centre's cell up in ``free_grid`` and only measures the wall segments in the
    :data:`BUCKET_SIZE` buckets the disc overlaps, so its cost does not grow with the floor.
    """

    free_grid: BoolArray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    grid_origin: Pose2 = field(default_factory=Pose2.identity)
    grid_resolution: float = 1.0
    _buckets: tuple[IntArray, IntArray, FloatArray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        grid = np.array(self.free_grid, dtype=np.bool_)
        if grid.ndim != 2:
            raise ValueError(f"free_grid must be a 2-D array, got shape {grid.shape}")
        if not isinstance(self.grid_origin, Pose2):
            raise ValueError(f"grid_origin must be a Pose2, got {type(self.grid_origin).__name__}")
        res = self.grid_resolution
        if (
            isinstance(res, bool)
            or not isinstance(res, int | float)
            or not (math.isfinite(res) and res > 0)
        ):
            raise ValueError(f"grid_resolution must be a number > 0, got {res!r}")
        grid.setflags(write=False)
        object.__setattr__(self, "free_grid", grid)
        object.__setattr__(self, "_buckets", _bucket_segments(self.segments, BUCKET_SIZE))

    def in_free_cell(self, points: npt.ArrayLike) -> BoolArray:
        """(N,) whether each (N, 2) world point [m] lies in a free cell (outside the grid: no)."""
        pts = as_points(points)
        local = self.grid_origin.inverse().apply(pts).reshape(-1, 2) / self.grid_resolution
        col = np.floor(local[:, 0]).astype(np.int64)
        row = np.floor(local[:, 1]).astype(np.int64)
        h, w = self.free_grid.shape
        inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
        out = np.zeros(len(pts), dtype=np.bool_)
        out[inside] = self.free_grid[row[inside], col[inside]]
        return out

    def collides_many(self, points: npt.ArrayLike, radius: float) -> BoolArray:
        """Whether a disc of ``radius`` [m] at each (N, 2) point [m] hits the world.

        A disc collides when its centre is not in a free cell, when a wall segment is closer
        than ``radius`` to its centre, or when the centre is inside a solid box.

        Raises
        ------
        ValueError
            Bad points or a negative or non-finite radius.
        """
        pts = as_points(points)
        r = _check_radius(radius)
        if self.free_grid.size == 0:
            return super().collides_many(pts, r)
        start, items, frame = self._buckets
        o = self.grid_origin
        hit = np.zeros(len(pts), dtype=np.bool_)
        if len(pts):
            _collides_kernel(
                np.ascontiguousarray(pts),
                r,
                self._p,
                self._e,
                start,
                items,
                frame,
                self.free_grid,
                np.array([o.x, o.y, math.cos(o.theta), math.sin(o.theta), self.grid_resolution]),
                hit,
            )
        if len(self.solid_boxes):
            hit |= points_in_any_box(pts, self.solid_boxes)
        return hit


def _bucket_segments(segments: FloatArray, size: float) -> tuple[IntArray, IntArray, FloatArray]:
    """Segments sorted into square buckets: CSR starts, segment indices, and the bucket frame
    ``[x0, y0, size, nx, ny]``; a segment goes into every bucket its bounding box overlaps."""
    if len(segments) == 0:
        return (
            np.zeros(2, dtype=np.int64),
            np.zeros(0, dtype=np.int64),
            np.array([0, 0, size, 1, 1]),
        )
    lo = segments.min(axis=1)
    hi = segments.max(axis=1)
    x0, y0 = lo.min(axis=0)
    nx = math.floor((hi[:, 0].max() - x0) / size) + 1
    ny = math.floor((hi[:, 1].max() - y0) / size) + 1
    b_lo = np.floor((lo - (x0, y0)) / size).astype(np.int64)
    b_hi = np.minimum(np.floor((hi - (x0, y0)) / size).astype(np.int64), (nx - 1, ny - 1))
    cells: list[IntArray] = []
    owners: list[IntArray] = []
    for m in range(len(segments)):
        bx = np.arange(b_lo[m, 0], b_hi[m, 0] + 1)
        by = np.arange(b_lo[m, 1], b_hi[m, 1] + 1)
        ids = (by[:, None] * nx + bx[None, :]).ravel()
        cells.append(ids)
        owners.append(np.full(len(ids), m, dtype=np.int64))
    cell = np.concatenate(cells)
    owner = np.concatenate(owners)
    order = np.argsort(cell, kind="stable")
    counts = np.bincount(cell, minlength=nx * ny)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return start, owner[order], np.array([x0, y0, size, nx, ny], dtype=np.float64)


@njit(cache=True, nogil=True)
def _collides_kernel(
    points: FloatArray,
    radius: float,
    p: FloatArray,
    e: FloatArray,
    start: IntArray,
    items: IntArray,
    frame: FloatArray,
    free: BoolArray,
    grid: FloatArray,
    out: BoolArray,
) -> None:  # pragma: no cover - compiled
    h, w = free.shape
    ox, oy, c, s, res = grid[0], grid[1], grid[2], grid[3], grid[4]
    x0, y0, size = frame[0], frame[1], frame[2]
    nx, ny = int(frame[3]), int(frame[4])
    for n in range(points.shape[0]):
        x, y = points[n, 0], points[n, 1]
        dx, dy = x - ox, y - oy
        col = math.floor((c * dx + s * dy) / res)
        row = math.floor((c * dy - s * dx) / res)
        if not (0 <= row < h and 0 <= col < w) or not free[row, col]:
            out[n] = True
            continue
        bx0 = max(math.floor((x - radius - x0) / size), 0)
        bx1 = min(math.floor((x + radius - x0) / size), nx - 1)
        by0 = max(math.floor((y - radius - y0) / size), 0)
        by1 = min(math.floor((y + radius - y0) / size), ny - 1)
        hit = False
        for by in range(by0, by1 + 1):
            for bx in range(bx0, bx1 + 1):
                b = by * nx + bx
                for k in range(start[b], start[b + 1]):
                    m = items[k]
                    ex, ey = e[m, 0], e[m, 1]
                    qx, qy = x - p[m, 0], y - p[m, 1]
                    len2 = ex * ex + ey * ey
                    t = (qx * ex + qy * ey) / len2 if len2 > 0 else 0.0
                    t = min(max(t, 0.0), 1.0)
                    if math.hypot(qx - t * ex, qy - t * ey) < radius:
                        hit = True
                        break
                if hit:
                    break
            if hit:
                break
        out[n] = hit


def _check_radius(radius: float) -> float:
    if isinstance(radius, bool) or not isinstance(radius, int | float | np.floating):
        raise ValueError(f"radius must be a number, got {radius!r}")
    r = float(radius)
    if not math.isfinite(r) or r < 0:
        raise ValueError(f"radius must be a finite number >= 0, got {r!r}")
    return r


def free_cells(
    occ: OccupancyMap,
    *,
    free_thresh: float | None = WHITE_THRESH,
    min_free_area: float = 0.5,
) -> BoolArray:
    """The cells a robot may stand on.

    Parameters
    ----------
    occ : OccupancyMap
    free_thresh : float or None
        A free cell must also have an occupancy probability below this (default 0.02, grey
        level ≥ 250): drawn maps paint walls in light greys that ``map_server``'s usual
        ``free_thresh`` of 0.196 calls free (the walls of the ipa Freiburg52 floor are grey
        211). ``None`` takes the map's cells as they are. ROS-saved maps (free 254) are the
        same either way.
    min_free_area : float, m²
        Free regions (4-connected) smaller than this are dropped.

    Returns
    -------
    (H, W) bool, row 0 at the bottom.

    Raises
    ------
    ValueError
        A threshold outside [0, 1] or a negative area.
    """
    if not isinstance(occ, OccupancyMap):
        raise ValueError(f"occ must be an OccupancyMap, got {type(occ).__name__}")
    free = occ.free
    if free_thresh is not None:
        _unit_interval(free_thresh, "free_thresh")
        free = free & (occ.occupancy < free_thresh)
    area = _non_negative(min_free_area, "min_free_area")
    if area > 0 and free.any():
        labels, n = label_components(free)
        counts = np.bincount(labels.ravel(), minlength=n + 1)
        keep = counts * occ.resolution**2 >= area
        keep[0] = False
        free = keep[labels]
    return np.asarray(free)


def world_from_occupancy(
    occ: OccupancyMap,
    *,
    simplify: float = 0.05,
    free_thresh: float | None = WHITE_THRESH,
    min_free_area: float = 0.5,
    corner_angle: float = math.radians(30.0),
    corner_scale: float = 0.3,
    name: str | None = None,
) -> OccupancyWorld:
    """The walls, sonar reflectors and free space of an occupancy map.

    Parameters
    ----------
    occ : OccupancyMap
    simplify : float, m
        Douglas–Peucker tolerance of the wall outline; 0 keeps every pixel step (axis-aligned
        runs merged). The default, one pixel at 0.05 m/pixel, turns staircases into slanted
        walls and scan noise into straight ones.
    free_thresh : float or None
        See :func:`free_cells`.
    min_free_area : float, m²
        Free regions smaller than this are dropped (see :func:`free_cells`).
    corner_angle : float, rad
        A loop vertex is a corner when it turns by at least this much, both at the vertex and
        between the points of the outline ``corner_scale`` before and after it, the same way:
        concave when it turns towards the free side, convex otherwise.
    corner_scale : float, m
        See ``corner_angle``: the steps of a staircase turn back within it and are no
        corners, the two corners of a door jamb in a thin wall are. The bisector and
        half-angle of a concave corner are measured at this scale.
    name : str, optional
        Default: the map's name.

    Returns
    -------
    OccupancyWorld
        Segments, concave corners with bisectors and half-angles, convex edges, the free
        cells merged into ``free_boxes`` (θ = the origin's yaw) and the free-cell grid; world
        frame [m].

    Raises
    ------
    ValueError
        Not an OccupancyMap, a negative tolerance, an angle outside [0, π), or a map with no
        free cells.
    """
    free = free_cells(occ, free_thresh=free_thresh, min_free_area=min_free_area)
    tol = _non_negative(simplify, "simplify")
    min_turn = max(_non_negative(corner_angle, "corner_angle"), 1e-9)
    if min_turn >= math.pi:
        raise ValueError(f"corner_angle must be in [0, π), got {corner_angle!r}")
    scale = _non_negative(corner_scale, "corner_scale")
    if not free.any():
        raise ValueError(f"{occ.name}: the map has no free cells")
    loops = boundary_loops(free, simplify=tol / occ.resolution)
    segments: list[FloatArray] = []
    concave: list[FloatArray] = []
    bisector: list[FloatArray] = []
    half: list[FloatArray] = []
    convex: list[FloatArray] = []
    for loop in loops:
        pts = occ.to_world(loop)
        segments.append(np.stack([pts, np.roll(pts, -1, axis=0)], axis=1))
        local = _turns(pts, 0.0)
        wide = _turns(pts, scale)
        # A corner turns sharply at its vertex and still does seen from ``corner_scale`` away:
        # the steps of a staircase (a slanted or curved wall, scan noise) turn back at once.
        sharp = (np.abs(local[0]) >= min_turn) & (np.abs(wide[0]) >= min_turn)
        sharp &= np.sign(local[0]) == np.sign(wide[0])
        left = sharp & (wide[0] > 0)
        concave.append(pts[left])
        bisector.append(wide[1][left])
        half.append((math.pi - wide[0][left]) / 2)
        convex.append(pts[sharp & (wide[0] < 0)])
    boxes = _boxes_kernel(free)
    return OccupancyWorld(
        segments=np.concatenate(segments).reshape(-1, 2, 2),
        concave=np.concatenate(concave).reshape(-1, 2),
        concave_bisector=np.concatenate(bisector),
        concave_half_angle=np.concatenate(half),
        convex=np.concatenate(convex).reshape(-1, 2),
        free_boxes=_world_boxes(occ, boxes),
        name=occ.name if name is None else name,
        free_grid=free,
        grid_origin=occ.origin,
        grid_resolution=occ.resolution,
    )


def _turns(pts: FloatArray, scale: float) -> tuple[FloatArray, FloatArray]:
    """Turn [rad] at every vertex of a closed loop (> 0: left), between the directions from
    the point ``scale`` [m] before it and to the point ``scale`` after it along the loop, and
    the direction [rad] of the opening's bisector (on the left)."""
    nxt = np.roll(pts, -1, axis=0)
    seg = np.hypot(*(nxt - pts).T)
    perimeter = float(seg.sum())
    if scale <= 0 or 4 * scale > perimeter:
        back, ahead = np.roll(pts, 1, axis=0), nxt
    else:
        s = np.concatenate([[0.0], np.cumsum(seg)])
        ring = np.concatenate([pts, pts[:1]])
        at = s[:-1]

        def point(where: FloatArray) -> FloatArray:
            w = np.mod(where, perimeter)
            return np.stack([np.interp(w, s, ring[:, 0]), np.interp(w, s, ring[:, 1])], axis=1)

        back, ahead = point(at - scale), point(at + scale)
    u_in = pts - back
    u_out = ahead - pts
    u_in /= np.hypot(*u_in.T)[:, None]
    u_out /= np.hypot(*u_out.T)[:, None]
    cross = u_in[:, 0] * u_out[:, 1] - u_in[:, 1] * u_out[:, 0]
    dot = (u_in * u_out).sum(axis=1)
    opening = u_out - u_in
    return np.arctan2(cross, dot), np.arctan2(opening[:, 1], opening[:, 0])


def _world_boxes(occ: OccupancyMap, boxes: Int32Array) -> FloatArray:
    """Cell rectangles (i0, i1, j0, j1) as world boxes [x, y, theta, width, height]."""
    b = boxes.astype(np.float64)
    centres = occ.to_world(np.stack([(b[:, 2] + b[:, 3]) / 2, (b[:, 0] + b[:, 1]) / 2], axis=1))
    out = np.empty((len(b), 5))
    out[:, :2] = centres
    out[:, 2] = occ.origin.theta
    out[:, 3] = (b[:, 3] - b[:, 2]) * occ.resolution
    out[:, 4] = (b[:, 1] - b[:, 0]) * occ.resolution
    return out


def start_pose(
    occ: OccupancyMap,
    radius: float,
    *,
    free_thresh: float | None = WHITE_THRESH,
    min_free_area: float = 0.5,
    within: tuple[FloatArray, ...] | None = None,
) -> Pose2:
    """A collision-free start: the free cell farthest from anything not free.

    Parameters
    ----------
    occ : OccupancyMap
    radius : float, m
        The robot's radius.
    free_thresh, min_free_area
        As for :func:`world_from_occupancy` (use the same values).
    within : tuple of (K, 2) float arrays, m, optional
        Polygons (world frame), such as the rooms a benchmark scores: the start is the best
        cell inside one of them, or, when none has the clearance, the best cell anywhere.

    Returns
    -------
    Pose2
        The centre of the cell of largest clearance in the largest free region (ties: lowest
        row, then column), heading 0 [rad] in the map frame (the origin's yaw in the world).

    Raises
    ------
    ValueError
        A bad radius, or no cell with a clearance of at least ``radius`` plus one cell.
    """
    r = _check_radius(radius)
    free = free_cells(occ, free_thresh=free_thresh, min_free_area=min_free_area)
    labels, n = label_components(free)
    if n == 0:
        raise ValueError(f"{occ.name}: the map has no free cells")
    counts = np.bincount(labels.ravel(), minlength=n + 1)
    counts[0] = 0
    largest = labels == int(np.argmax(counts))
    # Distance from a cell centre to the nearest blocked cell's edge (half a cell closer than
    # its centre); the grid's border counts as blocked.
    blocked = np.pad(~largest, 1, constant_values=True)
    clearance = (_edt_kernel(blocked)[1:-1, 1:-1] - 0.5) * occ.resolution
    clearance[~largest] = -np.inf
    best = int(np.argmax(clearance))  # the first maximum in raster order
    if within:
        # The clear enough cells from the clearest down (ties in raster order), a batch at a
        # time, until one lies in a polygon.
        flat = clearance.ravel()
        cells = np.flatnonzero(flat >= r + occ.resolution)
        cells = cells[np.lexsort((cells, -flat[cells]))]
        rings = [np.asarray(ring, dtype=np.float64) for ring in within]
        for k in range(0, len(cells), 4096):
            batch = cells[k : k + 4096]
            i, j = np.divmod(batch, clearance.shape[1])
            centres = occ.to_world(np.stack([j + 0.5, i + 0.5], axis=1))
            inside = np.zeros(len(batch), dtype=bool)
            for ring in rings:
                inside |= points_in_polygon(centres, ring)
            if inside.any():
                best = int(batch[int(np.argmax(inside))])
                break
    i, j = divmod(best, clearance.shape[1])
    if clearance[i, j] < r + occ.resolution:
        raise ValueError(
            f"{occ.name}: no free cell has a clearance of {r + occ.resolution:.3f} m "
            f"(the best is {clearance[i, j]:.3f} m)"
        )
    xy = occ.to_world([[j + 0.5, i + 0.5]])[0]
    return Pose2(float(xy[0]), float(xy[1]), occ.origin.theta)


def _unit_interval(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise ValueError(f"{name} must be a number, got {value!r}")
    out = float(value)
    if not 0.0 <= out <= 1.0:
        raise ValueError(f"{name} must be in [0, 1], got {out!r}")
    return out


def _non_negative(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise ValueError(f"{name} must be a number, got {value!r}")
    out = float(value)
    if not (math.isfinite(out) and out >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {out!r}")
    return out


# --------------------------------------------------------------------------------------------
# Ground truth


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """Rooms and doors derived from a segmentation image, with what :class:`Truth` leaves out.

    Parameters
    ----------
    truth : Truth
        Rooms (rectangles or pixel outlines) and doors, world frame.
    room_labels : tuple of int
        The segmentation label of each room (``truth.room_ids`` are these as strings).
    room_pixel_areas : (R,) float, m²
        Area of each room's pixels (a room shown as a rectangle may cover a little more).
    room_pixel_fill : (R,) float
        Pixel area over the axis-aligned bounding box's area, as in ``ground-truth/*.json``.
    room_boxes : (R, 4) float, m
        Pixel bounding box ``[x0, y0, x1, y1]`` of each room in the map frame (cells times the
        resolution, before the origin pose).
    door_along : tuple of str
        ``"x"`` or ``"y"``: the axis each door line runs along (its bounding box's longer side).
    labels : (H, W) int32
        Room label of every cell (0: no room), row 0 at the bottom.
    junctions : int
        Door lines touching three or more rooms (not doors).
    """

    truth: Truth
    room_labels: tuple[int, ...]
    room_pixel_areas: FloatArray
    room_pixel_fill: FloatArray
    room_boxes: FloatArray
    door_along: tuple[str, ...]
    labels: Int32Array
    junctions: int


def segment_ground_truth(
    source: OccupancyMap | str | os.PathLike[str],
    *,
    segmentation: str | os.PathLike[str] | None = None,
    min_room_area: float = 1.0,
    rectangle_fill: float = 0.9,
    white_thresh: float = WHITE_THRESH,
    door_centre: Literal["centroid", "box"] = "centroid",
) -> GroundTruth:
    """Rooms and doors of a segmentation image (see the module notes), with statistics.

    Parameters
    ----------
    source : OccupancyMap or str or path-like
        The plain map (or its YAML file): its geometry places the rooms, and its white pixels
        that are not white in the segmentation are the door lines.
    segmentation : str or path-like, optional
        The segmentation image; default the map's ``ground_truth``.
    min_room_area : float, m²
        White regions smaller than this are specks, not rooms.
    rectangle_fill : float
        A room filling at least this fraction of its axis-aligned (else minimum-area)
        bounding rectangle is that rectangle.
    white_thresh : float
        Occupancy probability below which a pixel is white.
    door_centre : {"centroid", "box"}
        A door's centre: its pixels' centroid or its bounding box's centre.

    Returns
    -------
    GroundTruth

    Raises
    ------
    ValueError
        No segmentation image, one of another size or unreadable, or a bad parameter.
    """
    occ = source if isinstance(source, OccupancyMap) else load_occupancy(source)
    if segmentation is None:
        if occ.ground_truth is None:
            raise ValueError(f"{occ.name}: the map has no ground_truth image")
        seg_path = occ.ground_truth
    else:
        seg_path = Path(segmentation)
    _unit_interval(white_thresh, "white_thresh")
    fill_min = _unit_interval(rectangle_fill, "rectangle_fill")
    min_area = _non_negative(min_room_area, "min_room_area")
    if door_centre not in ("centroid", "box"):
        raise ValueError(f"door_centre must be 'centroid' or 'box', got {door_centre!r}")
    intensity, _ = _read_pixels(seg_path, seg_path, "segmentation")
    if intensity.shape != occ.shape:
        raise ValueError(
            f"{seg_path}: the segmentation is {intensity.shape[1]}×{intensity.shape[0]} pixels "
            f"but the map is {occ.shape[1]}×{occ.shape[0]}"
        )
    white = (intensity if occ.negate else 1.0 - intensity) < white_thresh
    # Label from the image's top row, as the reference files number their rooms.
    top_down, n = label_components(white[::-1])
    labels = np.ascontiguousarray(top_down[::-1])
    cell_area = occ.resolution**2
    counts = np.bincount(labels.ravel(), minlength=n + 1)
    kept = counts * cell_area >= min_area
    kept[0] = False
    labels[~kept[labels]] = 0
    room_ids = np.flatnonzero(kept)
    boxes = _label_boxes(labels, n)

    polygons: list[FloatArray] = []
    areas: list[float] = []
    fills: list[float] = []
    for k in room_ids:
        i0, i1, j0, j1 = (int(v) for v in boxes[k])
        area = float(counts[k])
        box_fill = area / ((i1 - i0) * (j1 - j0))
        areas.append(area * cell_area)
        fills.append(box_fill)
        if box_fill >= fill_min:
            ring = np.array([[j0, i0], [j1, i0], [j1, i1], [j0, i1]], dtype=np.float64)
        else:
            ring = _room_outline(labels[i0:i1, j0:j1] == k) + (j0, i0)
            x, y, w, h, theta = min_area_rectangle(ring)
            if area / (w * h) >= fill_min:
                ring = rectangle_polygon(x, y, w, h, theta)
        polygons.append(occ.to_world(ring))

    doors = _door_lines(occ, white, labels, occ.occupancy < white_thresh, door_centre)
    centres, widths, pairs, along, junctions = doors
    truth = Truth(
        room_ids=tuple(str(k) for k in room_ids),
        room_polygons=tuple(polygons),
        door_ids=tuple(f"d{k}" for k in range(len(pairs))),
        door_points=centres,
        door_rooms=tuple((str(a), str(b)) for a, b in pairs),
        door_widths=widths,
    )
    box_m = boxes[room_ids][:, [2, 0, 3, 1]].astype(np.float64) * occ.resolution
    return GroundTruth(
        truth=truth,
        room_labels=tuple(int(k) for k in room_ids),
        room_pixel_areas=np.array(areas, dtype=np.float64),
        room_pixel_fill=np.array(fills, dtype=np.float64),
        room_boxes=box_m.reshape(-1, 4),
        door_along=along,
        labels=labels,
        junctions=junctions,
    )


def truth_from_segmentation(
    source: OccupancyMap | str | os.PathLike[str],
    *,
    segmentation: str | os.PathLike[str] | None = None,
    min_room_area: float = 1.0,
    rectangle_fill: float = 0.9,
    white_thresh: float = WHITE_THRESH,
    door_centre: Literal["centroid", "box"] = "centroid",
) -> Truth:
    """The rooms and doors to score a map of this floor against.

    The :attr:`GroundTruth.truth` of :func:`segment_ground_truth`, which documents the
    parameters.

    Returns
    -------
    Truth
        Room ids are the segmentation labels (raster order from the image's top row, as in
        ``ground-truth/*.json``), door ids ``d0``, ``d1``, …; world frame [m].
    """
    return segment_ground_truth(
        source,
        segmentation=segmentation,
        min_room_area=min_room_area,
        rectangle_fill=rectangle_fill,
        white_thresh=white_thresh,
        door_centre=door_centre,
    ).truth


def benchmark_truth(
    truth: Truth,
    *,
    min_area: float = BENCHMARK_MIN_AREA,
    min_fill: float = BENCHMARK_MIN_FILL,
) -> Truth:
    """The truth a benchmark scores: rooms of at least ``min_area`` and ``min_fill``.

    Parameters
    ----------
    truth : Truth
    min_area : float, m²
        Smallest room kept (:meth:`Truth.room_areas`).
    min_fill : float
        Smallest fill of its minimum-area rectangle kept (:meth:`Truth.room_fill`); a room
        :func:`truth_from_segmentation` made a rectangle has fill 1.

    Returns
    -------
    Truth
        :meth:`Truth.subset` of those rooms: the others, and the doors touching them, are
        ignored (a map room or passage matching them counts neither way).
    """
    if not isinstance(truth, Truth):
        raise ValueError(f"truth must be a Truth, got {type(truth).__name__}")
    area = _non_negative(min_area, "min_area")
    fill = _unit_interval(min_fill, "min_fill")
    return truth.subset((truth.room_areas() >= area) & (truth.room_fill() >= fill - 1e-9))


def _label_boxes(labels: Int32Array, n: int) -> IntArray:
    """(n + 1, 4) half-open cell box ``[i0, i1, j0, j1]`` of every label (empty: zeros)."""
    h, w = labels.shape
    flat = labels.ravel()
    rows = np.repeat(np.arange(h), w)
    cols = np.tile(np.arange(w), h)
    out = np.zeros((n + 1, 4), dtype=np.int64)
    out[:, 0] = h
    out[:, 2] = w
    np.minimum.at(out[:, 0], flat, rows)
    np.maximum.at(out[:, 1], flat, rows + 1)
    np.minimum.at(out[:, 2], flat, cols)
    np.maximum.at(out[:, 3], flat, cols + 1)
    return out


def _room_outline(mask: BoolArray) -> FloatArray:
    """One ring [cells] for a 4-connected region: its outline, holes bridged in."""
    loops = boundary_loops(mask)
    areas = [_shoelace(loop) for loop in loops]
    outer = loops[int(np.argmax(areas))]
    holes = [loop for loop, a in zip(loops, areas, strict=True) if a < 0]
    return _bridge_holes(outer, holes)


def _shoelace(ring: FloatArray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _bridge_holes(outer: FloatArray, holes: list[FloatArray]) -> FloatArray:
    """Join clockwise holes to a counter-clockwise rectilinear ring by zero-width bridges.

    Holes are taken by their leftmost vertex, left to right; from it a ray to the left meets
    the ring (outline and holes joined so far) first at a vertical edge, where the hole is
    spliced in, there and back. The ring's winding number stays 1 on the region and 0 in
    every hole, so shoelace areas, centroids and clipping by convex polygons are exact.
    """
    ring = outer
    order = sorted(range(len(holes)), key=lambda k: (holes[k][:, 0].min(), holes[k][:, 1].min()))
    for k in order:
        hole = holes[k]
        xs = hole[:, 0]
        candidates = np.flatnonzero(xs == xs.min())
        at = int(candidates[np.argmin(hole[candidates, 1])])
        vx, vy = hole[at]
        a = ring
        b = np.roll(ring, -1, axis=0)
        vertical = (a[:, 0] == b[:, 0]) & (a[:, 0] <= vx)
        lo = np.minimum(a[:, 1], b[:, 1])
        hi = np.maximum(a[:, 1], b[:, 1])
        crossing = vertical & (lo <= vy) & (vy <= hi)
        if not crossing.any():  # cannot happen for a hole inside the ring; keep the hole out
            continue
        xs_hit = np.where(crossing, a[:, 0], -np.inf)
        edge = int(np.argmax(xs_hit))
        p = np.array([[a[edge, 0], vy]])
        spliced = np.roll(hole, -at, axis=0)
        ring = np.concatenate(
            [ring[: edge + 1], p, spliced, spliced[:1], p, ring[edge + 1 :]], axis=0
        )
    return ring


def _door_lines(
    occ: OccupancyMap,
    white_seg: BoolArray,
    labels: Int32Array,
    white_map: BoolArray,
    centre: str,
) -> tuple[FloatArray, FloatArray, list[tuple[int, int]], tuple[str, ...], int]:
    """Door-line components touching exactly two rooms: centres [m], widths [m], room pairs,
    along-axes, and the number of lines touching three or more rooms."""
    line = white_map & ~white_seg
    top_down, n = label_components(line[::-1], eight=True)
    comp = np.ascontiguousarray(top_down[::-1])
    touching: set[tuple[int, int]] = set()
    padded = np.pad(labels, 1)
    rows, cols = np.nonzero(comp)
    owners = comp[rows, cols]
    for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        neighbour = padded[rows + 1 + di, cols + 1 + dj]
        ok = neighbour > 0
        touching.update(zip(owners[ok].tolist(), neighbour[ok].tolist(), strict=True))
    rooms_of: dict[int, set[int]] = {}
    for line_id, room in touching:
        rooms_of.setdefault(line_id, set()).add(room)
    boxes = _label_boxes(comp, n)
    count = np.bincount(owners, minlength=n + 1).astype(np.float64)
    sum_x = np.bincount(owners, weights=cols + 0.5, minlength=n + 1)
    sum_y = np.bincount(owners, weights=rows + 0.5, minlength=n + 1)
    centres: list[FloatArray] = []
    widths: list[float] = []
    pairs: list[tuple[int, int]] = []
    along: list[str] = []
    junctions = 0
    for line_id in range(1, n + 1):
        rooms = sorted(rooms_of.get(line_id, ()))
        if len(rooms) >= 3:
            junctions += 1
        if len(rooms) != 2:
            continue
        i0, i1, j0, j1 = boxes[line_id]
        if centre == "box":
            c = np.array([(j0 + j1) / 2, (i0 + i1) / 2], dtype=np.float64)
        else:
            c = np.array([sum_x[line_id], sum_y[line_id]]) / count[line_id]
        centres.append(c)
        span_x, span_y = j1 - j0, i1 - i0
        widths.append(max(span_x, span_y) * occ.resolution)
        along.append("x" if span_x >= span_y else "y")
        pairs.append((rooms[0], rooms[1]))
    points = occ.to_world(np.array(centres).reshape(-1, 2))
    return points, np.array(widths, dtype=np.float64), pairs, tuple(along), junctions


# --------------------------------------------------------------------------------------------
# Agreement with a reference derivation


def _read_reference(reference: str | os.PathLike[str] | Mapping[str, Any]) -> Mapping[str, Any]:
    if isinstance(reference, Mapping):
        doc: Any = reference
        where = "reference"
    else:
        where = str(reference)
        try:
            doc = json.loads(Path(reference).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{where}: not a readable JSON file: {exc}") from None
    if not isinstance(doc, Mapping) or not isinstance(doc.get("rooms"), list):
        raise ValueError(f"{where}: needs a list of rooms")
    if not isinstance(doc.get("doors", []), list):
        raise ValueError(f"{where}: doors must be a list")
    for k, room in enumerate(doc["rooms"]):
        if not isinstance(room, Mapping) or any(
            isinstance(room.get(key), bool) or not isinstance(room.get(key), int | float)
            for key in ("x", "y", "w", "h")
        ):
            raise ValueError(f"{where}: rooms[{k}] needs numbers x, y, w, h")
    for k, door in enumerate(doc.get("doors", [])):
        if not isinstance(door, Mapping) or any(
            isinstance(door.get(key), bool) or not isinstance(door.get(key), int | float)
            for key in ("cx", "cy", "width_m")
        ):
            raise ValueError(f"{where}: doors[{k}] needs numbers cx, cy, width_m")
    return dict(doc)


def _box_iou(a: FloatArray, b: FloatArray) -> FloatArray:
    """(A, B) IoU of boxes ``[x0, y0, x1, y1]``."""
    lo = np.maximum(a[:, None, :2], b[None, :, :2])
    hi = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.prod(np.clip(hi - lo, 0.0, None), axis=2)
    area_a = np.prod(a[:, 2:] - a[:, :2], axis=1)
    area_b = np.prod(b[:, 2:] - b[:, :2], axis=1)
    union = area_a[:, None] + area_b[None, :] - inter
    return np.asarray(np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0))


def _greedy(score: FloatArray, ok: BoolArray, *, largest: bool) -> list[tuple[int, int]]:
    """One-to-one pairs by best score first (largest or smallest), admissible pairs only."""
    rows, cols = np.nonzero(ok)
    values = score[rows, cols]
    order = np.argsort(-values if largest else values, kind="stable")
    used_r: set[int] = set()
    used_c: set[int] = set()
    pairs = []
    for k in order:
        r, c = int(rows[k]), int(cols[k])
        if r not in used_r and c not in used_c:
            used_r.add(r)
            used_c.add(c)
            pairs.append((r, c))
    return sorted(pairs)


def compare_with_reference(
    truth: Truth,
    reference_json: str | os.PathLike[str] | Mapping[str, Any],
    *,
    origin: Pose2 | None = None,
    room_iou: float = 0.8,
    door_distance: float = 0.2,
) -> dict[str, Any]:
    """How far a derived truth agrees with a reference derivation (``ground-truth/*.json``).

    Parameters
    ----------
    truth : Truth
        World frame [m].
    reference_json : str or path-like or mapping
        Rooms as bounding boxes ``x, y`` (lower-left), ``w, h`` [m]; doors as centres ``cx,
        cy`` and ``width_m`` [m]; image frame (origin at the lower-left corner, y up).
    origin : Pose2, optional
        The map's origin (pose of the image frame in the world); default the identity.
    room_iou : float
        Rooms match one to one, best bounding-box IoU first, when it is at least this.
    door_distance : float, m
        Doors match one to one, nearest first, when their centres are at most this apart.

    Returns
    -------
    dict
        ``rooms``, ``reference_rooms``, ``rooms_matched``, ``room_iou_min``; ``doors``,
        ``reference_doors``, ``doors_matched``, ``door_offset_max`` [m],
        ``door_width_error_max`` [m], ``door_rooms_agree`` (matched doors joining the matched
        rooms); ``benchmark_rooms`` and ``reference_benchmark_rooms`` (rooms of at least 4 m²
        and fill 0.9, by :func:`benchmark_truth` and by the reference's ``area_m2`` and
        ``fill``), ``benchmark_rooms_matched``; and the ids left unmatched on either side.
        Plain JSON (no NaN).

    Raises
    ------
    ValueError
        A file that cannot be read or rooms and doors without the numbers needed.
    """
    if not isinstance(truth, Truth):
        raise ValueError(f"truth must be a Truth, got {type(truth).__name__}")
    ref = _read_reference(reference_json)
    to_image = (Pose2.identity() if origin is None else origin).inverse()
    mine = np.array(
        [
            np.r_[q.min(axis=0), q.max(axis=0)]
            for q in (to_image.apply(p) for p in truth.room_polygons)
        ]
    ).reshape(-1, 4)
    theirs = np.array(
        [[r["x"], r["y"], r["x"] + r["w"], r["y"] + r["h"]] for r in ref["rooms"]], dtype=float
    ).reshape(-1, 4)
    iou = _box_iou(mine, theirs)
    room_pairs = _greedy(iou, iou >= room_iou, largest=True)
    ref_ids = [str(r.get("id", k)) for k, r in enumerate(ref["rooms"])]
    room_map = {truth.room_ids[a]: ref_ids[b] for a, b in room_pairs}

    doors = ref.get("doors", [])
    points = to_image.apply(truth.door_points).reshape(-1, 2) if truth.n_doors else np.zeros((0, 2))
    centres = np.array([[d["cx"], d["cy"]] for d in doors], dtype=float).reshape(-1, 2)
    dist = np.hypot(*(points[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    door_pairs = _greedy(dist, dist <= door_distance, largest=False)
    agree = 0
    for a, b in door_pairs:
        want = {str(r) for r in doors[b].get("rooms", [])}
        got = {room_map.get(r) for r in truth.door_rooms[a]}
        agree += int(got == want)

    bench = benchmark_truth(truth)
    ref_bench = [
        k
        for k, r in enumerate(ref["rooms"])
        if r.get("area_m2", r["w"] * r["h"]) >= BENCHMARK_MIN_AREA
        and r.get("fill", 1.0) >= BENCHMARK_MIN_FILL
    ]
    bench_idx = {truth.room_ids.index(r) for r in bench.room_ids}
    bench_matched = sum(1 for a, b in room_pairs if a in bench_idx and b in set(ref_bench))

    def worst(values: list[float]) -> float | None:
        return float(max(values)) if values else None

    matched_rooms = {a for a, _ in room_pairs}
    matched_ref = {b for _, b in room_pairs}
    matched_doors = {a for a, _ in door_pairs}
    matched_ref_doors = {b for _, b in door_pairs}
    return {
        "rooms": truth.n_rooms,
        "reference_rooms": len(theirs),
        "rooms_matched": len(room_pairs),
        "room_iou_min": None if not room_pairs else float(min(iou[a, b] for a, b in room_pairs)),
        "doors": truth.n_doors,
        "reference_doors": len(doors),
        "doors_matched": len(door_pairs),
        "door_offset_max": worst([float(dist[a, b]) for a, b in door_pairs]),
        "door_width_error_max": worst(
            [abs(float(truth.door_widths[a]) - float(doors[b]["width_m"])) for a, b in door_pairs]
        ),
        "door_rooms_agree": agree,
        "benchmark_rooms": bench.n_rooms,
        "reference_benchmark_rooms": len(ref_bench),
        "benchmark_rooms_matched": bench_matched,
        "unmatched_rooms": [r for k, r in enumerate(truth.room_ids) if k not in matched_rooms],
        "unmatched_reference_rooms": [r for k, r in enumerate(ref_ids) if k not in matched_ref],
        "unmatched_doors": [d for k, d in enumerate(truth.door_ids) if k not in matched_doors],
        "unmatched_reference_doors": [k for k in range(len(doors)) if k not in matched_ref_doors],
    }
