"""Does a change keep behaviour? A hash of what each of a list of configs does.

For every config: three minibatches sampled after two collected cycles (`sample`), four
learner updates on them and the learner's state after (`update`), and a short run from
start to checkpoint (`run`: progress.csv without its clock columns, the checkpoint's
learner state, env.json). The config itself is not hashed, so a change of the config's
shape keeps the fingerprint; anything the run does differently changes it.

    python -m benchmarks.fingerprint --out benchmarks/results/fingerprint.json
    python -m benchmarks.fingerprint --check benchmarks/results/fingerprint.json
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hindsight.config import TrainConfig, replace
from hindsight.runio.checkpoint import load_checkpoint
from hindsight.training.parts import build_parts
from hindsight.training.runs import make_trainer, train

REACH = {"env_id": "FetchReach-v4", "horizon": 10}
BITS = {"env_id": "BitFlipping-v0", "env_kwargs": {"n_bits": 6}}
BASE = {
    "num_envs": 2,
    "total_steps": 80,
    "cycles_per_epoch": 2,
    "updates_per_cycle": 3,
    "batch_size": 32,
    "buffer_size": 2000,
    "eval_episodes": 2,
    "progress": "none",
    "torch_threads": 1,
}
SMALL = [32, 32]

CONFIGS: dict[str, dict[str, Any]] = {
    "ddpg": {**REACH, "algo": "ddpg", "learner.hidden_sizes": SMALL},
    "ddpg-final": {**REACH, "algo": "ddpg", "her.strategy": "final"},
    "ddpg-episode": {**REACH, "algo": "ddpg", "her.strategy": "episode"},
    "ddpg-random": {**REACH, "algo": "ddpg", "her.strategy": "random"},
    "ddpg-none": {**REACH, "algo": "ddpg", "her.strategy": "none"},
    "ddpg-actual": {**REACH, "algo": "ddpg", "her.actual_share": 0.5},
    "ddpg-tau-ln": {**REACH, "algo": "ddpg", "learner.tau": 0.2, "learner.layer_norm": True},
    "ddpg-noclip": {**REACH, "algo": "ddpg", "learner.clip_target": False, "learner.gamma": 0.9},
    "ddpg-nstep": {**REACH, "algo": "ddpg", "replay.n_step": 3},
    "ddpg-floating": {
        **REACH,
        "algo": "ddpg",
        "replay.n_step": 3,
        "replay.n_step_mode": "floating",
    },
    "ddpg-lambda": {**REACH, "algo": "ddpg", "replay.n_step": 3, "replay.n_step_mode": "lambda"},
    "ddpg-nstep-real": {**REACH, "algo": "ddpg", "replay.n_step": 2, "replay.n_step_goals": "real"},
    "ddpg-hermax": {**REACH, "algo": "ddpg", "her.max_ratio": 0.5},
    "ddpg-movement": {**REACH, "algo": "ddpg", "replay.n_step": 3, "replay.movement_share": 0.5},
    "ddpg-prioritized": {
        **REACH,
        "algo": "ddpg",
        "replay.prioritized": True,
        "replay.priority_beta_final": 1.0,
    },
    "ddpg-fresh": {**REACH, "algo": "ddpg", "replay.fresh_frac": 0.25},
    "ddpg-perdim": {**REACH, "algo": "ddpg", "replay.reward_mode": "per_dimension"},
    "ddpg-shaped": {
        **REACH,
        "algo": "ddpg",
        "reward.kind": "shaped",
        "reward.shaped_lambda": 1.0,
        "reward_range": [-2, 2],
    },
    "ddpg-count": {**REACH, "algo": "ddpg", "reward.count_bonus": 0.1},
    "ddpg-stack": {**REACH, "algo": "ddpg", "encoder.stack": 2},
    "ddpg-gru": {**REACH, "algo": "ddpg", "encoder.kind": "gru", "encoder.gru_hidden": 8},
    "ddpg-ou": {**REACH, "algo": "ddpg", "exploration.kind": "ou"},
    "ddpg-noisy": {**REACH, "algo": "ddpg", "exploration.kind": "noisy"},
    "ddpg-interval": {**REACH, "algo": "ddpg", "target_update_interval": 1},
    "ddpg-ratio": {
        **REACH,
        "algo": "ddpg",
        "updates_per_cycle": None,
        "updates_per_step": 0.15,
        "episodes_per_cycle": 2,
    },
    "ddpg-normalizer": {**REACH, "algo": "ddpg", "normalizer.clip": 3.0, "normalizer.eps": 0.1},
    "td3": {**REACH, "algo": "td3", "learner.hidden_sizes": SMALL},
    "td3-ou": {**REACH, "algo": "td3", "exploration.kind": "ou", "learner.policy_delay": 1},
    "sac": {**REACH, "algo": "sac", "learner.hidden_sizes": SMALL},
    "sac-alpha": {
        **REACH,
        "algo": "sac",
        "learner.init_alpha": 0.3,
        "learner.target_entropy": -1.0,
    },
    "auto-box": {**REACH, "algo": "auto"},
    "gcsl-box": {**REACH, "algo": "gcsl", "learner.hidden_sizes": SMALL},
    "ppo": {**REACH, "algo": "ppo", "learner.hidden_sizes": SMALL, "learner.minibatch_size": 8},
    "ppo-gae": {**REACH, "algo": "ppo", "learner.gae_lambda": 0.5, "learner.ent_coef": 0.01},
    "coop-v1": {
        **REACH,
        "algo": "coop",
        "learner.ddpg.hidden_sizes": SMALL,
        "learner.ppo.hidden_sizes": SMALL,
        "learner.ddpg_act_every": 1,
    },
    "coop-v2": {
        **REACH,
        "algo": "coop",
        "learner.ddpg.hidden_sizes": SMALL,
        "learner.ppo.hidden_sizes": SMALL,
        "learner.mode": "v2",
        "learner.swap_every": 1,
    },
    "dqn": {**BITS, "algo": "dqn", "learner.hidden_sizes": SMALL},
    "dqn-huber": {**BITS, "algo": "dqn", "learner.loss": "huber", "learner.double": False},
    "dqn-tau": {**BITS, "algo": "dqn", "learner.tau": 0.5, "learner.epsilon_decay_steps": 20},
    "dqn-prioritized": {**BITS, "algo": "dqn", "replay.prioritized": True},
    "dqn-stack": {**BITS, "algo": "dqn", "encoder.stack": 3, "replay.n_step": 2},
    "auto-discrete": {**BITS, "algo": "auto"},
    "gcsl-discrete": {**BITS, "algo": "gcsl"},
    "bitflip-terminate": {**BITS, "algo": "dqn", "terminate_on_success": True},
}
"""Name -> overrides on BASE."""


def config_of(overrides: dict[str, Any], out: str) -> TrainConfig:
    """The run's config: BASE, the overrides, `out`."""
    return replace(TrainConfig(), {**BASE, **overrides, "out": out})


def digest(value: Any) -> str:
    """A hash of nested dicts, lists, arrays, tensors and plain values, order-stable."""
    h = hashlib.sha256()
    _feed(h, value)
    return h.hexdigest()[:16]


def _feed(h: Any, value: Any) -> None:
    if isinstance(value, torch.Tensor):
        value = value.detach().cpu().numpy()
    if isinstance(value, np.ndarray):
        h.update(f"{value.dtype}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, dict):
        for key in sorted(value, key=str):
            h.update(repr(key).encode())
            _feed(h, value[key])
    elif isinstance(value, (list, tuple)):
        h.update(f"[{len(value)}".encode())
        for item in value:
            _feed(h, item)
    elif hasattr(value, "__dataclass_fields__"):
        _feed(h, {k: getattr(value, k) for k in value.__dataclass_fields__})
    else:
        h.update(repr(value).encode())


CLOCK_COLUMNS = ("wall_seconds", "time_", "_seconds", "steps_per_s", "sps")


def progress_rows(path: Path) -> list[dict[str, str]]:
    """progress.csv without the columns that read a clock."""
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return [{k: v for k, v in r.items() if not any(c in k for c in CLOCK_COLUMNS)} for r in rows]


def sample_and_update(overrides: dict[str, Any], out: str) -> dict[str, str]:
    """Hashes of three minibatches after two cycles, and of four updates on the replay."""
    config = config_of({**overrides, "collect_mode": "sync"}, out)
    parts = build_parts(config)
    trainer = make_trainer(config, parts)
    if parts.learner.kind != "off_policy":  # ppo and coop learn from their own rounds
        return {}
    for _ in range(2):
        trainer.collect_cycle()
    batches = [parts.sampler.sample(parts.storage, 16, parts.rng) for _ in range(3)]
    metrics = [trainer.train_step() for _ in range(4)]
    for envs in (parts.envs, parts.eval_envs):
        envs.close()
    return {
        "sample": digest(batches),
        "update": digest({"metrics": metrics, "learner": parts.learner.state_dict()}),
    }


ENV_KEYS = (
    "action_dim", "action_high", "action_low", "discrete_actions", "entry_spaces",
    "goal_diameter", "goal_dim", "goal_encoding", "goal_layout", "horizon", "obs_dim",
    "observation_encoding", "reward_note", "reward_range", "success_reward", "success_source",
    "target_bounds", "termination", "termination_in_force", "termination_note", "time_limit",
)  # fmt: skip
"""The env.json keys the fingerprint reads: what start-up decided when it was first recorded
(reports added since are left out, so a new report does not change it)."""


def start_up_report(path: Path) -> dict[str, Any]:
    """env.json's decisions, `ENV_KEYS` only."""
    report = json.loads(path.read_text())
    return {key: report.get(key) for key in ENV_KEYS}


def short_run(overrides: dict[str, Any], out: str) -> dict[str, str]:
    """Hashes of a short run's progress, final learner state and env report."""
    config = config_of(overrides, out)
    result = train(config)
    saved = load_checkpoint(out)
    return {
        "run": digest(
            {
                "progress": progress_rows(Path(out) / "progress.csv"),
                "learner": saved["learner"],
                "counters": {k: v for k, v in saved["counters"].items() if "seconds" not in k},
                "env": start_up_report(Path(out) / "env.json"),
                "success": [result.final_success_rate, result.best_success_rate],
            }
        )
    }


def fingerprint(names: list[str]) -> dict[str, dict[str, str]]:
    torch.set_num_threads(1)
    prints = {}
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            overrides = CONFIGS[name]
            prints[name] = {
                **sample_and_update(overrides, f"{tmp}/a"),
                **short_run(overrides, f"{tmp}/b"),
            }
        print(name, prints[name], flush=True)
    return prints


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="write the fingerprint JSON here")
    parser.add_argument("--check", help="compare with this recorded fingerprint JSON")
    parser.add_argument("--only", nargs="*", help="these configs only")
    args = parser.parse_args(argv)
    prints = fingerprint(args.only or list(CONFIGS))
    if args.out:
        Path(args.out).write_text(json.dumps(prints, indent=1, sort_keys=True) + "\n")
    if args.check:
        recorded = json.loads(Path(args.check).read_text())
        differ = [n for n in prints if recorded.get(n) != prints[n]]
        print(f"{len(prints) - len(differ)} of {len(prints)} configs identical")
        for name in differ:
            print(f"differs: {name}: {recorded.get(name)} -> {prints[name]}")
        return 1 if differ else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
