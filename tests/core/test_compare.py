"""Two evaluations compared run by run: pooled changes and their bootstrap intervals."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from core.compare import compare, comparison_markdown, load_eval
from core.evaluation import EVAL_FORMAT, ROW_FIELDS


def row(name: str, seed: int, matched: int, **counts: Any) -> dict[str, Any]:
    """An eval row of a world with 10 true rooms and 4 true doors."""
    out: dict[str, Any] = dict.fromkeys(ROW_FIELDS)
    out.update(
        world=f"{name}.yaml",
        name=name,
        seed=seed,
        status="ok",
        truth_rooms=10,
        truth_doors=4,
        rooms_matched=matched,
        map_rooms_scored=matched + 2,
        doors_matched=2,
        rooms_entered=matched + 1,
    )
    out.update(counts)
    return out


def runs(*rows: dict[str, Any]) -> dict[tuple[str, int], dict[str, Any]]:
    return {(r["name"], r["seed"]): r for r in rows}


BEFORE = runs(*(row("a", s, 4) for s in range(5)), *(row("b", s, 6) for s in range(5)))


def test_the_same_evaluation_twice_changes_nothing() -> None:
    result = compare(BEFORE, BEFORE, samples=200)
    assert result.runs == 10 and result.left_out == 0
    for change in result.pooled:
        assert change.change == 0.0 and change.low == 0.0 and change.high == 0.0
    pooled = {c.metric: c for c in result.pooled}
    assert pooled["room R"].before == pytest.approx(50 / 100)  # 5·4 + 5·6 of 10 runs × 10
    assert pooled["room P"].before == pytest.approx(50 / 70)
    assert pooled["door R"].before == pytest.approx(20 / 40)
    assert pooled["entered"].before == pytest.approx(60 / 100)
    # Every run of a world is alike: each draw pools to the same figures.
    assert pooled["room R"].before_interval == pytest.approx((0.5, 0.5))
    assert pooled["room R"].after_interval == pytest.approx((0.5, 0.5))


def test_one_room_more_on_every_run_of_a_world() -> None:
    after = {**BEFORE, **runs(*(row("a", s, 5) for s in range(5)))}
    result = compare(BEFORE, after, samples=500)
    recall = result.pooled[0]
    assert recall.metric == "room R"
    assert recall.change == pytest.approx(5 / 100)
    # Every draw pairs 10 runs, world by world: each draw's change is exactly 5 / 100 too.
    assert recall.low == pytest.approx(0.05) and recall.high == pytest.approx(0.05)
    (name_a, n_a, changes_a), (name_b, _, changes_b) = result.worlds
    assert name_b == "b"
    assert (name_a, n_a) == ("a", 5)
    assert changes_a[0].change == pytest.approx(0.1) and changes_b[0].change == 0.0
    assert "+0.050 [+0.050, +0.050]) *" in comparison_markdown(result)


def test_a_gain_on_one_seed_only_is_not_told_from_chance() -> None:
    after = {**BEFORE, **runs(row("a", 0, 9))}  # five rooms more, on one run of ten
    recall = compare(BEFORE, after, samples=2000).pooled[0]
    assert recall.change == pytest.approx(5 / 100)
    assert recall.low is not None and recall.high is not None
    # A draw holds that run zero times (about a third of the draws: (4/5)^5) or more.
    assert recall.low == pytest.approx(0.0) and recall.high >= 0.1
    assert "(+0.050 [+0.000," in comparison_markdown(compare(BEFORE, after, samples=2000))
    # The level after the gain spreads with the draws; before it, none.
    assert recall.before_interval == pytest.approx((0.5, 0.5))
    assert recall.after_interval is not None
    assert recall.after_interval[0] == pytest.approx(0.5) and recall.after_interval[1] >= 0.6
    assert "| room R | 0.500 [0.500, 0.500] | 0.550 [0.500, " in comparison_markdown(
        compare(BEFORE, after, samples=2000)
    )


def test_the_intervals_repeat_for_one_seed_and_move_with_another() -> None:
    after = {**BEFORE, **runs(row("a", 0, 9), row("b", 3, 2))}
    one = compare(BEFORE, after, samples=300, seed=1).pooled[0]
    assert compare(BEFORE, after, samples=300, seed=1).pooled[0] == one
    assert compare(BEFORE, after, samples=300, seed=2).pooled[0] != one


def test_runs_that_do_not_pair_are_left_out_and_counted() -> None:
    failed = {**row("a", 1, 4), "status": "error", "error": "boom"}
    after = {k: v for k, v in BEFORE.items() if k != ("b", 4)}
    after[("a", 1)] = failed
    after[("c", 0)] = row("c", 0, 3)
    result = compare(BEFORE, after, samples=200)
    assert result.runs == 8 and result.left_out == 3  # b 4, a 1 and c 0
    assert "3 run(s) left out" in comparison_markdown(result)


def test_a_metric_with_nothing_to_pool_is_blank() -> None:
    no_doors = runs(*(row("a", s, 4, truth_doors=0, doors_matched=0) for s in range(3)))
    door = compare(no_doors, no_doors, samples=200).pooled[2]
    assert (door.metric, door.before, door.after, door.low) == ("door R", None, None, None)
    assert "– → – (–)" in comparison_markdown(compare(no_doors, no_doors, samples=200))


def test_no_run_in_common_is_refused() -> None:
    with pytest.raises(ValueError, match="no run in common"):
        compare(BEFORE, runs(row("z", 0, 1)), samples=200)
    with pytest.raises(ValueError, match="samples must be a whole number from 100 to 100000"):
        compare(BEFORE, BEFORE, samples=10)
    with pytest.raises(ValueError, match="from 100 to 100000, got 1000000"):
        compare(BEFORE, BEFORE, samples=1_000_000)


def write(path: Path, doc: object) -> Path:
    path.write_text(json.dumps(doc))
    return path


def test_an_eval_loads_from_its_folder_or_its_file(tmp_path: Path) -> None:
    doc = {"format": EVAL_FORMAT, "runs": list(BEFORE.values())}
    file = write(tmp_path / "metrics.json", doc)
    assert load_eval(tmp_path) == load_eval(file) == BEFORE


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{", "not readable as JSON"),
        ({"format": "roomgraph.map/1", "runs": []}, "not the metrics of a roomgraph eval"),
        ({"format": EVAL_FORMAT, "runs": {}}, "runs must be a list"),
        ({"format": EVAL_FORMAT, "runs": [3]}, r"runs\[0\] must be an object"),
        ({"format": EVAL_FORMAT, "runs": [{"name": "a", "seed": "0"}]}, "a seed"),
        (
            {"format": EVAL_FORMAT, "runs": [row("a", 0, 1), row("a", 0, 2)]},
            r"runs\[1\]: a seed 0 is there twice",
        ),
    ],
)
def test_a_bad_eval_file_says_what_is_wrong(tmp_path: Path, content: object, message: str) -> None:
    file = tmp_path / "metrics.json"
    if isinstance(content, str):
        file.write_text(content)
    else:
        write(file, content)
    with pytest.raises(ValueError, match=message):
        load_eval(file)


def test_a_missing_eval_says_where_it_looked(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"no metrics\.json in"):
        load_eval(tmp_path)
    with pytest.raises(ValueError, match="no such file"):
        load_eval(tmp_path / "gone.json")
