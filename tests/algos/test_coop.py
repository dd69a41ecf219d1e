"""PPO+DDPG cooperation: which actor is copied into which, when, and what stays put."""

from __future__ import annotations

import pytest
import torch

from hindsight.algos import common
from hindsight.algos.coop import Coop
from hindsight.algos.factory import build_learner, replay_learner, rollout_learner
from hindsight.config import TrainConfig, replace
from tests.helpers import BOX_INFO as INFO
from tests.helpers import flat, random_batch


def coop(**overrides) -> Coop:
    config = replace(
        TrainConfig(algo="coop"),
        {"ddpg.hidden_sizes": [8], "ppo.hidden_sizes": [8], **overrides},
    )
    learner = build_learner(config, INFO)
    assert isinstance(learner, Coop)
    return learner


def scramble(module: torch.nn.Module, seed: int) -> None:
    """Give a module its own random weights, so copies are visible."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in module.parameters():
            p.copy_(torch.randn(p.shape, generator=generator))


@pytest.mark.slow
def test_v1_ppo_explores_from_ddpg_every_round_and_ddpg_takes_ppo_every_second_round():
    learner = coop()
    ddpg, ppo = learner.ddpg, learner.ppo
    scramble(ddpg.actor, 1)
    learner.before_round()  # round 0: PPO's mean <- DDPG's actor
    assert torch.equal(flat(ppo.net.mean), flat(ddpg.actor))
    scramble(ppo.net.mean, 2)  # PPO learns in round 0
    ppo_after_round_0, target = flat(ppo.net.mean), flat(ddpg.actor_target)
    learner.after_round()  # 1 round done: not DDPG's turn
    assert not torch.equal(flat(ddpg.actor), ppo_after_round_0)
    learner.before_round()  # round 1: PPO restarts from DDPG's actor
    assert torch.equal(flat(ppo.net.mean), flat(ddpg.actor))
    scramble(ppo.net.mean, 3)
    learned = flat(ppo.net.mean)
    learner.after_round()  # 2 rounds done: DDPG's online actor <- PPO's mean
    assert torch.equal(flat(ddpg.actor), learned)
    assert torch.equal(flat(ddpg.actor_target), target)  # targets follow their soft updates
    assert learner.metrics() == {
        "coop_rounds": 2,
        "coop_ppo_from_ddpg": 2,
        "coop_ddpg_from_ppo": 1,
        "coop_swaps": 0,
    }


def test_v1_periods_are_config_and_zero_turns_a_direction_off():
    learner = coop(**{"coop.ppo_from_ddpg_every": 0, "coop.ddpg_from_ppo_every": 1})
    scramble(learner.ddpg.actor, 1)
    ppo_before = flat(learner.ppo.net.mean)
    learner.before_round()
    assert torch.equal(flat(learner.ppo.net.mean), ppo_before)
    learner.after_round()
    assert torch.equal(flat(learner.ddpg.actor), ppo_before)


def test_v2_swaps_the_actors_every_second_round_with_their_adam_moments(rng):
    learner = coop(**{"coop.mode": "v2"})
    ddpg, ppo = learner.ddpg, learner.ppo
    ddpg.update(random_batch(rng))  # both optimisers get moments
    scramble(ppo.net.mean, 2)
    learner.before_round()  # v2 copies nothing before a round
    learner.after_round()
    ddpg_actor, ppo_mean = flat(ddpg.actor), flat(ppo.net.mean)
    first = next(ddpg.actor.parameters())
    ddpg_moment = ddpg.actor_optim.state[first]["exp_avg"].clone()
    log_std, value = flat_param(ppo.net.log_std), flat(ppo.value)
    learner.after_round()  # 2 rounds: swap
    assert torch.equal(flat(ddpg.actor), ppo_mean)
    assert torch.equal(flat(ddpg.actor_target), ppo_mean)  # the full actor: target too
    assert torch.equal(flat(ppo.net.mean), ddpg_actor)
    ppo_first = next(ppo.net.mean.parameters())
    assert torch.equal(ppo.optim.state[ppo_first]["exp_avg"], ddpg_moment)
    assert first not in ddpg.actor_optim.state  # PPO's mean had no moments yet
    assert torch.equal(flat_param(ppo.net.log_std), log_std) and torch.equal(flat(ppo.value), value)
    assert learner.metrics()["coop_swaps"] == 1


def flat_param(p: torch.Tensor) -> torch.Tensor:
    return p.detach().clone().flatten()


def test_coop_is_ddpg_to_the_replay_and_its_state_keeps_the_sync_clock(rng):
    learner = coop()
    assert learner.policy() is learner.ddpg.policy()
    assert learner.encoder is learner.ppo.encoder  # one normaliser for both actors
    assert replay_learner(learner) is learner.ddpg and rollout_learner(learner) is learner.ppo
    assert "critic_loss" in replay_learner(learner).update(random_batch(rng))
    learner.after_round()
    other = coop()
    other.load_state_dict(learner.state_dict())
    assert other.rounds == 1 and torch.equal(flat(other.ppo.net.mean), flat(learner.ppo.net.mean))


def test_coop_needs_actors_of_one_shape_and_mode_specific_fields():
    with pytest.raises(
        ValueError, match="learner.ppo.hidden_sizes equal to learner.ddpg.hidden_sizes"
    ):
        coop(**{"ppo.hidden_sizes": [16]})
    with pytest.raises(ValueError, match="learner.swap_every does nothing in coop mode v1"):
        coop(**{"coop.swap_every": 3})
    with pytest.raises(ValueError, match="learner.ddpg_from_ppo_every must be >= 0"):
        coop(**{"coop.ddpg_from_ppo_every": -1})
    with pytest.raises(
        ValueError, match="ppo.lr names the ppo section, but a run carries only its own"
    ):
        replace(TrainConfig(algo="ddpg"), {"ppo.lr": 1e-3})
    with pytest.raises(ValueError, match="coop.mode names the coop section"):
        replace(TrainConfig(algo="ppo"), {"coop.mode": "v2"})


def test_coop_reports_ddpg_s_precision_so_its_start_up_line_can_name_bf16(monkeypatch):
    monkeypatch.setattr(common, "cpu_has_bf16", lambda: True)
    learner = coop(precision="bf16")
    assert learner.precision == learner.ddpg.precision == "bf16"
    assert learner.ppo.precision == "fp32"
