"""What every learner is made of: the setup it is handed, the state it saves, its targets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from hindsight.algos.common import adam, mlp
from hindsight.algos.encoder import InputEncoder
from hindsight.algos.factory import build_learner
from hindsight.algos.learner import LearnerSetup, SoftTargets
from hindsight.algos.ppo import PPO
from hindsight.algos.sac import SAC
from hindsight.algos.td3 import TD3
from hindsight.config import PPOConfig, SACConfig, TD3Config, TrainConfig, replace
from tests.helpers import BOX_INFO, flat

DISCRETE_INFO = dataclasses.replace(
    BOX_INFO, action_dim=1, action_low=np.zeros(1), action_high=np.full(1, 2.0), discrete_actions=3
)

SAVED = {
    "ddpg": ["actor", "critic", "actor_target", "critic_target", "actor_optim", "critic_optim"],
    "td3": ["actor", "critics", "actor_target", "critics_target", "actor_optim", "critic_optim"],
    "sac": ["actor", "critics", "critics_target", "actor_optim", "critic_optim", "alpha_optim"],
    "dqn": ["q", "q_target", "optim"],
    "gcsl": ["net", "optim"],
    "ppo": ["net", "value", "optim"],
}
ENCODER_AND_MORE = {
    "ddpg": ["normalizer"],
    "td3": ["normalizer", "steps"],
    "sac": ["normalizer", "log_alpha"],
    "dqn": ["normalizer"],
    "gcsl": ["encoder"],
    "ppo": ["encoder"],
}


@pytest.mark.parametrize("algo", sorted(SAVED))
def test_a_learner_saves_its_parts_under_the_names_older_checkpoints_hold(algo):
    info = DISCRETE_INFO if algo == "dqn" else BOX_INFO
    state = build_learner(TrainConfig(algo=algo), info).state_dict()
    assert list(state) == SAVED[algo] + ENCODER_AND_MORE[algo]
    assert set(state[ENCODER_AND_MORE[algo][0]]) == {"obs", "goal"}  # the normaliser's sums


@pytest.mark.parametrize("algo", sorted(SAVED))
def test_every_adam_of_a_cpu_learner_steps_with_the_fused_kernel(algo):
    info = DISCRETE_INFO if algo == "dqn" else BOX_INFO
    learner = build_learner(TrainConfig(algo=algo), info)
    optims = [o for o in vars(learner).values() if isinstance(o, torch.optim.Adam)]
    assert optims and all(o.param_groups[0]["fused"] for o in optims)


def test_a_resumed_adam_keeps_the_loop_its_checkpoint_was_saved_with():
    """Checkpoints from before the fused kernel continue bit for bit as they would have."""
    param = torch.nn.Parameter(torch.ones(4))
    saved = torch.optim.Adam([param], lr=1e-3)  # the for-loop step
    param.grad = torch.ones(4)
    saved.step()
    resumed = adam([torch.nn.Parameter(torch.ones(4))], lr=1e-3)
    assert resumed.param_groups[0]["fused"]
    resumed.load_state_dict(saved.state_dict())
    assert not resumed.param_groups[0]["fused"]


def test_coop_saves_both_learners_and_its_sync_clock():
    config = replace(TrainConfig(algo="coop"), {"ddpg.hidden_sizes": [8], "ppo.hidden_sizes": [8]})
    assert list(build_learner(config, BOX_INFO).state_dict()) == ["ddpg", "ppo", "rounds", "syncs"]


def test_a_soft_target_starts_as_a_copy_and_trails_its_module_by_tau():
    online = mlp(3, (4,), 2)
    targets = SoftTargets(0.25)
    target = targets.follow(online)
    assert target is not online and torch.equal(flat(target), flat(online))
    before = flat(target)
    with torch.no_grad():
        for p in online.parameters():
            p.add_(1.0)
    targets.update()
    torch.testing.assert_close(flat(target), 0.75 * before + 0.25 * flat(online))


@pytest.mark.parametrize(
    ("cls", "config"), [(TD3, TD3Config()), (SAC, SACConfig()), (PPO, PPOConfig())]
)
def test_a_learner_of_tanh_actions_refuses_a_discrete_action_space(cls, config):
    setup = LearnerSetup(DISCRETE_INFO, InputEncoder(DISCRETE_INFO.obs_dim, BOX_INFO.goal_dim))
    with pytest.raises(ValueError, match=r"needs a continuous \(Box\) action space; use --algo"):
        cls(config, setup)
