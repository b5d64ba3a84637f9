"""A scripted teleoperator: moves the gripper through Cartesian waypoints (pointing down)
by IK, with smooth minimum-jerk joint motion and human-like imprecision, watching the scene
the way an operator does (it reads object poses, not the task's success rule).

Every executed tick goes through `on_tick`, so the same run can be recorded as a
demonstration; gripper open/close transitions are kept as the keyframes that segment an
episode into subgoals (App. B.0.2).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from sim.core.kinematics import ArmIK, down_orientation
from sim.core.tasks.base import ManipulationTask, State

TickHook = Callable[[State, np.ndarray, State], None]
KeyframeHook = Callable[[State, str], None]


@dataclass(frozen=True)
class OperatorStyle:
    """How precise and how steady this operator is."""

    position_sigma: float = 0.0  # m, aim error on each placement waypoint
    speed_jitter: float = 0.0  # relative spread of segment durations
    pause_probability: float = 0.0  # chance of a short hesitation after a waypoint
    # Noise injected into the executed joint targets (DART): a slowly varying offset with
    # this stationary std (rad). The recorded action stays the operator's intent, so a
    # demonstration shows how to come back from being off the path, which a policy cloned
    # from clean runs never sees. 0: clean.
    action_noise: float = 0.0
    noise_correlation: float = 0.9  # per tick (about 10 ticks, half a second)

    @classmethod
    def human(cls) -> OperatorStyle:
        return cls(position_sigma=0.0012, speed_jitter=0.25, pause_probability=0.15)


@dataclass
class GripperEvent:
    tick: int
    closed: bool


@dataclass
class Subgoal:
    """One edge of the demonstration: `label` (e.g. `grasp(small charger)`) from `start` to
    the next subgoal's start (ticks)."""

    label: str
    start: int


@dataclass
class Teleoperator:
    task: ManipulationTask
    state: State
    rng: np.random.Generator
    style: OperatorStyle = field(default_factory=OperatorStyle)
    on_tick: TickHook | None = None
    yaw: float = 0.0
    events: list[GripperEvent] = field(default_factory=list)
    subgoals: list[Subgoal] = field(default_factory=list)
    on_keyframe: KeyframeHook | None = None

    def __post_init__(self) -> None:
        self.ik = ArmIK(self.state.model, self.task.binding(self.state.model))
        self.q = self.state.arm_target.copy()
        self.grip_cmd = self.state.gripper
        self.noise = np.zeros(len(self.q))

    @property
    def done(self) -> bool:
        return self.state.outcome.done

    def pose(self, body: str) -> np.ndarray:
        return self.state.data.xpos[self.state.model.body(body).id].copy()

    def eef(self) -> np.ndarray:
        binding = self.task.binding(self.state.model)
        return self.state.data.site_xpos[binding.eef_site].copy()

    def _tick(self, action: np.ndarray) -> None:
        before = self.state
        executed = action
        if self.style.action_noise:
            rho = self.style.noise_correlation
            kick = self.rng.normal(0.0, self.style.action_noise * np.sqrt(1 - rho**2), len(self.q))
            self.noise = rho * self.noise + kick
            executed = action.copy()
            executed[: len(self.q)] += self.noise
        self.state = self.task.step(self.state, executed)
        if self.on_tick is not None:
            self.on_tick(before, action, self.state)  # the intent, not the perturbed command

    def begin(self, label: str) -> None:
        """Start a subgoal edge; its start state is a keyframe (a scene-graph node)."""
        self.subgoals.append(Subgoal(label, self.state.tick))
        if self.on_keyframe is not None:
            self.on_keyframe(self.state, label)

    def move(
        self, position: Sequence[float] | np.ndarray, ticks: int = 30, aim_noise: bool = False
    ) -> bool:
        """Go to `position` (gripper unchanged); False once the episode has ended."""
        target = np.asarray(position, dtype=float).copy()
        if aim_noise and self.style.position_sigma:
            target[:2] += self.rng.normal(0.0, self.style.position_sigma, size=2)
        goal, _ = self.ik.solve(self.q, target, down_orientation(self.yaw))
        n = max(4, round(ticks * (1 + self.rng.uniform(-1, 1) * self.style.speed_jitter)))
        start = self.q.copy()
        for i in range(1, n + 1):
            s = i / n
            blend = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum jerk
            self._tick(np.append(start + (goal - start) * blend, self.grip_cmd))
            if self.done:
                return False
        self.q = goal
        if self.rng.random() < self.style.pause_probability:
            return self.wait(int(self.rng.integers(2, 8)))
        return True

    def grip(self, closed: bool, ticks: int = 12) -> bool:
        self.grip_cmd = 1.0 if closed else 0.0
        self.events.append(GripperEvent(self.state.tick, closed))
        return self.wait(ticks)

    def wait(self, ticks: int) -> bool:
        for _ in range(ticks):
            self._tick(np.append(self.q, self.grip_cmd))
            if self.done:
                return False
        return True
