"""The texts the GUI shows: the live panel and the editor's validation summary."""

from __future__ import annotations

from web.controls import panel_markdown, problems_markdown
from web.editor import Editor, Selection
from web.state import Panel


def test_the_live_panel_names_every_number() -> None:
    panel = Panel(
        session="s-1",
        plan="paper floor",
        phase="scan",
        space=2,
        seq=99,
        spaces=3,
        passages=4,
        corrections=7,
        pose_error=0.123,
        odometry_error=1.5,
        map_error=0.25,
        rooms_matched=3,
        rooms_true=7,
    )
    text = panel_markdown(panel, "running")
    for expected in (
        "**paper floor**",
        "| session | `s-1` |",
        "running",
        "| phase | scan (space 2) |",
        "| events | 100 |",
        "| spaces found | 3 |",
        "| passages found | 4 |",
        "| pose error (corrected) | 0.12 m |",
        "| pose error (odometry) | 1.50 m |",
        "| map error (mean centre) | 0.25 m |",
        "| rooms matched | 3 of 7 true rooms |",
    ):
        assert expected in text, expected


def test_the_live_panel_says_how_many_passages_are_not_traversable() -> None:
    assert "| passages found | 11 (2 not traversable) |" in panel_markdown(
        Panel(passages=11, blocked=2), "done"
    )


def test_an_empty_panel_shows_dashes() -> None:
    text = panel_markdown(Panel(), "")
    assert "no plan" in text and "| pose error (corrected) | – |" in text


def test_the_editor_summary_lists_problems() -> None:
    ed = Editor()
    assert "Draw a room" in problems_markdown([], ed)
    ed.drag((0, 0), (4, 4))
    assert "**valid**" in problems_markdown([], ed)
    ed.selection = Selection("room", "room1")
    problems = [f"rooms[{i}]: room_{i} overlaps" for i in range(15)]
    text = problems_markdown(problems, ed)
    assert "**15 problems**" in text and "selected room `room1`" in text
    assert "room\\_0 overlaps" in text  # markdown-escaped
    assert "… and 3 more" in text
