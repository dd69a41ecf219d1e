"""When the targets move: once per cycle (the paper), or every `target_update_interval` updates
of a cycle."""

from __future__ import annotations

import pytest

from hindsight.config import TrainConfig, replace
from hindsight.config.checks import ConfigError
from hindsight.training.parts import build_parts
from hindsight.training.runs import make_trainer

TINY = {
    "env_id": "tests.toy_envs:WidePointGoalEnv",
    "num_envs": 2,
    "updates_per_cycle": 7,
    "batch_size": 16,
    "progress": "none",
    "ddpg.hidden_sizes": [16],
}
COOP = {"ppo.hidden_sizes": [16], "ppo.minibatch_size": 16}


@pytest.mark.parametrize(
    ("algo", "interval", "expected"),
    [("ddpg", 0, 2), ("ddpg", 3, 4), ("ddpg", 1, 14), ("coop", 0, 2), ("coop", 5, 2)],
)
def test_targets_move_once_per_cycle_or_every_interval_updates(tmp_path, algo, interval, expected):
    config = replace(
        TrainConfig(),
        {
            **TINY,
            **(COOP if algo == "coop" else {}),
            "algo": algo,
            "target_update_interval": interval,
            "out": str(tmp_path),
        },
    )
    trainer = make_trainer(config, build_parts(config))
    assert trainer.learner is not None
    targets = trainer.learner.targets  # coop: its DDPG's
    assert targets is not None
    moves: list[int] = []
    inner = targets.update
    targets.update = lambda: (moves.append(trainer.counters.updates), inner())[1]  # type: ignore[method-assign, func-returns-value]
    trainer.cycle()
    trainer.cycle()
    assert len(moves) == expected
    if algo == "ddpg":  # counters.updates counts only these 2 x 7 updates
        per_cycle = [i for i in range(1, 8) if interval and i % interval == 0] or [7]
        assert moves == per_cycle + [7 + i for i in per_cycle]


def test_a_negative_interval_is_refused_with_the_rule():
    with pytest.raises(ConfigError, match="target_update_interval"):
        replace(TrainConfig(), {"target_update_interval": -1})
