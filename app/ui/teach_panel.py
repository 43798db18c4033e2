"""Teaching in the browser (SPEC §8, §9): the point list, the program editor, replay, plots.

One panel per browser, docked left, with four tabs (the fourth, Files, is ``files_tab``). Every change goes through the
``TeachStore`` (which saves it before keeping it) and every motion through the controller;
only the operator's clicks do anything, the others see the same lists.
"""

from __future__ import annotations

import html

import viser
import viser.uplot

from kinematics.trajectory import JointTo

from .. import commands as cmd
from ..controller import RobotController, Snapshot
from ..messages import Level
from ..program import (
    ApproStep,
    CloseStep,
    DelayStep,
    DepartStep,
    MoveStep,
    MovesStep,
    OpenStep,
    SpeedStep,
)
from ..replay import ProgramError, ProgramRun, line_to_point, plan_program
from ..seat import ControlSeat
from ..teach import Taught, TeachError, TeachStore
from ..units import joints_to_display, pose_to_display
from .files_tab import FilesTab

INSTRUCTIONS = ("MOVE", "MOVES", "APPRO", "DEPART", "OPEN", "CLOSE", "DELAY", "SPEED")
NONE = "(none)"
_TABLE = "font-family:ui-monospace,Menlo,Consolas,monospace;font-size:11.5px;border-collapse:collapse;width:100%"


def make_step(op: str, point: str | None, value: float):
    """A program step from the editor's fields; ValueError naming what is missing."""
    if op in ("MOVE", "MOVES", "APPRO") and not point:
        raise ValueError(f"{op} needs a point: select one in the Points tab")
    if op == "MOVE":
        return MoveStep(point=point)
    if op == "MOVES":
        return MovesStep(point=point)
    if op == "APPRO":
        return ApproStep(point=point, distance=value / 1000.0)
    if op == "DEPART":
        return DepartStep(distance=value / 1000.0)
    if op == "OPEN":
        return OpenStep()
    if op == "CLOSE":
        return CloseStep()
    if op == "DELAY":
        return DelayStep(seconds=value)
    return SpeedStep(percent=value)


class TeachPanel:
    def __init__(self, client: viser.ClientHandle, who: str, controller: RobotController,
                 seat: ControlSeat, store: TeachStore) -> None:
        self.client, self.who = client, who
        self.controller, self.seat, self.store = controller, seat, store
        self._shown: dict[str, object] = {}
        self._plotted_run: tuple | None = None
        gui = client.gui
        panel = gui.add_panel()
        with panel.add_tab("Points", viser.Icon.MAP_PIN):
            self._build_points(gui)
        with panel.add_tab("Program", viser.Icon.LIST_NUMBERS):
            self._build_program(gui)
        self._plots_tab = panel.add_tab("Plots", viser.Icon.CHART_LINE)
        with self._plots_tab:
            self.plots_note = gui.add_markdown("Plots of the last run appear here.")
        self.plots: list[viser.GuiUplotHandle] = []
        with panel.add_tab("Files", viser.Icon.FILE_EXPORT):
            self.files = FilesTab(client, controller, store, self._operator, self._tell)
        panel.dock_left()
        panel.set_width(340)
        self.panel = panel

    # Building ---------------------------------------------------------------------------

    def _build_points(self, gui: viser.GuiApi) -> None:
        self.points_table = gui.add_html("")
        self.point = gui.add_dropdown("Point", (NONE,), initial_value=NONE)
        self.rec = self._button(gui, "REC", self._on_rec, hint="record where the arm is as a new point")
        self.new_name = gui.add_text("Name", "")
        self._button(gui, "Rename", self._on_rename)
        self._button(gui, "Touch up", self._on_touch_up, hint="move the point to where the arm is")
        self._button(gui, "Undo touch-up", self._on_undo)
        self._button(gui, "Delete point", self._on_delete_point)
        self._button(gui, "Point up", lambda: self._move_point(-1))
        self._button(gui, "Point down", lambda: self._move_point(+1))
        self._button(gui, "MOVE to", lambda: self._go(False), hint="joint-interpolated, at manual speed")
        self._button(gui, "MOVES to", lambda: self._go(True), hint="straight line, at manual speed")

    def _build_program(self, gui: viser.GuiApi) -> None:
        self.program = gui.add_dropdown("Program", (NONE,), initial_value=NONE)
        self.listing = gui.add_html("")
        self.step_no = gui.add_number("Step", 0, min=0, max=10_000, step=1)
        self.op = gui.add_dropdown("Instruction", INSTRUCTIONS, initial_value="MOVE")
        self.value = gui.add_number("Value", 50.0, step=0.1, hint="APPRO/DEPART: mm; DELAY: s; SPEED: %")
        self._button(gui, "Add after", lambda: self._edit("add"))
        self._button(gui, "Insert before", lambda: self._edit("insert"))
        self._button(gui, "Replace", lambda: self._edit("replace"))
        self._button(gui, "Delete step", lambda: self._edit("delete"))
        self._button(gui, "Step up", lambda: self._edit("up"))
        self._button(gui, "Step down", lambda: self._edit("down"))
        self.loops = gui.add_number("Loops", 1, min=1, max=100_000, step=1)
        self.loops.on_update(self._on_loops)
        with gui.add_folder("New program"):
            self.new_program = gui.add_text("Program name", "")
            self._button(gui, "Create program", self._on_create_program)
            self._button(gui, "Delete program", self._on_delete_program)
        with gui.add_folder("Replay"):
            self._button(gui, "Check", self._on_check)
            self._button(gui, "Run", lambda: self._on_run(single_step=False))
            self._button(gui, "Single step", self._on_single_step)
            self._button(gui, "Pause", lambda: self._send(cmd.PauseProgram()))
            self._button(gui, "Resume", lambda: self._send(cmd.ResumeProgram()))
            self._button(gui, "Abort", lambda: self._send(cmd.AbortProgram()), color="orange")
            self.override = gui.add_slider("Override %", 1, 100, 1, 100)
            self.override.on_update(self._on_override)
            self.progress = gui.add_progress_bar(0.0)
            self.run_status = gui.add_html("")
            self.problems = gui.add_html("")

    def _button(self, gui, label: str, action, hint: str | None = None, color=None):
        button = gui.add_button(label, hint=hint, color=color)

        async def on_click(_event) -> None:  # async: in order with the pendant's keys
            if not self._operator():
                self._tell(f"watching only: {self.seat.holder or 'nobody'} has control")
                return
            action()

        button.on_click(on_click)
        return button

    # Points -----------------------------------------------------------------------------

    def _taught(self) -> Taught:
        s = self.controller.snapshot()
        closed = s.gripper.value in ("closed", "closing")
        return Taught(joints=s.q, pose=s.pose, config=s.config, gripper="closed" if closed else "open")

    def _selected_point(self) -> str | None:
        return None if self.point.value == NONE else self.point.value

    def _on_rec(self) -> None:
        name = self.new_name.value.strip() or None
        if name in self.store.points_by_name():
            name = None  # REC always makes a new point; the box names it only if free
        point = self._try(lambda: self.store.record(self._taught(), name))
        if point:
            self.controller.say(Level.INFO, f"{point.name} recorded and saved")
            self._select_point(point.name)

    def _on_rename(self) -> None:
        old, new = self._selected_point(), self.new_name.value.strip()
        if not old or not new:
            return self._tell("select a point and type its new name in Name")
        if self._try(lambda: self.store.rename_point(old, new)) is not False:
            self.controller.say(Level.INFO, f"{old} renamed {new} (saved)")
            self._select_point(new)

    def _on_touch_up(self) -> None:
        name = self._selected_point()
        if name and self._try(lambda: self.store.touch_up(name, self._taught())):
            self.controller.say(Level.INFO, f"{name} touched up and saved (undo with Undo touch-up)")

    def _on_undo(self) -> None:
        name = self._selected_point()
        if name and self._try(lambda: self.store.undo_touch_up(name)):
            self.controller.say(Level.INFO, f"{name}: touch-up undone (saved)")

    def _on_delete_point(self) -> None:
        name = self._selected_point()
        if name and self._try(lambda: self.store.delete_point(name)) is not False:
            self.controller.say(Level.INFO, f"{name} deleted (saved)")

    def _move_point(self, by: int) -> None:
        name = self._selected_point()
        if name:
            names = [p.name for p in self.store.points]
            self._try(lambda: self.store.move_point(name, names.index(name) + by))

    def _go(self, straight: bool) -> None:
        name = self._selected_point()
        if not name:
            return self._tell("select a point first")
        point = self.store.point(name)
        move = line_to_point(point) if straight else JointTo(point.joints)
        result = self.controller.go_to(move, f"{'MOVES' if straight else 'MOVE'} to {name}")
        if not result.accepted:
            self._tell(result.reason)

    def _select_point(self, name: str) -> None:
        self._refresh_lists(force=True)
        self.point.value = name

    # Programs ---------------------------------------------------------------------------

    def _selected_program(self) -> str | None:
        return None if self.program.value == NONE else self.program.value

    def _edit(self, what: str) -> None:
        name = self._selected_program()
        if not name:
            return self._tell("open a program first, or create one")
        k = int(self.step_no.value) - 1  # the selected step, 0-based (-1: none)
        count = len(self.store.program(name).steps)
        try:
            step = make_step(self.op.value, self._selected_point(), float(self.value.value)) if what in (
                "add", "insert", "replace") else None
        except (ValueError, TypeError) as exc:
            return self._tell(_first_line(exc))
        if what == "add":
            at = min(k + 1, count) if k >= 0 else count
            if self._try(lambda: self.store.insert_step(name, at, step)):
                self.step_no.value = at + 1
        elif what == "insert":
            at = max(k, 0)
            if self._try(lambda: self.store.insert_step(name, at, step)):
                self.step_no.value = at + 1
        elif what == "replace":
            self._try(lambda: self.store.replace_step(name, k, step)) if k >= 0 else self._tell("select a step")
        elif what == "delete":
            if k >= 0 and self._try(lambda: self.store.delete_step(name, k)):
                self.step_no.value = min(k + 1, count - 1)
        elif what in ("up", "down") and k >= 0:
            to = k - 1 if what == "up" else k + 1
            if 0 <= to < count and self._try(lambda: self.store.move_step(name, k, to)):
                self.step_no.value = to + 1

    def _on_loops(self, event) -> None:
        name = self._selected_program()
        if event.client is None or not name or not self._operator():
            return
        if int(self.loops.value) != self.store.program(name).loops:
            self._try(lambda: self.store.set_loops(name, int(self.loops.value)))

    def _on_create_program(self) -> None:
        name = self.new_program.value.strip()
        if self._try(lambda: self.store.create_program(name)):
            self._refresh_lists(force=True)
            self.program.value = name
            self.controller.say(Level.INFO, f"program {name} created (saved)")

    def _on_delete_program(self) -> None:
        name = self._selected_program()
        if name and self._try(lambda: self.store.delete_program(name)) is not False:
            self.controller.say(Level.INFO, f"program {name} deleted")

    # Replay -----------------------------------------------------------------------------

    def _plan(self):
        name = self._selected_program()
        if not name:
            self._tell("open a program first")
            return None
        q = self.controller.standing_q()
        if q is None:
            self._tell("the arm is moving: wait for it to stop")
            return None
        try:
            plan = plan_program(self.controller.arm, self.store.program(name), self.store.points_by_name(),
                                q, gripper_time=self.controller.settings.gripper_time)
        except ProgramError as exc:
            rows = "".join(f"<li>{html.escape(str(p))}</li>" for p in exc.problems)
            self.problems.content = (
                f'<div style="color:#b3261e;font-size:12px" data-problems="{len(exc.problems)}">'
                f"<b>{len(exc.problems)} problem(s): nothing moves</b><ul>{rows}</ul></div>"
            )
            self.controller.say(Level.WARNING, f"{name}: {len(exc.problems)} problem(s), first: {exc.problems[0]}")
            return None
        self.problems.content = (
            f'<div style="color:#1e6b3a;font-size:12px" data-problems="0">{html.escape(name)}: no problems, '
            f"{plan.duration:.2f} s planned</div>"
        )
        return plan

    def _on_check(self) -> None:
        self._plan()

    def _on_run(self, single_step: bool) -> None:
        plan = self._plan()
        if plan is not None:
            result = self.controller.run_program(plan, single_step=single_step)
            if not result.accepted:
                self._tell(result.reason)

    def _on_single_step(self) -> None:
        status = self.controller.snapshot().program
        if status is not None and status.state == "paused":
            self._send(cmd.ResumeProgram(single_step=True))
        else:
            self._on_run(single_step=True)

    def _on_override(self, event) -> None:
        if event.client is not None and self._operator():
            self._send(cmd.SetOverride(percent=float(self.override.value)))

    # Showing ----------------------------------------------------------------------------

    def update(self, snapshot: Snapshot) -> None:
        operator = self._operator()
        self._set("disabled", not operator, self._enable)
        self._refresh_lists()
        self.files.update(not operator)
        status = snapshot.program
        if status is not None:
            self._set("progress", round(status.progress * 100.0, 1), lambda v: setattr(self.progress, "value", v))
            text = (
                f'<div style="font-size:12px" data-run-state="{status.state}" data-run-step="{status.step}">'
                f"<b>{html.escape(status.name)}</b> {status.state}: step {status.step}/"
                f"{len(self.store.programs.get(status.name).steps) if status.name in self.store.programs else '?'} "
                f"({html.escape(status.step_text)}) · cycle {status.cycle}/{status.loops} · "
                f"{status.elapsed:.1f} s</div>"
            )
            self._set("status", text, lambda v: setattr(self.run_status, "content", v))
        self._set("listing", self._listing_html(snapshot), lambda v: setattr(self.listing, "content", v))
        self._update_plots()

    def _enable(self, disabled: bool) -> None:
        for handle in (self.point, self.new_name, self.program, self.step_no, self.op, self.value,
                       self.loops, self.new_program, self.override):
            handle.disabled = disabled

    def _refresh_lists(self, force: bool = False) -> None:
        key = self.store.version
        if not force and self._shown.get("store") == key:
            return
        self._shown["store"] = key
        names = [p.name for p in self.store.points]
        self.point.options = (NONE, *names)
        if self.point.value not in self.point.options:
            self.point.value = NONE
        programs = sorted(self.store.programs)
        self.program.options = (NONE, *programs)
        if self.program.value == NONE and programs:
            self.program.value = programs[0]
        if self.program.value not in self.program.options:
            self.program.value = NONE
        self.points_table.content = self._points_html()
        name = self._selected_program()
        if name and int(self.loops.value) != self.store.program(name).loops:
            self.loops.value = self.store.program(name).loops
        self._shown.pop("listing", None)

    def _points_html(self) -> str:
        rows = []
        for p in self.store.points:
            x, y, z, yaw = pose_to_display(p.pose)
            j = joints_to_display(p.joints)
            mark = " *" if p.touched else ""
            rows.append(
                f'<tr data-point="{html.escape(p.name)}"><td><b>{html.escape(p.name)}</b>{mark}</td>'
                f'<td style="text-align:right">{x:.1f}</td><td style="text-align:right">{y:.1f}</td>'
                f'<td style="text-align:right">{z:.1f}</td><td style="text-align:right">{yaw:.1f}</td>'
                f'<td>{p.config[0].upper()}</td><td title="J1..J4 {j[0]:.1f} {j[1]:.1f} {j[2]:.1f} {j[3]:.1f}">'
                f"{'C' if p.gripper == 'closed' else 'O'}</td></tr>"
            )
        head = "<tr><th>point</th><th>X</th><th>Y</th><th>Z</th><th>yaw</th><th></th><th></th></tr>"
        return f'<table style="{_TABLE}">{head}{"".join(rows)}</table>' + (
            "" if rows else "<i>No points yet: jog the arm, then REC.</i>")

    def _listing_html(self, snapshot: Snapshot) -> str:
        name = self._selected_program()
        if not name or name not in self.store.programs:
            return "<i>No program open.</i>"
        program = self.store.program(name)
        running = snapshot.program if snapshot.program and snapshot.program.name == name else None
        selected = int(self.step_no.value)
        rows = []
        for i, step in enumerate(program.steps, start=1):
            style = ""
            if running is not None and running.state in ("running", "paused") and running.step == i:
                style = "background:#1e6b3a;color:#fff"
            elif i == selected:
                style = "background:#dbe7ff"
            rows.append(f'<div style="{style};padding:0 4px" data-step="{i}">{i:>3}  {html.escape(step.text())}</div>')
        loops = f"{program.loops} loop{'s' if program.loops > 1 else ''}"
        return (
            f'<div style="font-family:ui-monospace,Menlo,Consolas,monospace;font-size:11.5px;white-space:pre;'
            f'max-height:260px;overflow-y:auto;border:1px solid #ddd;border-radius:4px" data-program="{html.escape(name)}">'
            f"{''.join(rows) or '<i> (empty)</i>'}</div><div style='font-size:11px;opacity:.7'>{loops}</div>"
        )

    def _update_plots(self) -> None:
        run: ProgramRun | None = self.controller.last_run()
        if run is None:
            return
        key = (id(run), len(run.log.t) // 250, run.done)  # a new run, a second more of it, its end
        if key == self._plotted_run:
            return
        self._plotted_run = key
        log = run.log.arrays()
        if log["t"].size < 2:
            return
        every = max(1, log["t"].size // 1500)  # at most about 1500 points a chart
        t = log["t"][::every]
        q = joints_to_display(log["q"][::every])
        qd = joints_to_display(log["qdot"][::every])
        charts = [
            ("Joint positions (deg, J3 mm)", [q[:, k] for k in range(4)], ("J1", "J2", "J3", "J4")),
            ("Joint speeds (deg/s, J3 mm/s)", [qd[:, k] for k in range(4)], ("J1", "J2", "J3", "J4")),
            ("Tool speed (mm/s)", [log["tool_speed"][::every] * 1000.0], ("tool",)),
            ("Tracking error (mm)", [log["error"][::every] * 1000.0], ("error",)),
        ]
        colors = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd")
        for i, (title, series, labels) in enumerate(charts):
            data = (t, *series)
            spec = (viser.uplot.Series(label="t (s)"),) + tuple(
                viser.uplot.Series(label=label, stroke=colors[k], width=1.5) for k, label in enumerate(labels)
            )
            if i < len(self.plots):
                self.plots[i].data = data
            else:
                with self._plots_tab:
                    self.plots.append(self.client.gui.add_uplot(
                        data, spec, title=title, aspect=1.6,
                        scales={"x": {"time": False}},  # seconds of the run, not dates
                    ))
        self.plots_note.content = (
            f"Last run: **{html.escape(run.plan.program.name)}**, {run.elapsed:.2f} s, largest "
            f"tracking error {run.log.max_error * 1000:.3f} mm."
        )

    # Helpers ----------------------------------------------------------------------------

    def _operator(self) -> bool:
        return self.seat.holder == self.who

    def _send(self, command) -> None:
        result = self.controller.send(command)
        if not result.accepted:
            self._tell(result.reason)

    def _try(self, change):
        try:
            return change() or True
        except TeachError as exc:
            self._tell(str(exc))
            self.controller.say(Level.WARNING, str(exc))
            return False

    def _tell(self, text: str) -> None:
        self.client.add_notification("Teach", text, auto_close_seconds=4.0, color="yellow")

    def _set(self, key: str, value, apply) -> None:
        if self._shown.get(key, object()) != value:
            self._shown[key] = value
            apply(value)


def _first_line(exc: Exception) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__

