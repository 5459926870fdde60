"""Batch evaluation: explore many worlds with many seeds, score every map, write a report.

:func:`evaluate` runs every (world, seed) pair — an exploration scored against the world's
truth — in a local process pool, or on a Dask distributed cluster [1]_, and writes into one
folder:

* ``report.md``: a summary table, then for every world a table of its runs (one row a seed,
  then the means) and two figures;
* ``metrics.csv`` and ``metrics.json``: one row per run (:data:`ROW_FIELDS`), the JSON also
  with the per-world means and each run's pose error binned by distance;
* ``figures/<world>_map.svg``: the first seed's map over the truth (true rooms and walls in
  grey, map rectangles in colour, dashed where they match no true room, passages as dots) in
  the world frame, and
  ``figures/<world>_pose.svg``: the position error of odometry and of the corrected pose
  against the distance travelled, every seed.

Worlds
------
A world is the name of a built-in plan, a floor-plan JSON file (SPEC §2) or a ROS
``map_server`` YAML file (SPEC §3). A plan's truth is its rooms and doors. An occupancy map
explores from :func:`core.occupancy.start_pose`; when its YAML names a ``ground_truth``
segmentation, the truth is :func:`core.occupancy.truth_from_segmentation` and runs are scored
against :func:`core.occupancy.benchmark_truth` (rooms of at least 4 m² filling at least 0.9 of
their rectangle; the rest is ignored, counting neither way) and, in the ``all_*`` columns,
against every room. A ``<floor>_furnitures.yaml`` beside a ``<floor>.yaml`` with the same
``ground_truth`` takes its truth from the plain floor (furniture in a doorway would cut the
door's line). Without a segmentation only the pose is scored.

A world that cannot be loaded, or a run that fails, gives a row with ``status`` ``"error"``
and the reason in ``error``; the batch goes on.

Rows
----
``world`` (as given), ``name``, ``seed``, ``status`` (``"ok"``, ``"error"``), ``error``;
``finished`` (explored to completion, not stopped by the step budget), ``reason``, ``events``,
``distance_m``, ``floor_area_m2`` (the plan's rooms, or the map's free cells); ``truth``
(``"plan"``, ``"benchmark"``, ``"none"``), ``map_rooms``, ``map_passages``,
``passages_unreached`` and ``passages_failed`` (passages the explorer gave up: the robot never
got near the door, lost or with no way back to its space; or it got to the door and could not
get through); against the
scored truth: ``truth_rooms``, ``truth_doors``, ``rooms_matched`` (IoU ≥ 0.5, one to one),
``rooms_entered`` (true rooms the robot's true track came into), ``entered_matched`` (of
those, the ones matched), ``map_rooms_scored`` (map rooms less those matching only ignored
rooms and the pieces of ignored rooms: the precision's denominator), ``map_room_pieces`` (map
rooms lying mostly in ignored rooms, such as a ring corridor's legs), ``doors_matched`` (within
0.5 m), ``passages_scored``, ``room_recall``, ``room_precision``, ``strict_room_precision``
(the pieces counted as false positives), ``coverage`` (entered / true rooms), ``entered_recall``
(matched / entered), ``door_recall``, ``door_precision``, ``edge_recall``, ``edge_precision``,
``mean_centre_error_m``, ``mean_size_error_m``, ``mean_traced_centre_error_m`` (every map
room against the true room the robot was in while mapping it); against every true room:
``all_truth_rooms``, ``all_truth_doors``, ``all_room_recall``, ``all_room_precision``,
``all_door_recall``, ``all_door_precision``; the pose: ``final_pose_error_odom_m``,
``final_pose_error_corrected_m``, ``mean_pose_error_odom_m``, ``mean_pose_error_corrected_m``;
and ``cpu_s``, the exploration's CPU time in its worker process. See
:func:`core.metrics.score_map` for the rules. ``None`` (empty in the CSV) where a field does
not apply.

Determinism
-----------
Run k of a world uses seed ``first_seed`` + k (k = 0 … seeds − 1) and nothing else random, so
every field but the timings (:data:`TIMING_FIELDS`) is the same bit for bit whatever runs it:
one process, a pool of any size, or a cluster. Rows are in world order, then seed order.

Settings
--------
Every run explores with the default :class:`~core.explorer.ExploreOptions` but for the
``settings`` given (:data:`SETTINGS`): an ablation, such as perfect wheels
(``{"odometry_noise": 0.0}``) or no pose correction, runs the same worlds and seeds with one
thing changed, and ``roomgraph compare`` tells its effect from chance. The report and
``metrics.json`` (``settings``, ``first_seed``) say what was changed.

Dask
----
``cluster="tcp://host:8786"`` submits the runs to that scheduler; its workers must have
roomgraph installed (the same version) and see the world files at the same paths (paths are
made absolute first). ``cluster="local"`` starts a :class:`distributed.LocalCluster` of
``workers`` single-threaded worker processes for the batch and stops it afterwards.

References
----------
.. [1] Dask Development Team, "Dask: Library for dynamic task scheduling", 2016,
   https://dask.org (``distributed``: ``Client.submit``, ``as_completed``).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import functools
import importlib
import io
import json
import math
import multiprocessing
import os
import re
import statistics
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

import numpy as np

from core.explorer import ExploreOptions
from core.exports import write_atomic
from core.floorplan import builtin_names
from core.geometry import FloatArray, Pose2
from core.metrics import MapScore, Truth, rectangle_polygon, score_map
from core.scenario import Scenario, load_scenario
from core.validate import whole_number

#: The ``format`` of ``metrics.json``.
EVAL_FORMAT = "roomgraph.eval/1"
#: Columns of ``metrics.csv`` (and keys of each run in ``metrics.json``), in order.
ROW_FIELDS = (
    "world",
    "name",
    "seed",
    "status",
    "error",
    "finished",
    "reason",
    "events",
    "distance_m",
    "floor_area_m2",
    "truth",
    "map_rooms",
    "map_passages",
    "passages_unreached",
    "passages_failed",
    "truth_rooms",
    "truth_doors",
    "rooms_matched",
    "rooms_entered",
    "entered_matched",
    "map_rooms_scored",
    "map_room_pieces",
    "doors_matched",
    "passages_scored",
    "room_recall",
    "room_precision",
    "strict_room_precision",
    "coverage",
    "entered_recall",
    "door_recall",
    "door_precision",
    "edge_recall",
    "edge_precision",
    "mean_centre_error_m",
    "mean_size_error_m",
    "mean_traced_centre_error_m",
    "all_truth_rooms",
    "all_truth_doors",
    "all_room_recall",
    "all_room_precision",
    "all_door_recall",
    "all_door_precision",
    "final_pose_error_odom_m",
    "final_pose_error_corrected_m",
    "mean_pose_error_odom_m",
    "mean_pose_error_corrected_m",
    "cpu_s",
)
#: Fields that measure time: the only ones that differ between two runs of one seed.
TIMING_FIELDS = ("cpu_s",)
#: Numeric fields averaged over a world's runs.
MEAN_FIELDS = tuple(
    f
    for f in ROW_FIELDS
    if f not in ("world", "name", "seed", "status", "error", "reason", "truth", "finished")
)
#: Largest number of samples kept of a run's pose-error curve.
CURVE_SAMPLES = 400
#: Bin length of the pose error against distance in ``metrics.json`` [m].
BIN_M = 5.0
MAX_SEEDS = 1000

#: The exploration settings an evaluation may change for every run: the fields of
#: :class:`~core.explorer.ExploreOptions` but the seed (the run's) and the step budget (its own
#: argument). An ablation, e.g. ``{"odometry_noise": 0.0}`` for perfect wheels.
SETTINGS = tuple(f for f in ExploreOptions.__dataclass_fields__ if f not in ("seed", "max_events"))

#: Largest first seed of a batch.
MAX_FIRST_SEED = 1_000_000_000
#: How long to wait for a Dask scheduler to answer [s].
CONNECT_TIMEOUT = 10.0

ProgressFn = Callable[[int, int, "RunResult"], None]


# --------------------------------------------------------------------------------------------
# One run


@functools.lru_cache(maxsize=4)
def _load_cached(world: str, stamp: int, radius: float) -> Scenario:
    """Load a world once per process (a worker runs several seeds of it in a row)."""
    del stamp  # part of the cache key only: a changed file is loaded again
    scenario = load_scenario(world, radius)
    if scenario.plan is not None:  # a plan is reported by the name it was asked by
        name = world if world in builtin_names() else Path(world).stem
        scenario = dataclasses.replace(scenario, name=name)
    return scenario


def _load(world: str, radius: float) -> Scenario:
    stamp = 0
    if world not in builtin_names():
        try:
            stamp = Path(world).stat().st_mtime_ns
        except OSError:
            stamp = -1
    return _load_cached(world, stamp, radius)


def _downsample(n: int, keep: int = CURVE_SAMPLES) -> list[int]:
    if n <= keep:
        return list(range(n))
    picks = np.unique(np.round(np.linspace(0, n - 1, keep)).astype(np.int64))
    return [int(k) for k in picks]


def _num(value: float | None, digits: int = 9) -> float | None:
    if value is None or not math.isfinite(value):
        return None
    return round(float(value), digits)


def _scene(loaded: Scenario) -> dict[str, Any]:
    """What the map figure draws of the world: walls, true rooms (scored, ignored), doors."""

    def rings(polys: Sequence[FloatArray]) -> list[list[list[float]]]:
        return [np.round(p, 3).tolist() for p in polys]

    truth = loaded.truth
    return {
        "walls": np.round(loaded.world.segments, 3).tolist(),
        "rooms": rings(truth.room_polygons) if truth is not None else [],
        "ignored_rooms": rings(truth.ignored_polygons) if truth is not None else [],
        "doors": np.round(truth.door_points, 3).tolist() if truth is not None else [],
        "start": loaded.start.to_dict(),
    }


def _error_row(world: str, seed: int, message: str) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(ROW_FIELDS)
    row.update(world=world, name=Path(world).stem or world, seed=seed, status="error")
    row["error"] = message
    return row


def _score_fields(score: MapScore | None, prefix: str) -> dict[str, Any]:
    keys = ("room_recall", "room_precision", "door_recall", "door_precision")
    if score is None:
        return {f"{prefix}{k}": None for k in keys}
    return {f"{prefix}{k}": _num(getattr(score, k)) for k in keys}


def _room_status(scored: MapScore) -> dict[int, str]:
    """What each map room counted as: ``matched``, ``ignored`` (it matches a room the truth
    leaves out), ``piece`` (it lies mostly in such rooms) or ``false``."""
    status = {m.map_id: "matched" for m in scored.matched}
    status.update({i: "ignored" for i in scored.ignored_map_rooms})
    status.update({i: "piece" for i in scored.piece_map_rooms})
    status.update({i: "false" for i in scored.unmatched_map_rooms})
    return status


def check_settings(settings: Mapping[str, Any] | None) -> dict[str, Any]:
    """``settings`` as a plain dict, once every name is one of :data:`SETTINGS` and every value
    one :class:`~core.explorer.ExploreOptions` takes.

    Raises
    ------
    ValueError
        Not a mapping, an unknown name (the known ones listed), or a value out of its range
        (the options' own message).
    """
    if settings is None:
        return {}
    if not isinstance(settings, Mapping):
        raise ValueError(f"exploration settings must be a mapping, got {settings!r}")
    unknown = sorted(str(k) for k in settings if k not in SETTINGS)
    if unknown:
        raise ValueError(
            f"unknown exploration setting {', '.join(unknown)} (known: {', '.join(SETTINGS)})"
        )
    out = dict(settings)
    ExploreOptions(**out)  # the same bounds and messages as a run's
    return out


def changed_settings(settings: Mapping[str, Any] | None) -> dict[str, Any]:
    """The checked ``settings`` that differ from the defaults, in :data:`SETTINGS` order."""
    given = check_settings(settings)
    default = ExploreOptions()
    return {k: given[k] for k in SETTINGS if k in given and given[k] != getattr(default, k)}


def run_one(
    world: str,
    seed: int,
    max_events: int | None = None,
    scene: bool = False,
    settings: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Explore one world with one seed and score the map: one row of the report.

    This is the function the pool or the cluster runs; it never raises.

    Parameters
    ----------
    world : str
        A built-in plan's name, a floor-plan JSON file or a ``map_server`` YAML file.
    seed : int
        The exploration's seed (:class:`~core.explorer.ExploreOptions`).
    max_events : int, optional
        Step budget of the run; default that of :class:`~core.explorer.ExploreOptions`.
    scene : bool
        Also return the world's walls and truth for the map figure.
    settings : mapping, optional
        Exploration settings other than the defaults (:data:`SETTINGS`, checked by
        :func:`check_settings`); a bad one gives an error row.

    Returns
    -------
    dict
        Plain JSON: ``row`` (:data:`ROW_FIELDS`), ``curve`` (distance, odometry and corrected
        position errors, at most :data:`CURVE_SAMPLES` samples), ``bins`` (errors binned by
        :data:`BIN_M` of distance), ``map`` (rooms, each with its ``score``: ``"matched"``,
        ``"ignored"``, ``"piece"``, ``"false"`` or, without truth, ``None``; passages and
        ``map_to_world``) and ``scene``; all but ``row`` are ``None`` for a failed run.
    """
    out: dict[str, Any] = {"curve": None, "bins": None, "map": None, "scene": None}
    try:
        given: dict[str, Any] = check_settings(settings)
        if max_events is not None:
            given["max_events"] = max_events
        options = ExploreOptions(seed=seed, **given)
        loaded = _load(world, options.robot_radius)
        explorer = loaded.explorer(options)
        start = time.process_time()
        events = explorer.run()
        cpu = time.process_time() - start
        result = explorer.map_dict()
        empty = Truth(room_ids=(), room_polygons=())
        scored = score_map(result, loaded.truth if loaded.truth is not None else empty)
        full = None
        if loaded.truth_all is not None:
            full = (
                scored if loaded.truth_all is loaded.truth else score_map(result, loaded.truth_all)
            )
    except Exception as exc:  # a bad world or a failed run is a row, not the end of the batch
        # A world refused (ValueError) says why in its own words; anything else is a fault of
        # the run, named by its kind.
        reason = str(exc) if isinstance(exc, ValueError) else f"{type(exc).__name__}: {exc}"
        out["row"] = _error_row(world, seed, reason)
        return out
    has_truth = loaded.truth is not None
    known_track = has_truth and scored.coverage is not None  # the true track says where it went
    row: dict[str, Any] = {
        "world": world,
        "name": loaded.name,
        "seed": seed,
        "status": "ok",
        "error": None,
        "finished": explorer.reason == "explored",
        "reason": explorer.reason,
        "events": events,
        "distance_m": _num(explorer.state.travelled, 6),
        "floor_area_m2": _num(loaded.floor_area, 4),
        "truth": loaded.truth_kind,
        "map_rooms": len(result["rooms"]),
        "map_passages": len(result["passages"]),
        "passages_unreached": explorer.counters["passages_unreached"],
        "passages_failed": explorer.counters["passages_failed"],
        "truth_rooms": scored.n_truth_rooms if has_truth else None,
        "truth_doors": scored.n_truth_doors if has_truth else None,
        "rooms_matched": len(scored.matched) if has_truth else None,
        "rooms_entered": len(scored.entered) if known_track else None,
        "entered_matched": len(set(scored.entered) & {m.truth_id for m in scored.matched})
        if known_track
        else None,
        "map_rooms_scored": scored.n_map_rooms
        - len(scored.ignored_map_rooms)
        - len(scored.piece_map_rooms)
        if has_truth
        else None,
        "map_room_pieces": len(scored.piece_map_rooms) if has_truth else None,
        "doors_matched": len(scored.door_matches) if has_truth else None,
        "passages_scored": scored.n_passages - len(scored.ignored_passages) if has_truth else None,
        **_score_fields(scored if has_truth else None, ""),
        "strict_room_precision": _num(scored.strict_room_precision) if has_truth else None,
        "coverage": _num(scored.coverage) if has_truth else None,
        "entered_recall": _num(scored.entered_recall) if has_truth else None,
        "edge_recall": _num(scored.edge_recall) if has_truth else None,
        "edge_precision": _num(scored.edge_precision) if has_truth else None,
        "mean_centre_error_m": _num(scored.mean_centre_error),
        "mean_size_error_m": _num(scored.mean_size_error),
        "mean_traced_centre_error_m": _num(scored.mean_traced_centre_error),
        "all_truth_rooms": full.n_truth_rooms if full is not None else None,
        "all_truth_doors": full.n_truth_doors if full is not None else None,
        **_score_fields(full, "all_"),
        "final_pose_error_odom_m": _num(scored.final_pose_error_odom),
        "final_pose_error_corrected_m": _num(scored.final_pose_error_corrected),
        "mean_pose_error_odom_m": _num(scored.mean_pose_error_odom),
        "mean_pose_error_corrected_m": _num(scored.mean_pose_error_corrected),
        "cpu_s": round(cpu, 3),
    }
    out["row"] = {k: row[k] for k in ROW_FIELDS}
    pose = scored.pose
    if pose is not None:
        keep = _downsample(len(pose.distance))
        out["curve"] = {
            "distance": [_num(v, 4) for v in pose.distance[keep]],
            "odometry": [_num(v, 4) for v in pose.error_odom[keep]],
            "corrected": [_num(v, 4) for v in pose.error_corrected[keep]],
        }
        out["bins"] = pose.error_vs_distance(BIN_M).to_dict()
    status = _room_status(scored) if has_truth else {}
    out["map"] = {
        "rooms": [
            {
                **{k: r[k] for k in ("id", "x", "y", "width", "height", "theta")},
                "score": status.get(r["id"]),
            }
            for r in result["rooms"]
        ],
        "passages": [
            {k: p[k] for k in ("id", "from", "to", "x", "y", "width")} for p in result["passages"]
        ],
        "map_to_world": result["map_to_world"],
    }
    if scene:
        out["scene"] = _scene(loaded)
    return out


# --------------------------------------------------------------------------------------------
# Results


@dataclass(frozen=True)
class RunResult:
    """One (world, seed) run as the report shows it.

    Attributes
    ----------
    world : str
        The world as given to :func:`evaluate`.
    seed : int
    row : dict
        The run's metrics, keys :data:`ROW_FIELDS` (``None`` where not measured).
    curve : dict or None
        ``distance``, ``odometry``, ``corrected``: position errors [m] against distance [m].
    bins : dict or None
        :meth:`core.metrics.PoseScore.error_vs_distance` of the run, as JSON.
    map : dict or None
        The map's rooms, passages and ``map_to_world``.
    scene : dict or None
        The world's walls, true rooms and doors (first seed of each world only).
    """

    world: str
    seed: int
    row: Mapping[str, Any]
    curve: Mapping[str, Any] | None = None
    bins: Mapping[str, Any] | None = None
    map: Mapping[str, Any] | None = None
    scene: Mapping[str, Any] | None = None

    @property
    def ok(self) -> bool:
        """Whether the run explored and was scored."""
        return self.row.get("status") == "ok"

    @property
    def error(self) -> str | None:
        """Why the run failed, or ``None``."""
        value = self.row.get("error")
        return None if value is None else str(value)

    def metrics(self, *, timings: bool = True) -> dict[str, Any]:
        """The row; without ``timings`` the fields that do not depend on the machine."""
        return {k: v for k, v in self.row.items() if timings or k not in TIMING_FIELDS}

    @classmethod
    def from_payload(cls, world: str, seed: int, payload: Mapping[str, Any]) -> RunResult:
        """The result of :func:`run_one`'s dict."""
        return cls(
            world=world,
            seed=seed,
            row=dict(payload["row"]),
            curve=payload.get("curve"),
            bins=payload.get("bins"),
            map=payload.get("map"),
            scene=payload.get("scene"),
        )


@dataclass(frozen=True)
class WorldSummary:
    """The runs of one world.

    Attributes
    ----------
    world : str
        As given.
    name : str
        Display name (the plan's name or the map's file stem).
    slug : str
        File-name stem of its figures (unique in the report).
    runs : tuple of RunResult
        In seed order.
    means : dict
        Mean of every field of :data:`MEAN_FIELDS` over the successful runs (``None`` where no
        run measured it), plus ``runs``, ``ok``, ``errors`` and ``finished`` (the fraction of
        successful runs that explored to completion).
    figures : tuple of str
        Paths of its figures relative to the report folder.
    """

    world: str
    name: str
    slug: str
    runs: tuple[RunResult, ...]
    means: Mapping[str, Any]
    figures: tuple[str, ...] = ()


@dataclass(frozen=True)
class Report:
    """What :func:`evaluate` ran and wrote.

    Attributes
    ----------
    out_dir : Path
    runs : tuple of RunResult
        World order, then seed order.
    worlds : tuple of WorldSummary
    seeds : int
    max_events : int or None
    backend : str
        Where the runs ran, e.g. ``"process pool (2 workers)"``.
    files : tuple of Path
        Every file written.
    first_seed : int
        The first run's seed of every world.
    settings : dict
        The exploration settings that differ from the defaults (:data:`SETTINGS`).
    """

    out_dir: Path
    runs: tuple[RunResult, ...]
    worlds: tuple[WorldSummary, ...]
    seeds: int
    max_events: int | None
    backend: str
    files: tuple[Path, ...]
    first_seed: int = 0
    settings: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def errors(self) -> tuple[RunResult, ...]:
        """The runs that failed."""
        return tuple(r for r in self.runs if not r.ok)

    def rows(self, *, timings: bool = True) -> list[dict[str, Any]]:
        """Every run's metrics (see :meth:`RunResult.metrics`)."""
        return [r.metrics(timings=timings) for r in self.runs]


def _means(runs: Sequence[RunResult]) -> dict[str, Any]:
    ok = [r for r in runs if r.ok]
    out: dict[str, Any] = {"runs": len(runs), "ok": len(ok), "errors": len(runs) - len(ok)}
    out["finished"] = _num(sum(bool(r.row["finished"]) for r in ok) / len(ok)) if ok else None
    for key in MEAN_FIELDS:
        values = [float(r.row[key]) for r in ok if r.row.get(key) is not None]
        out[key] = _num(statistics.fmean(values)) if values else None
    return out


def _slug(name: str, taken: set[str]) -> str:
    base = re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_") or "world"
    slug, k = base, 2
    while slug in taken:
        slug, k = f"{base}-{k}", k + 1
    taken.add(slug)
    return slug


# --------------------------------------------------------------------------------------------
# Running the batch


def _check_args(
    worlds: Sequence[str], seeds: int, workers: int | None, max_events: int | None, first_seed: int
) -> int:
    if isinstance(worlds, str) or not isinstance(worlds, Sequence) or not worlds:
        raise ValueError("give at least one world (a built-in plan, a plan JSON or a map YAML)")
    for w in worlds:
        if not isinstance(w, str) or not w.strip():
            raise ValueError(f"a world must be a non-empty name or path, got {w!r}")
    whole_number(seeds, "seeds", 1, MAX_SEEDS)
    whole_number(first_seed, "the first seed", 0, MAX_FIRST_SEED)
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, got {workers!r}")
    if max_events is not None:
        ExploreOptions(max_events=max_events)  # the same bounds and message as a run's
    return workers


def _absolute(world: str) -> str:
    """A world as the workers should see it: file paths made absolute."""
    if world in builtin_names():
        return world
    path = Path(world)
    return str(path.resolve()) if path.exists() else world


#: One run: world, seed, step budget, whether to return the scene, exploration settings.
Task = tuple[str, int, int | None, bool, dict[str, Any]]


def _distributed() -> Any:
    """The ``distributed`` module (typed loosely: parts of its API are not annotated)."""
    try:
        return importlib.import_module("distributed")
    except ImportError:
        raise ValueError(
            "--cluster needs the Dask distributed package: pip install 'dask[distributed]'"
        ) from None


@contextmanager
def _dask_client(dist: Any, cluster: str, workers: int) -> Iterator[Any]:
    local = None
    try:
        if cluster == "local":
            local = dist.LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            client = dist.Client(local)
        else:
            client = dist.Client(cluster, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        if local is not None:
            local.close()
        raise ValueError(f"cannot connect to the Dask scheduler at {cluster}: {exc}") from None
    try:
        yield client
    finally:
        client.close()
        if local is not None:
            local.close()


def _collect(
    futures: Mapping[Any, int],
    completed: Iterator[Any],
    tasks: Sequence[Task],
    worlds: Sequence[str],
    done: Callable[[int, RunResult], None],
) -> None:
    for fut in completed:
        index = futures[fut]
        world, seed = worlds[index], tasks[index][1]
        try:
            payload = fut.result()
        except Exception as exc:  # the worker itself died, or the cluster lost the task
            payload = {"row": _error_row(world, seed, f"{type(exc).__name__}: {exc}")}
        payload["row"]["world"] = world
        done(index, RunResult.from_payload(world, seed, payload))


def _run_tasks(
    tasks: Sequence[Task],
    worlds: Sequence[str],
    workers: int,
    cluster: str | None,
    done: Callable[[int, RunResult], None],
) -> str:
    """Run every task, calling ``done(index, result)`` as each finishes; returns the backend."""
    if cluster is None:
        size = min(workers, len(tasks))
        if size == 1:  # no pool for one process: the same function, in this one
            for index, task in enumerate(tasks):
                payload = run_one(*task)
                payload["row"]["world"] = worlds[index]
                done(index, RunResult.from_payload(worlds[index], task[1], payload))
            return "this process"
        context = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(max_workers=size, mp_context=context)
        try:
            futures: dict[Future[dict[str, Any]], int] = {
                pool.submit(run_one, *task): k for k, task in enumerate(tasks)
            }
            _collect(futures, as_completed(futures), tasks, worlds, done)
        except BaseException:
            # Interrupted (Ctrl-C) or failed: the runs not started are dropped, not waited for.
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
        return f"a process pool ({size} workers)"
    if not isinstance(cluster, str) or not cluster.strip():
        raise ValueError(f"cluster must be a scheduler address or 'local', got {cluster!r}")
    dist = _distributed()
    with _dask_client(dist, cluster, workers) as client:
        dask_futures = {
            client.submit(run_one, *task, pure=False): k for k, task in enumerate(tasks)
        }
        _collect(dask_futures, dist.as_completed(dask_futures), tasks, worlds, done)
    if cluster == "local":
        return f"a local Dask cluster ({workers} workers)"
    return f"the Dask cluster at {cluster}"


def evaluate(
    worlds: Sequence[str],
    seeds: int = 3,
    workers: int | None = None,
    cluster: str | None = None,
    out_dir: str | os.PathLike[str] = "roomgraph-eval",
    progress: ProgressFn | None = None,
    *,
    max_events: int | None = None,
    first_seed: int = 0,
    settings: Mapping[str, Any] | None = None,
) -> Report:
    """Explore every world with seeds ``first_seed`` … ``first_seed + seeds`` − 1, score each
    map, write the report.

    Parameters
    ----------
    worlds : sequence of str
        Built-in plan names, floor-plan JSON files or ``map_server`` YAML files.
    seeds : int
        Runs per world, 1 … :data:`MAX_SEEDS`.
    workers : int, optional
        Processes of the local pool (default ``os.cpu_count()``; 1 runs in this process), or
        the worker count of ``cluster="local"``.
    cluster : str, optional
        A Dask scheduler address (``"tcp://host:8786"``) or ``"local"`` for a
        :class:`distributed.LocalCluster` started for this batch; default the local pool.
    out_dir : str or path-like
        Folder of the report (created; files in it are replaced).
    progress : callable, optional
        ``progress(done, total, result)`` after each finished run, in the calling process.
    max_events : int, optional
        Step budget of every run.
    first_seed : int
        The first run's seed (0 … :data:`MAX_FIRST_SEED`).
    settings : mapping, optional
        Exploration settings for every run other than the defaults (:data:`SETTINGS`), e.g.
        ``{"odometry_noise": 0.0}``; recorded in the report.

    Returns
    -------
    Report

    Raises
    ------
    ValueError
        Bad arguments, an ``out_dir`` that is a file, a cluster that cannot be reached, or
        ``cluster`` without the ``distributed`` package. Worlds that cannot be loaded are not
        errors here: their runs are error rows.
    OSError
        The report cannot be written.
    """
    size = _check_args(worlds, seeds, workers, max_events, first_seed)
    given = check_settings(settings)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out} exists and is not a folder")
    names = list(worlds)
    tasks: list[Task] = []
    task_worlds: list[str] = []
    for w in names:
        target = _absolute(w)
        for seed in range(first_seed, first_seed + seeds):
            tasks.append((target, seed, max_events, seed == first_seed, given))
            task_worlds.append(w)
    results: list[RunResult | None] = [None] * len(tasks)
    count = 0

    def done(index: int, result: RunResult) -> None:
        nonlocal count
        results[index] = result
        count += 1
        if progress is not None:
            progress(count, len(tasks), result)

    backend = _run_tasks(tasks, task_worlds, size, cluster, done)
    runs = tuple(r for r in results if r is not None)
    return write_report(
        runs,
        names,
        seeds,
        out,
        backend=backend,
        max_events=max_events,
        first_seed=first_seed,
        settings=given,
    )


# --------------------------------------------------------------------------------------------
# Writing the report


def _cell(value: Any, digits: int = 2) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _csv_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


_RUN_COLUMNS = (
    ("finished", "finished", 2),
    ("events", "events", 0),
    ("cpu_s", "CPU s", 1),
    ("map_rooms", "map rooms", 0),
    ("truth_rooms", "true rooms", 0),
    ("room_recall", "room R", 2),
    ("room_precision", "room P", 2),
    ("strict_room_precision", "strict P", 2),
    ("coverage", "entered", 2),
    ("entered_recall", "entered R", 2),
    ("door_recall", "door R", 2),
    ("door_precision", "door P", 2),
    ("passages_unreached", "doors unreached", 0),
    ("passages_failed", "doors failed", 0),
    ("mean_centre_error_m", "centre m", 2),
    ("mean_traced_centre_error_m", "traced m", 2),
    ("final_pose_error_corrected_m", "pose m", 2),
    ("final_pose_error_odom_m", "odom m", 2),
)


def _world_table(summary: WorldSummary) -> list[str]:
    head = "| seed | " + " | ".join(label for _, label, _ in _RUN_COLUMNS) + " |"
    lines = [head, "|" + "---|" * (len(_RUN_COLUMNS) + 1)]
    for run in summary.runs:
        if not run.ok:
            message = _md_escape(run.error or "failed")
            lines.append(f"| {run.seed} | error: {message} |" + " |" * (len(_RUN_COLUMNS) - 1))
            continue
        cells = [_cell(run.row.get(key), d) for key, _, d in _RUN_COLUMNS]
        lines.append(f"| {run.seed} | " + " | ".join(cells) + " |")
    m = summary.means
    cells = [_cell(m.get(key), 2 if key == "finished" else max(d, 1)) for key, _, d in _RUN_COLUMNS]
    lines.append("| **mean** | " + " | ".join(cells) + " |")
    return lines


def settings_text(settings: Mapping[str, Any]) -> str:
    """``settings`` (changed from the defaults) as the report says them."""
    if not settings:
        return "the defaults"
    shown = (
        f"{k} {'on' if v else 'off'}" if isinstance(v, bool) else f"{k} {v}"
        for k, v in settings.items()
    )
    return ", ".join(shown)


def _report_md(
    summaries: Sequence[WorldSummary],
    seeds: int,
    backend: str,
    max_events: int | None,
    first_seed: int,
    settings: Mapping[str, Any],
) -> str:
    runs = sum(len(s.runs) for s in summaries)
    errors = sum(int(s.means["errors"]) for s in summaries)
    budget = ExploreOptions().max_events if max_events is None else max_events
    last = first_seed + seeds - 1
    span = f"seed {first_seed}" if seeds == 1 else f"seeds {first_seed}–{last}"
    lines = [
        "# roomgraph evaluation",
        "",
        f"{len(summaries)} world(s) × {seeds} seed(s) ({span}) = {runs} runs ({errors} failed), "
        f"on {backend}; step budget {budget} events per run; exploration settings: "
        f"{_md_escape(settings_text(settings))}.",
        "",
        "Map rooms match true rooms one to one at IoU ≥ 0.5, passages true doors within 0.5 m. "
        "Occupancy-map worlds are scored against their benchmark truth (rooms of at least "
        "4 m² filling at least 0.9 of their rectangle; the other rooms and their doors count "
        "neither way, and so does a map room lying mostly inside them, such as a ring "
        "corridor's leg, which *strict P* counts as a false room); `metrics.csv` also scores "
        "them against every room (`all_*`). "
        "*finished*: explored to completion within the budget. *entered*: the share of true "
        "rooms the robot's true track came into; *entered R*: the share of those a map room "
        "matched. *doors unreached*: passages given up because the robot never got near them "
        "(lost, or no way back to their space); *doors failed*: given up at the door. "
        "*pose m*: final position error of the corrected pose, *odom m* of odometry. "
        "CPU time is the exploration's.",
        "",
        "## Summary",
        "",
        "| world | runs | finished | room R | room P | strict P | entered | entered R | door R "
        "| door P | pose m | odom m | CPU s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        m = s.means
        lines.append(
            f"| {_md_escape(s.name)} | {m['ok']}/{m['runs']} | {_cell(m['finished'])} | "
            f"{_cell(m['room_recall'])} | {_cell(m['room_precision'])} | "
            f"{_cell(m['strict_room_precision'])} | "
            f"{_cell(m['coverage'])} | {_cell(m['entered_recall'])} | "
            f"{_cell(m['door_recall'])} | {_cell(m['door_precision'])} | "
            f"{_cell(m['final_pose_error_corrected_m'])} | "
            f"{_cell(m['final_pose_error_odom_m'])} | {_cell(m['cpu_s'], 1)} |"
        )
    for s in summaries:
        lines += ["", f"## {_md_escape(s.name)}", "", f"World: `{_md_escape(s.world)}`", ""]
        lines += _world_table(s)
        for fig in s.figures:
            label = "map over truth" if fig.endswith("_map.svg") else "pose error vs distance"
            lines += ["", f"![{s.name}: {label}]({fig})"]
    return "\n".join(lines) + "\n"


def _metrics_csv(runs: Sequence[RunResult]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(ROW_FIELDS)
    for run in runs:
        writer.writerow([_csv_value(run.row.get(k)) for k in ROW_FIELDS])
    return buf.getvalue()


def _write_all(out: Path, figures_dir: Path, pending: Sequence[tuple[Path, bytes]]) -> None:
    """Write every file of a report, or none: a failure puts back what was there before (and
    removes the folders made for it). Figures of earlier reports in the folder that this one
    does not have are removed once every file is written."""
    made = [d for d in (out, figures_dir) if not d.exists()]
    before = {path: path.read_bytes() if path.is_file() else None for path, _ in pending}
    written: list[Path] = []
    try:
        figures_dir.mkdir(parents=True, exist_ok=True)
        for path, data in pending:
            write_atomic(path, data)
            written.append(path)
    except BaseException:
        for path in reversed(written):
            old = before[path]
            with contextlib.suppress(OSError):
                if old is None:
                    path.unlink()
                else:
                    write_atomic(path, old)
        for folder in reversed(made):
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    keep = {path.name for path, _ in pending}
    for stale in figures_dir.glob("*.svg"):
        if stale.name not in keep and stale.name.endswith(("_map.svg", "_pose.svg")):
            with contextlib.suppress(OSError):
                stale.unlink()


def write_report(
    runs: Sequence[RunResult],
    worlds: Sequence[str],
    seeds: int,
    out_dir: str | os.PathLike[str],
    *,
    backend: str = "",
    max_events: int | None = None,
    first_seed: int = 0,
    settings: Mapping[str, Any] | None = None,
) -> Report:
    """Write ``report.md``, ``metrics.csv``, ``metrics.json`` and the figures of some runs.

    Parameters
    ----------
    runs : sequence of RunResult
        In world order, then seed order.
    worlds : sequence of str
        The worlds in the report's order (each run's ``world`` is one of them).
    seeds : int
    out_dir : str or path-like
        Created if missing. The report's files in it are replaced all together or not at
        all (a failure puts back what was there); figures of an earlier report that this
        one has not are removed.
    backend, max_events, first_seed
        Reported as given.
    settings : mapping, optional
        The runs' exploration settings (:func:`check_settings`); those that differ from the
        defaults are reported.

    Returns
    -------
    Report
    """
    out = Path(out_dir)
    figures_dir = out / "figures"
    taken: set[str] = set()
    summaries: list[WorldSummary] = []
    pending: list[tuple[Path, bytes]] = []  # every file, made before any is written
    for world in dict.fromkeys(worlds):
        mine = tuple(sorted((r for r in runs if r.world == world), key=lambda r: r.seed))
        ok = [r for r in mine if r.ok]
        name = str(ok[0].row["name"]) if ok else (Path(world).stem or world)
        slug = _slug(name, taken)
        figs: list[str] = []
        first = ok[0] if ok else None
        if first is not None and first.scene is not None and first.map is not None:
            svg = map_svg(first.map, first.scene, title=f"{name} — seed {first.seed}")
            pending.append((figures_dir / f"{slug}_map.svg", svg.encode("utf-8")))
            figs.append(f"figures/{slug}_map.svg")
        curves = [(r.seed, r.curve) for r in ok if r.curve is not None]
        if curves:
            svg = pose_svg(curves, title=f"{name}: position error against distance")
            pending.append((figures_dir / f"{slug}_pose.svg", svg.encode("utf-8")))
            figs.append(f"figures/{slug}_pose.svg")
        summaries.append(WorldSummary(world, name, slug, mine, _means(mine), tuple(figs)))
    ordered = tuple(r for s in summaries for r in s.runs)
    changed = changed_settings(settings)
    md = _report_md(summaries, seeds, backend, max_events, first_seed, changed)
    doc = {
        "format": EVAL_FORMAT,
        "worlds": list(dict.fromkeys(worlds)),
        "seeds": seeds,
        "first_seed": first_seed,
        "settings": changed,
        "max_events": ExploreOptions().max_events if max_events is None else max_events,
        "backend": backend,
        "fields": list(ROW_FIELDS),
        "timing_fields": list(TIMING_FIELDS),
        "runs": [{**r.row, "error_vs_distance": r.bins} for r in ordered],
        "summary": {s.world: {"name": s.name, **s.means} for s in summaries},
    }
    for name, text in (
        ("report.md", md),
        ("metrics.csv", _metrics_csv(ordered)),
        ("metrics.json", json.dumps(doc, indent=1, allow_nan=False) + "\n"),
    ):
        pending.append((out / name, text.encode("utf-8")))
    _write_all(out, figures_dir, pending)
    files = [path for path, _ in pending]
    return Report(
        out,
        ordered,
        tuple(summaries),
        seeds,
        max_events,
        backend,
        tuple(files),
        first_seed,
        changed,
    )


# --------------------------------------------------------------------------------------------
# Figures (SVG by hand)

#: Colours of the map's rectangles, in turn (colour-blind-safe, Okabe–Ito and Tol).
PALETTE = (
    "#0072b2",
    "#e69f00",
    "#009e73",
    "#cc79a7",
    "#d55e00",
    "#56b4e9",
    "#882255",
    "#117733",
    "#332288",
    "#999933",
)
ODOMETRY_COLOUR, CORRECTED_COLOUR = "#d55e00", "#0072b2"


def _f(value: float) -> str:
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _ring_path(points: Sequence[Sequence[float]]) -> str:
    """An SVG path of a closed ring, y flipped (SVG's y points down)."""
    if not points:
        return ""
    head, *rest = points
    return (
        f"M{_f(head[0])} {_f(-head[1])}" + "".join(f"L{_f(p[0])} {_f(-p[1])}" for p in rest) + "Z"
    )


#: A map room's score, as a map figure's tooltip says it.
ROOM_SCORE_TEXT = {
    "matched": "matched to a true room",
    "ignored": "matching a room not scored",
    "piece": "a piece of space not scored",
    "false": "matching no true room",
}


def map_svg(map_part: Mapping[str, Any], scene: Mapping[str, Any], *, title: str = "") -> str:
    """The map over the truth, in the world frame, as an SVG document.

    Parameters
    ----------
    map_part : dict
        ``rooms`` and ``passages`` of a SPEC §5 map (map frame) and its ``map_to_world``; a
        room's optional ``score`` (as :func:`run_one` gives it) goes into its tooltip, and a
        ``"false"`` room is outlined dashed.
    scene : dict
        ``walls`` ((M, 2, 2) lists, m), ``rooms`` and ``ignored_rooms`` (rings, m),
        ``doors`` ((D, 2), m) and optionally ``start`` (a pose), world frame.
    title : str

    Returns
    -------
    str
        SVG 1.1 with a ``viewBox`` in metres (y up on the page: y is drawn as −y). True rooms
        scored are filled grey, ignored ones outlined dashed, walls dark grey, true doors grey
        squares; the map's rectangles are coloured outlines with a light fill (dashed: a false
        room); explored passages are black dots, unexplored ones hollow red.
    """
    m2w = Pose2.from_dict(map_part.get("map_to_world", {"x": 0, "y": 0, "theta": 0}))
    rects = []
    for k, room in enumerate(map_part.get("rooms", [])):
        pose = m2w @ Pose2(float(room["x"]), float(room["y"]), float(room.get("theta", 0.0)))
        corners = rectangle_polygon(
            pose.x, pose.y, float(room["width"]), float(room["height"]), pose.theta
        )
        rects.append((room, corners, PALETTE[k % len(PALETTE)]))
    passages = []
    for p in map_part.get("passages", []):
        xy = m2w.apply((float(p["x"]), float(p["y"]))).reshape(2)
        passages.append((p, float(xy[0]), float(xy[1])))
    walls = np.asarray(scene.get("walls", []), dtype=np.float64).reshape(-1, 2, 2)
    pts = [walls.reshape(-1, 2)]
    pts += [np.asarray(r, dtype=np.float64).reshape(-1, 2) for r in scene.get("rooms", [])]
    pts += [c for _, c, _ in rects]
    every = np.concatenate(pts) if pts else np.zeros((0, 2))
    if len(every) == 0:
        every = np.zeros((1, 2))
    lo, hi = every.min(axis=0), every.max(axis=0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 1.0))
    pad = 0.04 * span
    font = 0.025 * span
    x0, y0 = float(lo[0]) - pad, -float(hi[1]) - pad - 2.2 * font
    w, h = float(hi[0] - lo[0]) + 2 * pad, float(hi[1] - lo[1]) + 2 * pad + 2.2 * font
    px_w = 900
    px_h = max(200, round(px_w * h / w))
    line = max(span / 600, 0.01)
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{px_w}" '
        f'height="{px_h}" viewBox="{_f(x0)} {_f(y0)} {_f(w)} {_f(h)}">',
        f"<title>{escape(title)}</title>",
        f'<rect x="{_f(x0)}" y="{_f(y0)}" width="{_f(w)}" height="{_f(h)}" fill="#ffffff"/>',
        '<g id="truth-rooms" fill="#e4e4e4" stroke="none">',
    ]
    out += [f'<path d="{_ring_path(r)}"/>' for r in scene.get("rooms", [])]
    out.append("</g>")
    out.append(
        f'<g id="ignored-rooms" fill="#f4f4f4" stroke="#b0b0b0" stroke-width="{_f(line)}" '
        f'stroke-dasharray="{_f(4 * line)} {_f(3 * line)}">'
    )
    out += [f'<path d="{_ring_path(r)}"/>' for r in scene.get("ignored_rooms", [])]
    out.append("</g>")
    if len(walls):
        d = "".join(f"M{_f(a[0])} {_f(-a[1])}L{_f(b[0])} {_f(-b[1])}" for a, b in walls.tolist())
        out.append(
            f'<path id="walls" d="{d}" fill="none" stroke="#6e6e6e" '
            f'stroke-width="{_f(2 * line)}" stroke-linecap="round"/>'
        )
    side = max(0.15, span / 150)
    out.append('<g id="truth-doors" fill="#9a9a9a">')
    out += [
        f'<rect x="{_f(x - side / 2)}" y="{_f(-y - side / 2)}" width="{_f(side)}" '
        f'height="{_f(side)}"/>'
        for x, y in scene.get("doors", [])
    ]
    out.append("</g>")
    out.append(f'<g id="map-rooms" stroke-width="{_f(2.5 * line)}" fill-opacity="0.18">')
    for room, corners, colour in rects:
        score = room.get("score")
        dashed = f' stroke-dasharray="{_f(5 * line)} {_f(3 * line)}"' if score == "false" else ""
        note = f", {ROOM_SCORE_TEXT.get(score, score)}" if score is not None else ""
        out.append(
            f'<path d="{_ring_path(corners.tolist())}" stroke="{colour}" fill="{colour}"{dashed}>'
            f"<title>space {escape(str(room['id']))}: {float(room['width']):.2f} × "
            f"{float(room['height']):.2f} m{escape(str(note))}</title></path>"
        )
    out.append("</g>")
    dot = max(0.1, span / 200)
    out.append(f'<g id="passages" stroke-width="{_f(1.5 * line)}">')
    for p, x, y in passages:
        style = (
            'fill="#000000" stroke="none"'
            if p.get("to") is not None
            else ('fill="#ffffff" stroke="#d62728"')
        )
        out.append(
            f'<circle cx="{_f(x)}" cy="{_f(-y)}" r="{_f(dot)}" {style}>'
            f"<title>passage {escape(str(p['id']))}: {escape(str(p.get('from')))} → "
            f"{escape(str(p.get('to')))}, {float(p['width']):.2f} m</title></circle>"
        )
    out.append("</g>")
    start = scene.get("start")
    if start is not None:
        sx, sy = float(start["x"]), float(start["y"])
        out.append(
            f'<path id="start" d="M{_f(sx - dot)} {_f(-sy)}L{_f(sx + dot)} {_f(-sy)}'
            f'M{_f(sx)} {_f(-sy - dot)}L{_f(sx)} {_f(-sy + dot)}" stroke="#000000" '
            f'stroke-width="{_f(1.5 * line)}"/>'
        )
    legend = (
        "grey: true rooms and walls · dashed: not scored · squares: true doors · colour: map "
        "spaces (dashed: false) · dots: passages (hollow: unexplored) · +: start"
    )
    y_text = y0 + 1.0 * font
    for text, size in ((title, font), (legend, 0.7 * font)):
        # About 0.55 em a character in a sans-serif face: shrink a line that would not fit.
        size = min(size, (w - 2 * pad) / (0.55 * max(len(text), 1)))
        out.append(
            f'<text x="{_f(x0 + pad)}" y="{_f(y_text)}" font-family="sans-serif" '
            f'font-size="{_f(size)}" fill="#222222">{escape(text)}</text>'
        )
        y_text += 1.1 * font
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _nice_step(span: float, ticks: int = 5) -> float:
    raw = max(span, 1e-9) / ticks
    power = 10 ** math.floor(math.log10(raw))
    for m in (1, 2, 2.5, 5, 10):
        if m * power >= raw:
            return float(m * power)
    return float(10 * power)


def pose_svg(curves: Sequence[tuple[int, Mapping[str, Any]]], *, title: str = "") -> str:
    """Position error against distance travelled, odometry and corrected, as an SVG chart.

    Parameters
    ----------
    curves : sequence of (seed, curve)
        ``curve`` has ``distance``, ``odometry`` and ``corrected`` lists [m] of equal length.
    title : str

    Returns
    -------
    str
        SVG 1.1, 720 × 400 px: one odometry line and one corrected line per seed, axes with
        ticks in metres and a legend.
    """
    width, height = 720, 400
    left, right, top, bottom = 64, 20, 40, 52
    pw, ph = width - left - right, height - top - bottom

    def clean(values: Sequence[Any]) -> list[float]:
        return [float(v) if v is not None else math.nan for v in values]

    series = [
        (seed, clean(c["distance"]), clean(c["odometry"]), clean(c["corrected"]))
        for seed, c in curves
    ]
    finite = [v for _, d, o, c in series for v in (*o, *c) if math.isfinite(v)]
    x_max = max((v for _, d, _, _ in series for v in d if math.isfinite(v)), default=1.0)
    y_max = max(finite, default=1.0)
    x_step, y_step = _nice_step(x_max or 1.0), _nice_step(y_max or 1.0)
    x_top = x_step * max(1, math.ceil((x_max or 1.0) / x_step))
    y_top = y_step * max(1, math.ceil((y_max or 1.0) / y_step))

    def sx(v: float) -> float:
        return left + pw * v / x_top

    def sy(v: float) -> float:
        return top + ph * (1 - v / y_top)

    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{width}" '
        f'height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" '
        'font-size="12">',
        f"<title>{escape(title)}</title>",
        f'<rect width="{width}" height="{height}" fill="#ffffff"/>',
        f'<text x="{left}" y="22" font-size="14" fill="#222222">{escape(title)}</text>',
        '<g id="grid" stroke="#e0e0e0" stroke-width="1">',
    ]
    k = 0
    while k * x_step <= x_top + 1e-9:
        x = sx(k * x_step)
        out.append(f'<line x1="{_f(x)}" y1="{top}" x2="{_f(x)}" y2="{top + ph}"/>')
        k += 1
    k = 0
    while k * y_step <= y_top + 1e-9:
        y = sy(k * y_step)
        out.append(f'<line x1="{left}" y1="{_f(y)}" x2="{left + pw}" y2="{_f(y)}"/>')
        k += 1
    out.append("</g>")
    out.append('<g id="ticks" fill="#444444">')
    k = 0
    while k * x_step <= x_top + 1e-9:
        out.append(
            f'<text x="{_f(sx(k * x_step))}" y="{top + ph + 18}" text-anchor="middle">'
            f"{_f(k * x_step)}</text>"
        )
        k += 1
    k = 0
    while k * y_step <= y_top + 1e-9:
        out.append(
            f'<text x="{left - 8}" y="{_f(sy(k * y_step) + 4)}" text-anchor="end">'
            f"{_f(k * y_step)}</text>"
        )
        k += 1
    out.append("</g>")
    out.append(
        f'<path d="M{left} {top}V{top + ph}H{left + pw}" fill="none" stroke="#444444"/>'
        f'<text x="{left + pw / 2}" y="{height - 12}" text-anchor="middle" fill="#222222">'
        "distance travelled [m]</text>"
        f'<text transform="translate(18 {top + ph / 2}) rotate(-90)" text-anchor="middle" '
        'fill="#222222">position error [m]</text>'
    )
    for seed, d, o, c in series:
        for values, colour, label in (
            (o, ODOMETRY_COLOUR, "odometry"),
            (c, CORRECTED_COLOUR, "corrected"),
        ):
            pts = " ".join(
                f"{_f(sx(x))},{_f(sy(y))}"
                for x, y in zip(d, values, strict=True)
                if math.isfinite(x) and math.isfinite(y)
            )
            if pts:
                out.append(
                    f'<polyline points="{pts}" fill="none" stroke="{colour}" '
                    f'stroke-width="1.5" stroke-opacity="0.8"><title>seed {seed}: {label}'
                    "</title></polyline>"
                )
    lx, ly = left + pw - 150, top + 12
    out.append(
        f'<rect x="{lx - 8}" y="{ly - 12}" width="150" height="44" fill="#ffffff" '
        'fill-opacity="0.85" stroke="#cccccc"/>'
    )
    for k, (colour, label) in enumerate(
        ((ODOMETRY_COLOUR, "odometry"), (CORRECTED_COLOUR, "corrected pose"))
    ):
        y = ly + 18 * k
        out.append(
            f'<line x1="{lx}" y1="{y - 4}" x2="{lx + 24}" y2="{y - 4}" stroke="{colour}" '
            f'stroke-width="2"/><text x="{lx + 30}" y="{y}" fill="#222222">{label}</text>'
        )
    out.append("</svg>")
    return "\n".join(out) + "\n"
