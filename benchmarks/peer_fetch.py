"""Stable-Baselines3 (DDPG, TD3 or SAC + HerReplayBuffer) against hindsight on one Fetch
recipe, back to back: same seed, env steps, nets, batch, updates per env step, discount,
target tracking, relabeling and exploration, as far as SB3 allows (`sb3_recipe`).

    python -m benchmarks.peer_fetch --preset fetch-push --steps 250000 --checkpoints 5
    python -m benchmarks.peer_fetch --preset fetch-push --set env_id=FetchReach-v4 --steps 1000

Reports env steps per second of training for each (periodic evaluation and start-up excluded),
their ratio (hindsight / SB3), and the success of deterministic episodes at the same env steps:
at `--checkpoints` evenly spaced cycle ends (the recipe's eval_episodes each) and at the end
(`--episodes`), each library evaluating its own policy on fresh resets.
Writes benchmarks/results/peer_fetch_<task>[-TAG].json, stating the settings matched, those
approximated and those SB3 cannot match. Needs stable-baselines3 (the `bench` extra).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from benchmarks.common import RESULTS, evaluate, machine, run_train
from benchmarks.flops import EnvSizes, update_cost
from benchmarks.peer_sb3 import FINAL_SEED, run_sb3
from hindsight.algos.factory import resolve_gamma
from hindsight.config import TrainConfig, presets, with_overrides
from hindsight.config.build import flatten
from hindsight.config.learners import DDPGConfig, SACConfig, TD3Config, algo_section, section_of
from hindsight.envs import make_env, time_limit
from hindsight.runio.plots import read_progress

SB3_STRATEGIES = ("future", "final", "episode")


def resolve(preset: str, sets: list[str]) -> TrainConfig:
    """The preset with `KEY=VALUE` overrides (JSON values), as `hindsight train` builds it."""
    overrides = flatten(presets.load(preset))
    for item in sets:
        key, _, raw = item.partition("=")
        try:
            overrides[key] = json.loads(raw)
        except json.JSONDecodeError:
            overrides[key] = raw
    return with_overrides(TrainConfig().to_dict(), overrides)


def schedule(config: TrainConfig, horizon: int, steps: int, checkpoints: int) -> tuple[int, int]:
    """(cycles per checkpoint, env steps per checkpoint): checkpoints fall on cycle ends, where
    both libraries have just made that cycle's updates."""
    cycle = config.num_envs * config.episodes_per_cycle * horizon
    cycles = max(1, math.ceil(steps / cycle) // checkpoints)
    return cycles, cycles * cycle


def per_update_tau(tau: float, updates: int) -> float:
    """SB3 moves DDPG targets after every gradient step; this rate moves them as far over
    `updates` steps as hindsight's one move of `tau` after them: 1 - (1 - tau)^(1/updates)."""
    return 1.0 - (1.0 - tau) ** (1.0 / updates)


def sb3_recipe(config: TrainConfig, horizon: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """(SB3 constructor arguments, the `settings` record: matched, approximated, unmatched)."""
    algo, section = config.algo, algo_section(config)
    if not isinstance(section, DDPGConfig | TD3Config | SACConfig):
        raise SystemExit(f"SB3's peers are ddpg, td3 and sac; the recipe's algo is {algo}")
    if config.her.strategy not in SB3_STRATEGIES:
        raise SystemExit(f"SB3's HerReplayBuffer has no strategy {config.her.strategy!r}")
    if config.updates_per_cycle is None:
        raise SystemExit(
            "SB3's gradient_steps mirrors a fixed number of updates per cycle; this recipe sets "
            "updates_per_step instead: pass --set updates_per_cycle=N"
        )
    gamma, hidden = resolve_gamma(config, horizon), list(section.hidden_sizes)
    matched: dict[str, Any] = {
        "algo": algo,
        "net_arch (hidden widths, ReLU; inputs observation || desired_goal)": hidden,
        "batch_size": config.batch_size,
        "buffer_size": config.buffer_size,
        "gamma": gamma,
        "n_envs (num_envs)": config.num_envs,
        "train_freq (episodes_per_cycle x horizon vec steps)": config.episodes_per_cycle * horizon,
        "gradient_steps (updates_per_cycle)": config.updates_per_cycle,
        "learning_starts (updates start after the first cycle)": 0,
        "her strategy, n_sampled_goal (replay_k)": [config.her.strategy, config.her.replay_k],
        "learning_rate (actor_lr = critic_lr)": section.actor_lr,
        "torch_threads": config.torch_threads,
        "device": config.device,
    }
    approximated: dict[str, str] = {
        "input normalisation": "SB3 VecNormalize (obs only, clip 5) from each env step's raw "
        "observation; hindsight's normaliser (std floor 0.01) from relabeled samples",
    }
    unmatched: dict[str, str] = {
        "clip_target": "SB3 does not clip TD targets to the return range"
        if section.clip_target
        else "off on both",
    }
    if section.actor_lr != section.critic_lr:
        unmatched["critic_lr"] = f"SB3 has one learning rate; used actor_lr {section.actor_lr}"
    if config.her.actual_share:
        unmatched["her.actual_share"] = "SB3 has no futureactual goals; future only"
    if config.replay.n_step > 1:
        unmatched["replay.n_step"] = f"{config.replay.n_step}: SB3's HER replay is one-step TD"
    if config.replay.movement_share:
        unmatched["replay.movement_share"] = "SB3 draws transitions uniformly"
    if config.exploration.random_steps:
        unmatched["exploration.random_steps"] = (
            f"{config.exploration.random_steps}: SB3's learning_starts acts at random as long "
            "but makes no updates meanwhile; kept at 0"
        )
    if config.precision == "bf16":
        unmatched["precision"] = "bf16 here where the CPU has it; SB3 trains in fp32"
    kwargs: dict[str, Any] = {
        "batch_size": config.batch_size,
        "buffer_size": config.buffer_size,
        "gamma": gamma,
        "learning_rate": section.actor_lr,
        "train_freq": (config.episodes_per_cycle * horizon, "step"),
        "gradient_steps": config.updates_per_cycle,
        "learning_starts": 0,
        "replay_buffer_kwargs": {
            "n_sampled_goal": int(config.her.replay_k),
            "goal_selection_strategy": config.her.strategy,
        },
        "seed": config.seed,
        "device": config.device,
    }
    if algo == "sac":
        kwargs.update(sac_kwargs(config, hidden, matched, unmatched))
    else:
        kwargs.update(deterministic_kwargs(config, hidden, matched, approximated, unmatched))
    settings = {"matched": matched, "approximated": approximated, "unmatched": unmatched}
    return kwargs, settings


def deterministic_kwargs(
    config: TrainConfig,
    hidden: list[int],
    matched: dict[str, Any],
    approximated: dict[str, str],
    unmatched: dict[str, str],
) -> dict[str, Any]:
    """DDPG and TD3: Gaussian noise plus random actions, targets, twin critics."""
    section: DDPGConfig | TD3Config = (
        section_of(config, TD3Config) if config.algo == "td3" else section_of(config, DDPGConfig)
    )
    matched["noise_eps (Gaussian std, per env), random_eps (uniform actions)"] = [
        section.noise_eps,
        section.random_eps,
    ]
    if config.exploration.kind != "gaussian":
        unmatched["exploration.kind"] = f"{config.exploration.kind}: SB3 run uses Gaussian noise"
    if section.action_l2:
        unmatched["action_l2"] = f"{section.action_l2}: SB3's actor loss has no action penalty"
    if isinstance(section, DDPGConfig) and section.layer_norm:
        unmatched["learner.layer_norm"] = "SB3's nets have no LayerNorm"
    kwargs: dict[str, Any] = {"policy_kwargs": {"net_arch": hidden}}
    if config.algo == "td3":
        td3 = section_of(config, TD3Config)
        matched["tau (after each delayed actor step)"] = td3.tau
        matched["policy_delay, target_noise, target_noise_clip"] = [
            td3.policy_delay,
            td3.target_noise,
            td3.target_noise_clip,
        ]
        kwargs.update(
            tau=td3.tau,
            policy_delay=td3.policy_delay,
            target_policy_noise=td3.target_noise,
            target_noise_clip=td3.target_noise_clip,
        )
        return kwargs
    every = config.target_update_interval or config.updates_per_cycle
    assert every is not None  # sb3_recipe refused the recipes without updates_per_cycle
    tau = per_update_tau(section.tau, every)
    approximated["tau"] = (
        f"hindsight moves targets by {section.tau} once every {every} updates; SB3 by "
        f"{tau:.6f} after every update (the same total move per {every} updates)"
    )
    kwargs["tau"] = tau
    return kwargs


def sac_kwargs(
    config: TrainConfig, hidden: list[int], matched: dict[str, Any], unmatched: dict[str, str]
) -> dict[str, Any]:
    sac = section_of(config, SACConfig)
    matched["tau (after every update)"] = sac.tau
    matched["ent_coef (auto, initial alpha)"] = sac.init_alpha
    matched["target_entropy"] = sac.target_entropy if sac.target_entropy is not None else "auto"
    if sac.alpha_lr != sac.actor_lr:
        unmatched["learner.alpha_lr"] = f"SB3 has one learning rate; used actor_lr {sac.actor_lr}"
    if sac.action_l2:
        unmatched["learner.action_l2"] = f"{sac.action_l2}: SB3's actor loss has no action penalty"
    target = "auto" if sac.target_entropy is None else sac.target_entropy
    return {
        "policy_kwargs": {"net_arch": hidden},
        "tau": sac.tau,
        "ent_coef": f"auto_{sac.init_alpha}",
        "target_entropy": target,
        "target_update_interval": 1,
    }


def run_hindsight(args: argparse.Namespace, cycles: int, steps: int, out: Path) -> dict[str, Any]:
    """`hindsight train` with the same recipe, evaluating every `cycles` cycles; training
    seconds are its wall seconds less the periodic evaluations."""
    train = ["--preset", args.preset, "--seed", str(args.seed), "--progress", "lines"]
    for item in [*args.set, f"total_steps={steps}", f"cycles_per_epoch={cycles}"]:
        train += ["--set", item]
    run_train(out, train)
    data = read_progress(out / "progress.csv")
    seconds = data["wall_seconds"][-1] - sum(data["time_eval"])
    env_steps = int(data["env_steps"][-1])
    columns = (data["env_steps"], data["eval_success_rate"])
    return {
        "run": str(out),
        "env_steps": env_steps,
        "updates": int(data["updates"][-1]),
        "train_seconds": round(seconds, 3),
        "env_steps_per_s": round(env_steps / seconds, 1),
        "checkpoints": [{"env_steps": int(n), "success": s} for n, s in zip(*columns, strict=True)],
        "final_success": evaluate(out, args.episodes, FINAL_SEED)["success_rate"],
    }


def episode_length(config: TrainConfig) -> int:
    """The env's own episode length, which SB3 runs (it has no horizon of its own)."""
    limit = time_limit(make_env(config.env_id, config.env_kwargs))
    if limit is None:
        raise SystemExit(f"{config.env_id} has no time limit: SB3's HER needs episodes that end")
    return limit


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="fetch-push")
    parser.add_argument("--set", action="append", default=[], help="KEY=VALUE, as hindsight train")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=None, help="env steps (default total_steps)")
    parser.add_argument("--checkpoints", type=int, default=5, help="evaluations along the way")
    parser.add_argument("--episodes", type=int, default=100, help="final evaluation episodes")
    parser.add_argument("--tag", default="", help="names a variant: peer_fetch_TASK-TAG.json")
    parser.add_argument("--runs", default=str(RESULTS / "runs"), help="hindsight run directories")
    parser.add_argument("--results", default=str(RESULTS), help="where the JSON goes")
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    config = resolve(args.preset, [*args.set, f"seed={args.seed}"])
    env_horizon = episode_length(config)
    horizon = config.horizon or env_horizon
    if horizon != env_horizon:
        raise SystemExit(f"SB3 runs the env's own time limit {env_horizon}; drop horizon={horizon}")
    cycles, every = schedule(config, horizon, args.steps or config.total_steps, args.checkpoints)
    steps = every * args.checkpoints
    kwargs, settings = sb3_recipe(config, horizon)
    task = config.env_id.split("-")[0].lower() + (f"-{args.tag}" if args.tag else "")
    sb3_figures = run_sb3(config, kwargs, args.checkpoints, every, args.episodes)
    out = Path(args.runs) / f"peer_fetch_{task}_s{args.seed}"
    ours = run_hindsight(args, cycles, steps, out)
    sizes = EnvSizes.from_report(json.loads((out / "env.json").read_text()))
    figures = {
        "env": config.env_id,
        "preset": args.preset,
        "tag": args.tag,
        "overrides": args.set,
        "seed": args.seed,
        "env_steps": steps,
        "checkpoint_every_env_steps": every,
        "checkpoint_episodes": config.eval_episodes,
        "final_episodes": args.episodes,
        "settings": settings,
        "gflop_per_env_step": update_cost(config, sizes).figures()["gflop_per_env_step"],
        "machine": machine(config.torch_threads, config.device),
        "sb3": sb3_figures,
        "hindsight": ours,
        "ratio_env_steps_per_s": round(ours["env_steps_per_s"] / sb3_figures["env_steps_per_s"], 3),
    }
    results = Path(args.results)
    results.mkdir(parents=True, exist_ok=True)
    (results / f"peer_fetch_{task}.json").write_text(json.dumps(figures, indent=2) + "\n")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
