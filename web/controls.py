"""The viewer's GUI panel: three tabs (Explore, Layers, Editor) of viser controls.

Every callback is a one-line wrapper that posts a :class:`~web.viewer.Viewer` command to the
service's loop; the commands, the editor and the texts shown here (:func:`panel_markdown`,
:func:`problems_markdown`) are plain functions, tested without a browser. The controls live
in ``server.gui``, shared by every tab: two viewers see, and drive, the same session.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import viser

from web.editor import DEFAULT_DOOR_WIDTH, TOOLS, Editor
from web.scene import LAYERS, LEGEND
from web.source import PlanChoice
from web.state import Panel

if TYPE_CHECKING:
    from web.viewer import Viewer

NO_SESSION = "(none)"
#: A viewer command started by a GUI event; it returns a sentence for the status line.
Command = Callable[[viser.GuiEvent[Any]], Awaitable[str | None]]
#: Speeds the run slider offers [events/s].
RATE_MIN, RATE_MAX, RATE_DEFAULT = 1, 1000, 60


def _metres(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f} m"


def panel_markdown(panel: Panel, status: str) -> str:
    """The live panel: session, phase, what was found, pose and map errors."""
    matched = (
        "–"
        if panel.rooms_matched is None
        else f"{panel.rooms_matched} of {panel.rooms_true} true rooms"
    )
    space = "–" if panel.space is None else str(panel.space)
    passages = str(panel.passages) + (
        f" ({panel.blocked} not traversable)" if panel.blocked else ""
    )
    return "\n".join(
        [
            f"**{panel.plan or 'no plan'}** · {status or '–'}",
            "",
            "| | |",
            "|---|---|",
            # On a row of its own: after the plan and the status, the id broke at its hyphen.
            f"| session | `{panel.session or NO_SESSION}` |",
            f"| phase | {panel.phase} (space {space}) |",
            f"| events | {panel.seq + 1} |",
            f"| spaces found | {panel.spaces} |",
            f"| passages found | {passages} |",
            f"| pose corrections | {panel.corrections} |",
            f"| pose error (corrected) | {_metres(panel.pose_error)} |",
            f"| pose error (odometry) | {_metres(panel.odometry_error)} |",
            f"| map error (mean centre) | {_metres(panel.map_error)} |",
            f"| rooms matched | {matched} |",
        ]
    )


def problems_markdown(problems: Sequence[str], editor: Editor) -> str:
    """The editor's summary: the draft's size and every validation problem."""
    d = editor.draft
    where = f"stored plan `{editor.plan_id}`" if editor.plan_id else "new plan"
    head = f"**{d.name}** ({where}): {len(d.rooms)} rooms, {len(d.doors)} doors"
    if editor.selection is not None:
        head += f" · selected {editor.selection.kind} `{editor.selection.id}`"
    if not d.rooms:
        return head + "\n\nDraw a room: tool *room*, click two opposite corners on the floor."
    if not problems:
        return head + "\n\n**valid**: save it or explore it."
    lines = [f"- {_escape(p)}" for p in problems[:12]]
    if len(problems) > 12:
        lines.append(f"- … and {len(problems) - 12} more")
    n = len(problems)
    return head + f"\n\n**{n} problem{'s' if n != 1 else ''}**:\n\n" + "\n".join(lines)


def _escape(text: str) -> str:
    return text.replace("*", "\\*").replace("_", "\\_")


@dataclass
class Controls:
    """The GUI handles, and what the viewer updates on them."""

    status: viser.GuiMarkdownHandle
    panel: viser.GuiMarkdownHandle
    problems: viser.GuiMarkdownHandle
    plan: viser.GuiDropdownHandle[str]
    edit_plan: viser.GuiDropdownHandle[str]
    session: viser.GuiDropdownHandle[str]
    seed: viser.GuiNumberHandle[int]
    anchors: viser.GuiCheckboxHandle
    pose_correction: viser.GuiCheckboxHandle
    open_ends: viser.GuiCheckboxHandle
    sonar_noise: viser.GuiSliderHandle[float]
    multipath: viser.GuiSliderHandle[float]
    odometry_noise: viser.GuiSliderHandle[float]
    n_events: viser.GuiNumberHandle[int]
    rate: viser.GuiSliderHandle[int]
    flat_out: viser.GuiCheckboxHandle
    edit: viser.GuiCheckboxHandle
    plan_name: viser.GuiTextHandle
    plan_ids: dict[str, str] = field(default_factory=dict)
    _last: dict[str, str] = field(default_factory=dict)
    #: Whether the editor's plan list was set to a plan explored, or chosen by hand; after
    #: that it keeps whatever is chosen in it (offer_to_edit).
    _edit_plan_set: bool = False

    def options(self) -> dict[str, Any]:
        """The new-session options the controls hold (SPEC §7 ``POST /sessions`` fields)."""
        return {
            "seed": int(self.seed.value),
            "anchors": bool(self.anchors.value),
            "pose_correction": bool(self.pose_correction.value),
            "open_ends": bool(self.open_ends.value),
            "sonar_noise": float(self.sonar_noise.value),
            "multipath": float(self.multipath.value),
            "odometry_noise": float(self.odometry_noise.value),
        }

    def run_rate(self) -> float | None:
        return None if self.flat_out.value else float(self.rate.value)

    def chosen_plan(self) -> str:
        """The plan id picked in the Explore tab."""
        return self.plan_ids.get(self.plan.value, self.plan.value)

    def plan_to_edit(self) -> str:
        """The plan id picked in the Editor tab."""
        return self.plan_ids.get(self.edit_plan.value, self.edit_plan.value)

    def _set(self, key: str, handle: viser.GuiMarkdownHandle, text: str) -> None:
        if self._last.get(key) != text:
            self._last[key] = text
            handle.content = text

    def show_status(self, text: str) -> None:
        self._set("status", self.status, f"*{_escape(text)}*" if text else " ")

    def show_panel(self, panel: Panel, status: str) -> None:
        self._set("panel", self.panel, panel_markdown(panel, status))

    def show_problems(self, problems: Sequence[str], editor: Editor) -> None:
        self._set("problems", self.problems, problems_markdown(problems, editor))

    def show_sessions(self, ids: Sequence[str], current: str | None) -> None:
        options = tuple(ids) or (NO_SESSION,)
        if tuple(self.session.options) != options:
            self.session.options = options
        value = current if current in options else options[-1]
        if self.session.value != value:
            self.session.value = value  # type: ignore[misc]  # viser types it read-only

    def show_plans(self, plans: Iterable[PlanChoice], selected: str | None = None) -> None:
        """Every world in the explore dropdown; only floor plans in the editor's."""
        plans = list(plans)
        self.plan_ids = {p.label: p.id for p in plans}
        labels = tuple(self.plan_ids) or ("(no plans)",)
        editable = tuple(p.label for p in plans if p.kind == "plan") or ("(no plans)",)
        for dropdown, options in ((self.plan, labels), (self.edit_plan, editable)):
            if tuple(dropdown.options) != options:
                dropdown.options = options
        for label, pid in self.plan_ids.items():
            if pid == selected:
                self.plan.value = label  # type: ignore[misc]  # viser types it read-only

    def offer_to_edit(self, plan_id: str) -> None:
        """Show ``plan_id`` (a session's plan) in the editor's list, unless a plan was
        chosen there or offered before: at first the editor offers the plan explored, not
        the first in its list."""
        if self._edit_plan_set:
            return
        for label, pid in self.plan_ids.items():
            if pid == plan_id and label in self.edit_plan.options:
                self.edit_plan.value = label  # type: ignore[misc]  # viser types it read-only
                self._edit_plan_set = True

    def edit_plan_chosen(self) -> None:
        """A plan was picked in the editor's list by hand: no offer replaces it."""
        self._edit_plan_set = True

    def show_plan_name(self, name: str) -> None:
        self.plan_name.value = name  # type: ignore[misc]

    def set_edit_mode(self, on: bool) -> None:
        self.edit.value = on  # type: ignore[misc]


def build(viewer: Viewer) -> Controls:
    """Add the panel to ``viewer.server.gui``; the callbacks post to ``viewer``."""
    gui = viewer.server.gui
    post = viewer.post
    status = gui.add_markdown(" ")
    tabs = gui.add_tab_group()

    with tabs.add_tab("Explore"):
        panel = gui.add_markdown("")
        with gui.add_folder("Step and run"):
            step_one = gui.add_button("step 1 event")
            step_space = gui.add_button("step to the end of this space")
            n_events = gui.add_number("N", 50, min=1, max=10_000, step=1)
            step_n = gui.add_button("step N events")
            rate = gui.add_slider("speed (events/s)", RATE_MIN, RATE_MAX, 1, RATE_DEFAULT)
            flat_out = gui.add_checkbox("flat out", False)
            run, pause = gui.add_button("run", color="green"), gui.add_button("pause")
            reset = gui.add_button("reset", color="red")
        with gui.add_folder("Session"):
            session = gui.add_dropdown("watching", (NO_SESSION,))
            follow = gui.add_checkbox("follow new sessions", viewer.follow_new)
            plans = viewer.source.plans()
            plan = gui.add_dropdown("plan", tuple(p.label for p in plans) or ("(no plans)",))
            refresh = gui.add_button("refresh plan list")
            seed = gui.add_number("seed", 0, min=0, max=2**31 - 1, step=1)
            anchors = gui.add_checkbox("anchors", True)
            pose_correction = gui.add_checkbox("pose correction", True)
            open_ends = gui.add_checkbox("open ends", False)
            sonar_noise = gui.add_slider("sonar noise σ/r", 0.0, 0.1, 0.005, 0.01)
            multipath = gui.add_slider("multipath", 0.0, 1.0, 0.05, 0.3)
            odometry_noise = gui.add_slider("odometry noise ×", 0.0, 3.0, 0.1, 1.0)
            new = gui.add_button("new session", color="blue")
        with gui.add_folder("Download the map"):
            get_json, get_svg = gui.add_button("map JSON"), gui.add_button("map SVG")

    with tabs.add_tab("Layers"):
        layer_boxes = {layer: gui.add_checkbox(label, True) for layer, (_, label) in LAYERS.items()}
        gui.add_markdown(LEGEND)

    with tabs.add_tab("Editor"):
        edit = gui.add_checkbox("edit mode (top-down)", False)
        tool = gui.add_dropdown("tool", TOOLS, initial_value="room")
        door_width = gui.add_number(
            "door width (m)", DEFAULT_DOOR_WIDTH, min=0.3, max=3.0, step=0.05
        )
        undo, delete = gui.add_button("undo"), gui.add_button("delete selected")
        clear = gui.add_button("new (empty) plan")
        edit_plan = gui.add_dropdown("stored or built-in plan", plan.options)
        load = gui.add_button("load it")
        plan_name = gui.add_text("plan name", viewer.editor.draft.name)
        save = gui.add_button("save to the store", color="blue")
        explore = gui.add_button("explore this plan", color="green")
        problems = gui.add_markdown("")

    c = Controls(
        status=status,
        panel=panel,
        problems=problems,
        plan=plan,
        edit_plan=edit_plan,
        session=session,
        seed=seed,
        anchors=anchors,
        pose_correction=pose_correction,
        open_ends=open_ends,
        sonar_noise=sonar_noise,
        multipath=multipath,
        odometry_noise=odometry_noise,
        n_events=n_events,
        rate=rate,
        flat_out=flat_out,
        edit=edit,
        plan_name=plan_name,
    )
    c.show_plans(plans)
    c.show_problems([], viewer.editor)

    # Thin wrappers: each posts one viewer command.
    def click(button: viser.GuiButtonHandle, what: str, command: Command) -> None:
        button.on_click(lambda event: post(what, lambda: command(event)))

    def change(handle: viser.GuiInputHandle[Any], what: str, command: Command) -> None:
        handle.on_update(lambda event: post(what, lambda: command(event)))

    def user_change(handle: viser.GuiInputHandle[Any], what: str, command: Command) -> None:
        # Only changes a user made: a value the server assigns calls back with no client.
        def callback(event: viser.GuiEvent[Any]) -> None:
            if event.client is not None:
                post(what, lambda: command(event))

        handle.on_update(callback)

    user_change(session, "watch", lambda _: viewer.watch_chosen(session.value))

    def edit_plan_picked(event: viser.GuiEvent[Any]) -> None:
        if event.client is not None:  # by hand, not set by the viewer
            c.edit_plan_chosen()

    edit_plan.on_update(edit_plan_picked)
    change(follow, "follow", lambda _: viewer.set_follow(bool(follow.value)))
    click(refresh, "refresh", lambda _: viewer.refresh_plans())
    click(new, "new session", lambda _: viewer.new_session(c.chosen_plan(), c.options()))
    click(step_one, "step", lambda _: viewer.step(events=1))
    click(step_space, "step", lambda _: viewer.step(until="space"))
    click(step_n, "step", lambda _: viewer.step(events=int(n_events.value)))
    click(run, "run", lambda _: viewer.run(c.run_rate()))
    click(pause, "pause", lambda _: viewer.pause())
    click(reset, "reset", lambda _: viewer.reset())
    user_change(rate, "speed", lambda _: viewer.change_rate(c.run_rate()))
    user_change(flat_out, "speed", lambda _: viewer.change_rate(c.run_rate()))
    click(get_json, "download", lambda e: viewer.download(e.client, "json"))
    click(get_svg, "download", lambda e: viewer.download(e.client, "svg"))

    def layer_switch(layer: str) -> Command:
        return lambda event: viewer.set_layer(layer, bool(event.target.value))

    for layer, box in layer_boxes.items():
        change(box, "layer", layer_switch(layer))
    user_change(edit, "edit mode", lambda _: viewer.set_edit_mode(bool(edit.value)))
    change(tool, "tool", lambda _: viewer.editor_tool(tool.value))
    change(door_width, "door width", lambda _: viewer.editor_door_width(door_width.value))
    click(undo, "undo", lambda _: viewer.editor_undo())
    click(delete, "delete", lambda _: viewer.editor_delete())
    click(clear, "new plan", lambda _: viewer.editor_clear())
    click(load, "load plan", lambda _: viewer.editor_load(c.plan_to_edit()))
    user_change(plan_name, "rename", lambda _: viewer.editor_rename(plan_name.value))
    click(save, "save plan", lambda _: viewer.editor_save())
    click(explore, "explore", lambda _: viewer.editor_explore(c.options()))
    return c
