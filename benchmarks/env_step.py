"""Milliseconds per Fetch env step, stock gymnasium-robotics against the same env with cached
joint reads (`hindsight.envs.robot_obs`), in one run, and the share of the step each spends
building the observation.

    python -m benchmarks.env_step [--steps 2000] [--rounds 5]

Both envs are built by `make_env` (the stock one with the library's `mujoco_utils` put back),
reset with the same seed and fed the same random actions. The two are timed in alternating
rounds, best round kept, so drifting load weighs on both alike; the ratio is what compares
across machines. Quiet machine only for the milliseconds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.common import machine, write_result
from hindsight.envs import make_env

TASKS = ("FetchReach-v4", "FetchPush-v4", "FetchSlide-v4", "FetchPickAndPlace-v4")


def _envs(env_id: str) -> dict[str, object]:
    cached = make_env(env_id)
    stock = make_env(env_id)
    stock.unwrapped._utils = stock.unwrapped._utils._utils  # type: ignore[attr-defined]
    return {"stock": stock, "cached": cached}


def _round(env: object, actions: np.ndarray, horizon: int = 50) -> tuple[float, float]:
    """Seconds per step over `actions`, and per observation build, resetting every `horizon`."""
    raw = env.unwrapped  # type: ignore[attr-defined]
    env.reset(seed=0)  # type: ignore[attr-defined]
    start = time.perf_counter()
    for t, action in enumerate(actions):
        env.step(action)  # type: ignore[attr-defined]
        if t % horizon == horizon - 1:
            env.reset()  # type: ignore[attr-defined]
    step = (time.perf_counter() - start) / len(actions)
    start = time.perf_counter()
    for _ in range(len(actions)):
        raw._get_obs()
    return step, (time.perf_counter() - start) / len(actions)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=2000, help="env steps per timed round")
    parser.add_argument("--rounds", type=int, default=5, help="alternating rounds per env")
    args = parser.parse_args()
    figures: dict[str, object] = {"machine": machine(1), "steps": args.steps, "tasks": {}}
    for env_id in TASKS:
        envs = _envs(env_id)
        shape = envs["stock"].action_space.shape  # type: ignore[attr-defined]
        actions = np.random.default_rng(0).uniform(-1, 1, (args.steps, *shape))
        best = {name: (float("inf"), float("inf")) for name in envs}
        for _ in range(args.rounds):
            for name, env in envs.items():
                step, obs = _round(env, actions)
                best[name] = (min(best[name][0], step), min(best[name][1], obs))
        row = {
            f"{name}_{what}_ms": round(value * 1e3, 4)
            for name, (step, obs) in best.items()
            for what, value in (("step", step), ("obs", obs))
        }
        row["speedup"] = round(best["stock"][0] / best["cached"][0], 3)
        figures["tasks"][env_id] = row  # type: ignore[index]
        print(env_id, row, flush=True)
    write_result("env_step", figures)


if __name__ == "__main__":
    main()
