"""What to demonstrate: every path (insertion order or strategy) on every seen config,
balanced, each episode with its own seed and one of four operators of differing precision
(App. B.0.2: four operators, all admissible orders and strategies covered)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from sim.core.scripted.drawer_packing import STRATEGIES
from sim.core.scripted.plug_insertion import insertion_orders
from sim.core.scripted.teleop import OperatorStyle
from sim.core.tasks import load_task
from sim.core.tasks.base import TaskConfig

# Aim error (m) of the four operators of each task: plug holes leave ~3 mm, drawers cm.
OPERATOR_SIGMAS = {
    "plug_insertion": (0.001, 0.002, 0.0028, 0.0035),
    "drawer_packing": (0.003, 0.006, 0.009, 0.012),
}
DEFAULT_EPISODES = {"plug_insertion": 450, "drawer_packing": 240}
TRAINING_SEED_BASE = 0  # evaluation episodes use seeds from EVALUATION_SEED_BASE up
NOISY_SEED_BASE = 500_000  # System 1's noise-injected demonstrations (generate --noisy)
NOISY_EPISODES = {"plug_insertion": 400, "drawer_packing": 200}
NOISY_ACTION_NOISE = 0.005  # rad: at 0.01 most plug insertions fail
EVALUATION_SEED_BASE = 1_000_000
# Episodes for choosing settings (search options, recipes) before an evaluation run: their
# own seed block, disjoint from training and from every evaluation cell's block (below 2M).
DEVELOPMENT_SEED_BASE = 3_000_000


@dataclass(frozen=True)
class DemoPlan:
    index: int
    task: str
    config: str
    path: tuple[str, ...]  # insertion order, or (strategy,)
    seed: int
    operator: int
    action_noise: float = 0.0  # rad: DART noise on the executed targets (System 1's extra data)

    def style(self) -> OperatorStyle:
        sigma = OPERATOR_SIGMAS[self.task][self.operator]
        return OperatorStyle(
            position_sigma=sigma,
            speed_jitter=0.25,
            pause_probability=0.1,
            action_noise=self.action_noise,
        )


def demonstration_paths(task: str) -> Callable[[TaskConfig], list[tuple[str, ...]]]:
    if task == "plug_insertion":
        return insertion_orders
    if task == "drawer_packing":
        return lambda config: [(s,) for s in STRATEGIES]
    raise KeyError(
        f"no demonstration scripts for task {task!r}; known: plug_insertion, drawer_packing"
    )


def plan_demos(
    task: str,
    episodes: int | None = None,
    seed_base: int = TRAINING_SEED_BASE,
    split: str = "seen",
    action_noise: float = 0.0,
) -> list[DemoPlan]:
    paths_of = demonstration_paths(task)
    configs = [c for c in load_task(task).configs().values() if c.split == split]
    cells = [(c.name, p) for c in configs for p in paths_of(c)]
    total = episodes or DEFAULT_EPISODES[task]
    plans = []
    for i in range(total):
        config, path = cells[i % len(cells)]  # round robin: every path gets its share
        plans.append(
            DemoPlan(i, task, config, path, seed_base + i, i % 4, action_noise=action_noise)
        )
    return plans
