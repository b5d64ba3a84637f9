"""The closed-loop executor on a scripted link and a scripted policy (unit tests of the
executor alone; the integration tests run it on the real simulator and trained policy)."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

import numpy as np

from services.controller.engine.camera import EdgeGeometry
from services.controller.engine.checkpoint import ChunkPrediction
from services.controller.engine.executor import (
    ExecutionOptions,
    Executor,
    LinkObservation,
    PlanStep,
)
from services.controller.engine.features import Condition, RobotState


@dataclass
class ScriptedLink:
    """Each executed action advances one tick; `success_at` ends the episode."""

    success_at: int | None = None
    fail_after: int | None = None
    tick: int = 0
    holds: int = 0
    sent: list[int] = field(default_factory=list)

    def _obs(self) -> LinkObservation:
        status = (
            "success" if self.success_at is not None and self.tick >= self.success_at else "running"
        )
        return LinkObservation(RobotState(np.zeros(7), 0.0, 0.0, []), self.tick, status)

    async def observe(self) -> LinkObservation:
        return self._obs()

    async def scene(self) -> str:
        return "gripper open at (1, 1)"

    async def act(self, actions: np.ndarray) -> LinkObservation:
        if self.fail_after is not None and self.tick >= self.fail_after:
            raise ConnectionError("the session is gone")
        self.tick += len(actions)
        self.sent.append(len(actions))
        return self._obs()

    async def hold(self) -> None:
        self.holds += 1


class ScriptedPolicy:
    """Done after `done_after` ticks of an edge; variance as given."""

    horizon = 16
    uncertainty_threshold = 0.5

    def __init__(self, done_after: int, variance: float = 0.0) -> None:
        self.done_after = done_after
        self.variance = variance
        self.edge_start: dict[str, int] = {}
        self.link: ScriptedLink | None = None

    def edge_geometry(self, condition: Condition, state: RobotState) -> EdgeGeometry:
        return EdgeGeometry()

    def predict(self, state: RobotState, condition: Condition, **_: object) -> ChunkPrediction:
        assert self.link is not None
        self.edge_start.setdefault(condition.edge, self.link.tick)
        return ChunkPrediction(np.zeros((16, 8)), np.zeros((2, 16, 8)), 0.0, self.variance)

    def done_probability(self, state: RobotState, condition: Condition) -> float:
        assert self.link is not None
        start = self.edge_start.setdefault(condition.edge, self.link.tick)
        return 1.0 if self.link.tick - start >= self.done_after else 0.0


def _run(policy: ScriptedPolicy, link: ScriptedLink, steps: list[PlanStep], **options: object):
    policy.link = link
    events: list[dict] = []

    async def sink(event: dict) -> None:
        events.append(event)

    replanned: list[int] = []

    async def replanner(k: int, scene: str) -> list[PlanStep] | None:
        replanned.append(k)
        return [PlanStep("other(b)", "")]

    executor = Executor(policy, link, ExecutionOptions(**options), sink, replanner)  # type: ignore[arg-type]
    report = asyncio.run(executor.run("do it", steps))
    return report, events, replanned


STEPS = [PlanStep("grasp(a)", ""), PlanStep("place(a, b)", "")]


def test_edges_advance_on_p_done_and_the_arm_is_held_at_the_end() -> None:
    link = ScriptedLink()
    report, events, _ = _run(ScriptedPolicy(done_after=16), link, STEPS)
    assert report.status == "completed" and report.edges_done == ["grasp(a)", "place(a, b)"]
    assert [e["type"] for e in events].count("edge_done") == 2
    assert events[-1]["type"] == "finished" and link.holds >= 1
    assert set(link.sent[:4]) == {8}  # execute_steps of each chunk


def test_p_done_is_not_accepted_before_min_edge_ticks() -> None:
    link = ScriptedLink()
    report, events, _ = _run(ScriptedPolicy(done_after=8), link, STEPS, min_edge_ticks=40)
    done_ticks = [e["tick"] for e in events if e["type"] == "chunk" and e["p_done"] == 1.0]
    assert report.edges_done == ["grasp(a)", "place(a, b)"]
    assert len(done_ticks) > 2  # the head said done, and was not yet believed
    starts = [e for e in events if e["type"] in {"edge_started", "edge_done"}]
    assert [e["type"] for e in starts] == ["edge_started", "edge_done"] * 2
    assert link.tick >= 80  # each edge ran its 40 ticks


def test_a_done_the_scene_does_not_bear_out_is_not_accepted() -> None:
    grasp = [PlanStep("grasp(a)", "gripper closed at (1, 1)\ngripper grasped a")]
    link = ScriptedLink()  # its scene never shows `gripper grasped a`
    report, events, _ = _run(ScriptedPolicy(done_after=8), link, grasp, max_edge_ticks=40)
    assert report.status == "stalled" and report.edges_done == []
    assert report.unverified_dones >= 3 and events[-1]["unverified_dones"] >= 3
    unchecked, _, _ = _run(
        ScriptedPolicy(done_after=8), ScriptedLink(), grasp, max_edge_ticks=40, verify_done=False
    )
    assert unchecked.status == "completed" and unchecked.edges_done == ["grasp(a)"]


def test_the_episode_ending_stops_the_execution_with_its_outcome() -> None:
    report, _, _ = _run(ScriptedPolicy(done_after=10_000), ScriptedLink(success_at=24), STEPS)
    assert report.status == "success" and report.outcome == "success"


def test_an_edge_that_is_never_done_stalls_with_the_arm_held() -> None:
    link = ScriptedLink()
    report, _, _ = _run(ScriptedPolicy(done_after=10_000), link, STEPS, max_edge_ticks=40)
    assert report.status == "stalled" and "grasp(a)" in report.reason and link.holds == 1


def test_a_link_failure_ends_in_a_reported_error_not_a_hang() -> None:
    link = ScriptedLink(fail_after=16)
    report, events, _ = _run(ScriptedPolicy(done_after=10_000), link, STEPS)
    assert report.status == "error" and "session is gone" in report.reason
    assert events[-1]["type"] == "finished"


def test_high_variance_switches_to_the_next_best_branch() -> None:
    link = ScriptedLink()
    report, events, replanned = _run(
        ScriptedPolicy(done_after=40, variance=1.0), link, STEPS, replan=True, max_replans=1
    )
    assert replanned == [0]
    assert any(e["type"] == "replanned" for e in events)
    assert report.edges_done == ["other(b)"] and report.replans == 1


def test_abort_holds_the_arm() -> None:
    link = ScriptedLink()
    policy = ScriptedPolicy(done_after=10_000)
    policy.link = link
    executor = Executor(policy, link, ExecutionOptions())  # type: ignore[arg-type]
    executor.abort()
    report = asyncio.run(executor.run("do it", STEPS))
    assert report.status == "aborted" and link.holds == 1


def _untrained_policy() -> object:
    import torch

    from services.controller.engine.checkpoint import LoadedPolicy
    from services.controller.engine.features import FeatureSpec
    from services.controller.engine.policy import (
        ActionNormalizer,
        FlowMatchingPolicy,
        PolicyConfig,
    )

    spec = FeatureSpec(eef_relative=False)
    torch.manual_seed(0)
    config = PolicyConfig(spec.state_dim, spec.condition_dim, hidden_dim=32, context_dim=16)
    dim = spec.state_dim
    normalizer = ActionNormalizer(np.ones(7), np.zeros(dim), np.ones(dim))
    return LoadedPolicy(FlowMatchingPolicy(config), normalizer, spec, {})


class RecordingLink(ScriptedLink):
    def __init__(self) -> None:
        super().__init__()
        self.actions: list[np.ndarray] = []

    async def act(self, actions: np.ndarray) -> LinkObservation:
        self.actions.append(np.array(actions))
        return await super().act(actions)


def _sent_actions(policy: object, **options: object) -> np.ndarray:
    link = RecordingLink()
    opts = ExecutionOptions(max_edge_ticks=24, verify_done=False, settle_ticks=0, **options)  # type: ignore[arg-type]
    executor = Executor(policy, link, opts)  # type: ignore[arg-type]
    asyncio.run(executor.run("do it", [PlanStep("grasp(a)", "")]))
    return np.concatenate(link.actions)


def test_the_execution_seed_fixes_the_flows_start_noise() -> None:
    policy = _untrained_policy()
    same = _sent_actions(policy, seed=3), _sent_actions(policy, seed=3)
    assert np.array_equal(*same)
    assert not np.allclose(same[0][:, :7], _sent_actions(policy, seed=4)[:, :7])
    # noise_scale 0 starts every flow at the Gaussian's mean: no seed changes the run
    mode = _sent_actions(policy, seed=3, noise_scale=0.0)
    assert np.array_equal(mode, _sent_actions(policy, seed=4, noise_scale=0.0))


def test_the_api_and_the_executor_default_to_the_same_start_noise() -> None:
    from services.controller.engine.checkpoint import NOISE_SCALE
    from shared.models.controller import ExecutionOptionsIn

    assert ExecutionOptionsIn().noise_scale == ExecutionOptions().noise_scale == NOISE_SCALE
