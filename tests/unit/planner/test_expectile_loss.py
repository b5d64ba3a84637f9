"""Expectile loss (App. B, Eq. B.5), first-exit targets (section 3.4.3) and the EMA target."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from services.planner.engine.data.dataset import transitions_from_rows
from services.planner.engine.training.expectile_loss import (
    ema_update,
    expectile_loss,
    first_exit_targets,
)
from tests.unit.planner import synthetic


def test_overestimation_costs_tau_e_and_underestimation_one_minus_tau_e() -> None:
    target = torch.tensor([0.5])
    over = expectile_loss(torch.tensor([0.8]), target, tau_e=0.7)
    under = expectile_loss(torch.tensor([0.2]), target, tau_e=0.7)
    assert over.item() == pytest.approx(0.7 * 0.09)
    assert under.item() == pytest.approx(0.3 * 0.09)
    assert over > under  # the default is pessimistic: it discourages overestimation


def test_default_equals_appendix_b_rho_at_a_pessimistic_level() -> None:
    v, y = torch.rand(64), torch.rand(64)

    def rho(u: torch.Tensor, tau: float) -> torch.Tensor:  # Eq. B.5 on u = y - V
        return ((tau - (u < 0).float()).abs() * u.square()).mean()

    assert expectile_loss(v, y).item() == pytest.approx(rho(y - v, 0.3).item())
    half_mse = 0.5 * (v - y).square().mean()
    assert expectile_loss(v, y, tau_e=0.5).item() == pytest.approx(half_mse.item())


def test_the_expectile_minimiser_sits_below_the_mean_for_the_default() -> None:
    y = torch.tensor([0.0, 0.0, 1.0, 1.0])
    grid = torch.linspace(0, 1, 1001)
    losses = torch.stack([expectile_loss(torch.full_like(y, g), y) for g in grid])
    assert grid[losses.argmin()].item() == pytest.approx(0.3, abs=1e-3)


def test_expectile_loss_rejects_levels_outside_the_unit_interval() -> None:
    with pytest.raises(ValueError, match="tau_e"):
        expectile_loss(torch.zeros(1), torch.zeros(1), tau_e=1.0)


def _episode(color: str) -> tuple[torch.Tensor, torch.Tensor]:
    steps = transitions_from_rows(synthetic.episode_rows(0, color))
    return (
        torch.tensor([t.reward for t in steps]),
        torch.tensor([float(t.terminal) for t in steps]),
    )


def test_first_exit_targets_of_a_three_step_success_and_failure() -> None:
    rewards = torch.tensor([0.0, 0.0, 1.0])
    terminals = torch.tensor([0.0, 0.0, 1.0])
    next_values = torch.tensor([0.6, 0.8, 0.4])  # V_target(n_1), V_target(n_2), ignored
    y = first_exit_targets(rewards, terminals, next_values, gamma=0.9)
    assert y.tolist() == pytest.approx([0.54, 0.72, 1.0])
    y = first_exit_targets(torch.zeros(3), terminals, next_values, gamma=0.9)
    assert y.tolist() == pytest.approx([0.54, 0.72, 0.0])


def test_rewards_and_terminal_flags_come_from_the_episode_outcome() -> None:
    rewards, terminals = _episode("red")
    assert rewards.tolist() == [0.0, 1.0] and terminals.tolist() == [0.0, 1.0]
    rewards, terminals = _episode("blue")
    assert rewards.tolist() == [0.0, 0.0] and terminals.tolist() == [0.0, 1.0]
    y = first_exit_targets(rewards, terminals, torch.tensor([0.5, 0.9]), gamma=1.0)
    assert y.tolist() == [0.5, 0.0]


def test_ema_update_moves_the_target_towards_the_online_network() -> None:
    online, target = nn.Linear(3, 1), nn.Linear(3, 1)
    nn.init.ones_(online.weight)
    nn.init.zeros_(target.weight)
    ema_update(target, online, decay=0.9)
    assert torch.allclose(target.weight, torch.full((1, 3), 0.1))
    ema_update(target, online, decay=1.0)
    assert torch.allclose(target.weight, torch.full((1, 3), 0.1))
    ema_update(target, online, decay=0.0)
    assert torch.equal(target.weight, online.weight)
