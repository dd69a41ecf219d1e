"""The exploration and replay features, each measured against plain HER, run back to back,
>= 3 seeds.

    python -m benchmarks.exploration mountaincar              # DDPG+HER: gaussian vs ou vs noisy
    python -m benchmarks.exploration mountaincar_per_cycle    # the same, targets once per cycle
    python -m benchmarks.exploration memory_gru               # hidden velocity: gru vs stack
    python -m benchmarks.exploration mountaincar --seeds 0 --arms ou
    python -m benchmarks.exploration NAME --steps 20000 --set ddpg.tau=0.1
    python -m benchmarks.exploration probe                    # noise alone on MountainCar

Each arm of an experiment is one `hindsight train` command line; every arm runs for every seed,
one run at a time, arms interleaved per seed (so slow drift in machine load hits all arms
alike). Per run: final success on fresh episodes (`hindsight eval`), best eval success, the
env steps of the first eval >= 0.9, wall seconds. Writes benchmarks/results/exploration_NAME.json
(every run plus the per-arm medians) and prints one JSON line per run.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from pathlib import Path
from typing import Any, cast

from benchmarks.common import evaluate, run_train, write_result

RUNS = Path("runs") / "exploration"

MOUNTAINCAR = [
    *("--env", "MountainCarContinuousGoal-v0", "--algo", "ddpg", "--num-envs", "4"),
    *("--set", "cycles_per_epoch=2", "--set", "updates_per_cycle=200"),
    *(
        "--set",
        "eval_episodes=8",
        "--set",
        "ddpg.gamma=0.99",
        "--set",
        "ddpg.hidden_sizes=[128,128]",
    ),
    *("--set", "buffer_size=200000"),
]
"""The first recipe: one epoch = 2 cycles of 4 episodes (<= 8k env steps), 200 updates per
cycle, the targets moved once per cycle (16 target updates in 64k steps: too few, see
docs/extensions.md). Kept as `mountaincar_per_cycle` for that table."""

MOUNTAINCAR_FAST = [
    *("--env", "MountainCarContinuousGoal-v0", "--algo", "ddpg", "--num-envs", "1"),
    *("--set", "cycles_per_epoch=4", "--set", "updates_per_cycle=500"),
    *("--set", "target_update_interval=1", "--set", "ddpg.tau=0.005"),
    *("--set", "eval_episodes=8", "--set", "ddpg.gamma=0.99"),
    *("--set", "ddpg.hidden_sizes=[128,128]", "--set", "buffer_size=200000"),
]
"""One env, 500 updates per episode, the targets moved a little after every update (TD3's
tau 0.005), so value can travel back through MountainCar's long episodes."""

BITFLIP = [
    *("--env", "BitFlipping-v0", "--env-kwargs", '{"n_bits": 10}', "--num-envs", "16"),
    *("--set", "batch_size=128", "--set", "cycles_per_epoch=5", "--set", "eval_episodes=16"),
    *("--set", "updates_per_cycle=40"),  # the schedule its results were measured with
]
"""The learning test's DQN+HER recipe on 10 bits; GCSL takes the same env, envs and batches."""

POINT = [
    *("--env", "benchmarks.memory_envs:point_mass", "--algo", "ddpg", "--num-envs", "2"),
    *("--set", "cycles_per_epoch=10", "--set", "horizon=50"),
    *("--set", "ddpg.hidden_sizes=[128,128]", "--set", "updates_per_cycle=40"),
]
"""PointMass (benchmarks.memory_envs), T = 50: one epoch = 10 cycles = 1000 env steps."""
HIDDEN = ["--env-kwargs", '{"hide_velocity": true}']

EXPERIMENTS: dict[str, dict[str, Any]] = {
    "memory": {
        "steps": 25_000,
        "eval_episodes": 100,
        "arms": {
            "full_state": POINT,
            "hidden": [*POINT, *HIDDEN],
            "hidden_stack3": [*POINT, *HIDDEN, "--set", "encoder.stack=3"],
        },
    },
    "memory_gru": {
        "steps": 15_000,
        "eval_episodes": 100,
        "arms": {
            "full_state": POINT,
            "hidden": [*POINT, *HIDDEN],
            "hidden_stack3": [*POINT, *HIDDEN, "--set", "encoder.stack=3"],
            "hidden_gru": [*POINT, *HIDDEN, "--set", "encoder.kind=gru"],
        },
    },
    "bitflip": {
        "steps": 8_000,
        "eval_episodes": 100,
        "arms": {
            "dqn_her": [*BITFLIP, "--algo", "dqn", "--set", "dqn.epsilon_decay_steps=5000"],
            "gcsl": [*BITFLIP, "--algo", "gcsl"],
        },
    },
    "mountaincar": {
        "steps": 20_000,
        "eval_episodes": 50,
        "arms": {
            arm: [*MOUNTAINCAR_FAST, "--set", f"exploration.kind={arm}"]
            for arm in ("gaussian", "ou", "noisy")
        },
    },
    "mountaincar_per_cycle": {
        "steps": 64_000,
        "eval_episodes": 50,
        "arms": {
            arm: [*MOUNTAINCAR, "--set", f"exploration.kind={arm}"]
            for arm in ("gaussian", "ou", "noisy")
        },
    },
}


def run_arm(name: str, arm: str, args: list[str], seed: int, steps: int, episodes: int) -> dict:
    out = RUNS / f"{name}_{arm}_s{seed}"
    run_train(out, [*args, "--total-steps", str(steps), "--seed", str(seed), "--progress", "lines"])
    with open(out / "progress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    hit = next((r for r in rows if float(r["eval_success_rate"]) >= 0.9), None)
    return {
        "arm": arm,
        "seed": seed,
        "final_success": evaluate(out, episodes)["success_rate"],
        "best_eval_success": max(float(r["eval_success_rate"]) for r in rows),
        "steps_to_0.9": int(hit["env_steps"]) if hit else None,
        "env_steps": int(rows[-1]["env_steps"]),
        "wall_seconds": float(rows[-1]["wall_seconds"]),
    }


def medians(runs: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    table: dict[str, dict[str, Any]] = {}
    for arm in dict.fromkeys(r["arm"] for r in runs):
        mine = [r for r in runs if r["arm"] == arm]
        hits = [r["steps_to_0.9"] for r in mine]
        table[arm] = {
            "seeds": len(mine),
            "median_final_success": statistics.median(r["final_success"] for r in mine),
            "median_steps_to_0.9": None
            if sum(h is None for h in hits) * 2 >= len(hits)
            else statistics.median(h if h is not None else float("inf") for h in hits),
            "reached_0.9": f"{sum(h is not None for h in hits)}/{len(hits)}",
            "median_wall_seconds": statistics.median(r["wall_seconds"] for r in mine),
        }
    return table


def noise_probe(episodes: int = 40, seed: int = 0) -> None:
    """No learning: an actor that always outputs 0, explored by each noise, on
    MountainCarContinuousGoal-v0. The fraction of episodes that reach the goal is what HER
    gets to learn from (the case for OU noise: its correlated pushes rock the car up the hill,
    where independent noise rarely gets there)."""
    import gymnasium as gym
    import numpy as np

    from hindsight.algos.exploration import GaussianExploration, OrnsteinUhlenbeck
    from hindsight.envs import inspect_goal_env, make_env
    from hindsight.training.rollout import collect_episodes
    from hindsight.types import Actor

    class Zero:
        def act(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
            return np.zeros((observation.shape[0], 1))

    zero = cast(Actor, Zero())  # collect_episodes only calls act; nothing is saved or copied
    env_id = "MountainCarContinuousGoal-v0"
    info = inspect_goal_env(make_env(env_id), None)
    noises: dict[str, Any] = {
        "gaussian 0.2 + random 0.3": GaussianExploration(0.2, 0.3),
        **{
            f"ou theta {t} sigma {s}": OrnsteinUhlenbeck(t, s)
            for t, s in ((0.15, 0.2), (0.15, 0.3), (0.05, 0.3))
        },
    }
    figures = {}
    for label, noise in noises.items():
        envs = gym.vector.SyncVectorEnv([lambda: make_env(env_id)] * 8)
        rng = np.random.default_rng(seed)
        reached = [
            collect_episodes(envs, zero, info, noise, rng, seed=seed + i)[1].success
            for i in range(episodes // 8)
        ]
        figures[label] = float(np.mean(np.concatenate(reached)))
        print(label, figures[label], flush=True)
    write_result("exploration_noise_probe", {"episodes": episodes, "reach_rate": figures})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name", choices=sorted([*EXPERIMENTS, "probe"]))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--arms", nargs="+", help="a subset of the experiment's arms")
    parser.add_argument("--steps", type=int, help="env steps per run (default: the experiment's)")
    parser.add_argument("--set", action="append", default=[], help="passed to hindsight train")
    opts = parser.parse_args()
    if opts.name == "probe":
        return noise_probe()
    spec = EXPERIMENTS[opts.name]
    steps = opts.steps or spec["steps"]
    extra = [item for value in opts.set for item in ("--set", value)]
    arms = {k: v for k, v in spec["arms"].items() if not opts.arms or k in opts.arms}
    runs = []
    for seed in opts.seeds:
        for arm, args in arms.items():
            runs.append(
                run_arm(opts.name, arm, [*args, *extra], seed, steps, spec["eval_episodes"])
            )
            print(json.dumps(runs[-1]), flush=True)
    suffix = "" if not opts.arms else "_" + "_".join(opts.arms)
    write_result(
        f"exploration_{opts.name}{suffix}",
        {"steps_per_run": steps, "extra": opts.set, "medians": medians(runs), "runs": runs},
    )


if __name__ == "__main__":
    main()
