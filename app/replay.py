"""Replay (SPEC §9): a program planned and checked before it moves, then run through the
controller's control loop, the same one that jogs.

``plan_program`` turns a program's steps into the planner's moves (MOVE p: to p's joints;
MOVES p: a straight line to p's pose; APPRO p, d: to p's joints with the quill d higher;
DEPART d: the quill d up from where it is) and plans every cycle's motion in one call, so that
every problem of every step is listed at once, by step. The gripper and delay steps sit between
motion segments (no segment blends across them). ``ProgramRun`` plays a plan: its clock runs
at the speed override, and pausing ramps that rate to zero so the arm slows down along its
path instead of stopping dead; a single step runs to the end of one step and pauses there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kinematics import Scara
from kinematics.control import Reference, unwrapped_pose
from kinematics.jacobian import tool_velocity
from kinematics.trajectory import JointBy, JointTo, LineTo, PlanningError, Trajectory, plan_path

from .messages import Level
from .motion import MotionStep, hold_reference, trajectory_reference
from .program import ApproStep, CloseStep, DelayStep, DepartStep, MoveStep, MovesStep, OpenStep, Point, Program, SpeedStep

PAUSE_RAMP = 0.3  # s for the playback rate to go from full to zero (or back)


@dataclass(frozen=True)
class ProgramProblem:
    step: int  # 0-based index of the step
    text: str  # the step as written
    reason: str

    def __str__(self) -> str:
        return f"step {self.step + 1} ({self.text}): {self.reason}"


class ProgramError(ValueError):
    def __init__(self, program: str, problems: list[ProgramProblem]) -> None:
        self.program = program
        self.problems = problems
        super().__init__(f"{program}: " + "; ".join(str(p) for p in problems))


@dataclass(frozen=True)
class Action:
    """A gripper or delay step, done after ``after_segment`` (-1: before any motion)."""

    step: int
    after_segment: int
    kind: str  # "open", "close" or "delay"
    seconds: float


@dataclass
class CyclePlan:
    trajectory: Trajectory
    segment_steps: np.ndarray  # the program step of each motion segment
    actions: list[Action]
    q_start: np.ndarray
    q_end: np.ndarray
    gripper_time: float

    @property
    def duration(self) -> float:
        waits = sum(a.seconds if a.kind == "delay" else self.gripper_time for a in self.actions)
        return self.trajectory.duration + waits


@dataclass
class ProgramPlan:
    program: Program
    first: CyclePlan
    repeat: CyclePlan | None  # the plan of cycles 2.. when they start elsewhere than cycle 1

    @property
    def loops(self) -> int:
        return self.program.loops

    def cycle(self, k: int) -> CyclePlan:
        """The plan of cycle ``k`` (1-based)."""
        return self.first if k == 1 or self.repeat is None else self.repeat

    @property
    def duration(self) -> float:
        """Planned time of all the cycles (s)."""
        later = (self.loops - 1) * self.cycle(2).duration if self.loops > 1 else 0.0
        return self.first.duration + later


def plan_program(
    arm: Scara,
    program: Program,
    points: dict[str, Point],
    q_start,
    *,
    gripper_time: float,
    min_sin_q2: float | None = None,
) -> ProgramPlan:
    """Plan and check every step of ``program`` from ``q_start``; raise ``ProgramError`` with
    every problem by step, or return the plan."""
    first = _plan_cycle(arm, program, points, np.asarray(q_start, dtype=np.float64), gripper_time, min_sin_q2)
    repeat = None
    if program.loops > 1 and not np.allclose(first.q_end, first.q_start, atol=1e-9):
        repeat = _plan_cycle(arm, program, points, first.q_end, gripper_time, min_sin_q2)
    return ProgramPlan(program=program, first=first, repeat=repeat)


def _plan_cycle(arm, program: Program, points, q_start, gripper_time, min_sin_q2) -> CyclePlan:
    moves, move_steps, problems = [], [], []
    actions_by_move: list[tuple[int, tuple[int, str, float]]] = []
    speed = 100.0
    for i, step in enumerate(program.steps):
        try:
            move = _move_of(step, points, speed)
        except KeyError as exc:
            problems.append(ProgramProblem(i, step.text(), str(exc.args[0])))
            continue
        if isinstance(step, SpeedStep):
            speed = step.percent
        elif isinstance(step, (OpenStep, CloseStep)):
            actions_by_move.append((len(moves), (i, "open" if isinstance(step, OpenStep) else "close", gripper_time)))
        elif isinstance(step, DelayStep):
            actions_by_move.append((len(moves), (i, "delay", step.seconds)))
        if move is not None:
            moves.append(move)
            move_steps.append(i)
    settings = {} if min_sin_q2 is None else {"min_sin_q2": min_sin_q2}
    try:
        trajectory = plan_path(arm, q_start, moves, **settings)
    except PlanningError as exc:
        for p in exc.problems:
            step = move_steps[p.segment] if p.segment is not None else 0
            problems.append(ProgramProblem(step, program.steps[step].text() if program.steps else "", p.reason))
        raise ProgramError(program.name, sorted(problems, key=lambda p: p.step)) from None
    if problems:
        raise ProgramError(program.name, sorted(problems, key=lambda p: p.step))
    segment_moves = trajectory.segment_moves
    segment_steps = np.array([move_steps[m] for m in segment_moves], dtype=int)
    actions = []
    for moves_before, (step, kind, seconds) in actions_by_move:
        # After the last segment that comes from a move before this action.
        after = int(np.searchsorted(segment_moves, moves_before, side="left")) - 1
        actions.append(Action(step=step, after_segment=after, kind=kind, seconds=seconds))
    return CyclePlan(trajectory, segment_steps, actions, q_start.copy(), trajectory.q_end, gripper_time)


def line_to_point(point: Point, speed: float = 100.0) -> LineTo:
    """MOVES to a taught point: its pose, with the yaw taken a whole number of turns from the
    stored one so that the line ends on the point's own q4 (the gripper turned as taught, not
    the other way round), in the point's LEFTY/RIGHTY."""
    joints = point.joints
    yaw_joints = joints[0] + joints[1] - joints[3]
    yaw = point.pose[3] + 2 * math.pi * round((yaw_joints - point.pose[3]) / (2 * math.pi))
    return LineTo((*point.pose[:3], yaw), config=point.config, speed=speed, exact_yaw=True)


def _move_of(step, points: dict[str, Point], speed: float):
    """The planner's move for a motion step (None for the others); KeyError for a missing point."""
    if isinstance(step, (MoveStep, MovesStep, ApproStep)):
        point = points.get(step.point)
        if point is None:
            raise KeyError(f"there is no point named {step.point!r}")
        joints = np.array(point.joints)
        if isinstance(step, MoveStep):
            return JointTo(joints, speed=speed)
        if isinstance(step, ApproStep):
            return JointTo(joints - (0.0, 0.0, step.distance, 0.0), speed=speed)  # along the tool axis
        return line_to_point(point, speed)
    if isinstance(step, DepartStep):
        return JointBy((0.0, 0.0, -step.distance, 0.0), speed=speed)
    return None


@dataclass
class RunLog:
    """Every control tick of a run: for the plots and the figures of ``run``."""

    t: list[float] = field(default_factory=list)
    q: list[np.ndarray] = field(default_factory=list)
    qdot: list[np.ndarray] = field(default_factory=list)
    tool_speed: list[float] = field(default_factory=list)
    error: list[float] = field(default_factory=list)
    step_starts: list[tuple[int, int, float]] = field(default_factory=list)  # (cycle, step, time)

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "t": np.array(self.t),
            "q": np.array(self.q).reshape(-1, 4),
            "qdot": np.array(self.qdot).reshape(-1, 4),
            "tool_speed": np.array(self.tool_speed),
            "error": np.array(self.error),
        }

    @property
    def max_error(self) -> float:
        return max(self.error, default=0.0)


@dataclass(frozen=True)
class Item:
    """One thing a cycle does: a motion segment of its trajectory, or an action."""

    step: int
    segment: int | None = None  # the trajectory segment, for a motion
    action: Action | None = None
    duration: float = 0.0  # planned


def cycle_items(cycle: CyclePlan) -> list[Item]:
    traj = cycle.trajectory
    by_segment: dict[int, list[Action]] = {}
    for action in cycle.actions:
        by_segment.setdefault(action.after_segment, []).append(action)

    def actions(after: int) -> list[Item]:
        return [
            Item(step=a.step, action=a, duration=a.seconds if a.kind == "delay" else cycle.gripper_time)
            for a in by_segment.get(after, [])
        ]

    items = actions(-1)
    for k in range(traj.segment_count):
        items.append(Item(step=int(cycle.segment_steps[k]), segment=k, duration=float(traj.segment_durations[k])))
        items += actions(k)
    return items


class ProgramRun:
    """A program being played: the motion source the controller follows while it runs."""

    auto = True  # programs run at their planned speeds, not under the manual 250 mm/s cap

    def __init__(self, arm: Scara, plan: ProgramPlan, *, override: float = 1.0, single_step: bool = False) -> None:
        self.arm = arm
        self.plan = plan
        self.cycle = 1
        self.override = override
        self.rate = override
        self.target_rate = override
        self.paused = False
        self.single_step = single_step
        self.done = False
        self.log = RunLog()
        self.elapsed = 0.0  # run time, waits included
        self.q = np.array(plan.first.q_start)
        self._gripper: str | None = None
        self._held_at_boundary = False
        self._left = 0.0  # s still to wait in an action
        self._start_cycle()

    # What it is doing --------------------------------------------------------------------

    @property
    def step(self) -> int:
        return self._items[self._index].step if self._index < len(self._items) else self._last_step

    @property
    def progress(self) -> float:
        """Share of the whole run's planned time done, 0..1."""
        total = self.plan.duration
        if total <= 0.0:
            return 1.0
        done = sum(self.plan.cycle(k).duration for k in range(1, self.cycle))
        done += sum(item.duration for item in self._items[: self._index])
        if self._index < len(self._items):
            item = self._items[self._index]
            done += item.duration - self._left if item.action else self._traj_time - self._segment_start()
        return min(1.0, done / total)

    # Control -----------------------------------------------------------------------------

    def pause(self) -> None:
        self.paused = True
        self.target_rate = 0.0

    def resume(self, single_step: bool = False) -> None:
        self.paused = False
        self.single_step = single_step
        self.target_rate = self.override
        if self._held_at_boundary:
            self._held_at_boundary = False
            self.rate = self.override
            self._begin_item()

    def set_override(self, override: float) -> None:
        self.override = override
        if not self.paused:
            self.target_rate = override

    # One tick ----------------------------------------------------------------------------

    def advance(self, dt: float, now: float, speed: float) -> MotionStep:
        messages: list[tuple[Level, str]] = []
        if self._held_at_boundary or self.done:
            return self._result(hold_reference(self.q), messages)
        previous_rate = self.rate
        if self.rate < self.target_rate:
            self.rate = min(self.target_rate, self.rate + dt / PAUSE_RAMP)
        elif self.rate > self.target_rate:
            self.rate = max(self.target_rate, self.rate - dt / PAUSE_RAMP)
        item = self._items[self._index]
        if item.action is not None:
            if not self.paused:
                self.elapsed += dt
                self._left -= dt
            reference = hold_reference(self.q)
            if self._left <= 0.0:
                self._finish_item(messages)
            return self._result(reference, messages)
        self.elapsed += dt
        if self.rate == 0.0 and self.target_rate == 0.0:
            return self._result(hold_reference(self.q), messages)  # paused and stopped: hold
        reference, t_next = self._segment_reference(dt, previous_rate)
        self._traj_time = t_next
        if t_next >= self._segment_end() - 1e-12:
            self.q = self._cycle.trajectory.joints(np.array([self._segment_end()]))[0]
            self._finish_item(messages)
        return self._result(reference, messages)

    def observe(self, q: np.ndarray, qdot: np.ndarray, reference: Reference) -> None:
        """The controller reports where the arm is after each tick: logged for the plots."""
        log = self.log
        log.t.append(self.elapsed)
        log.q.append(q.copy())
        log.qdot.append(qdot.copy())
        log.tool_speed.append(float(np.linalg.norm(tool_velocity(self.arm.params, q, qdot)[:3])))
        target = reference.position if reference.space == "pose" else unwrapped_pose(self.arm, reference.position)
        log.error.append(float(np.linalg.norm(target[:3] - unwrapped_pose(self.arm, q)[:3])))

    # Internals ---------------------------------------------------------------------------

    def _segment_reference(self, dt: float, previous_rate: float):
        t = self._traj_time
        t_next = min(t + self.rate * dt, self._segment_end())
        rate_dot = (self.rate - previous_rate) / dt
        reference = trajectory_reference(self._cycle.trajectory, t, (t + t_next) / 2, self.rate, rate_dot)
        self.q = reference.joints if reference.space == "pose" else reference.position
        return reference, t_next

    def _start_cycle(self) -> None:
        self._cycle = self.plan.cycle(self.cycle)
        self._items = cycle_items(self._cycle)
        self._index = 0
        self._traj_time = 0.0
        self._last_step = self._items[-1].step if self._items else 0
        if self._items:
            self._begin_item()
        else:
            self.done = self.cycle >= self.plan.loops

    def _begin_item(self) -> None:
        item = self._items[self._index]
        self.log.step_starts.append((self.cycle, item.step, self.elapsed))
        if item.action is not None:
            self._left = item.duration
            if item.action.kind in ("open", "close"):
                self._gripper = item.action.kind
        else:
            self._traj_time = self._segment_start()

    def _finish_item(self, messages) -> None:
        finished = self._items[self._index].step
        self._index += 1
        if self._index >= len(self._items):
            if self.cycle >= self.plan.loops:
                self.done = True
                return
            self.cycle += 1
            messages.append((Level.INFO, f"{self.plan.program.name}: cycle {self.cycle} of {self.plan.loops}"))
            self._start_cycle()
            return
        if self.single_step and self._items[self._index].step != finished:
            self._held_at_boundary = True  # one step done: wait for the next "step" or "resume"
            self.paused = True
            self.rate = self.target_rate = 0.0
            return
        self._begin_item()

    def _segment_start(self) -> float:
        k = self._items[self._index].segment
        return float(self._cycle.trajectory.segment_starts[k])

    def _segment_end(self) -> float:
        k = self._items[self._index].segment
        traj = self._cycle.trajectory
        return float(traj.segment_starts[k] + traj.segment_durations[k])

    def _result(self, reference: Reference, messages) -> MotionStep:
        step = MotionStep(reference, messages=messages, gripper=self._gripper)
        self._gripper = None
        if self.done:
            step.hold_at = self.q.copy()
            step.messages.append((Level.INFO, (
                f"{self.plan.program.name} done in {self.elapsed:.2f} s; largest tracking error "
                f"{self.log.max_error * 1000:.3f} mm"
            )))
        return step
