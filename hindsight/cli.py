"""Command line: `hindsight train`, `hindsight eval`, `hindsight presets`."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from hindsight import presets
from hindsight.config import ConfigError, TrainConfig, replace

# CLI flag -> config key; flags the user did not give leave preset / default values alone.
FLAG_KEYS = {
    "env": "env_id",
    "algo": "algo",
    "strategy": "her.strategy",
    "replay_k": "her.replay_k",
    "total_steps": "total_steps",
    "seed": "seed",
    "num_envs": "num_envs",
    "out": "out",
    "horizon": "horizon",
    "batch_size": "batch_size",
    "torch_threads": "torch_threads",
    "device": "device",
    "single_goal": "single_goal",
    "reward": "reward.kind",
    "workers": "workers",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hindsight", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    train = sub.add_parser("train", help="train an agent; writes config, progress, checkpoint")
    train.add_argument("--preset", help="start from a packaged recipe (see `hindsight presets`)")
    train.add_argument("--env", help="gymnasium id or module:Class (default FetchReach-v4)")
    train.add_argument("--env-kwargs", help="JSON object of keyword arguments for the env")
    train.add_argument("--algo", help="learner: ddpg | td3 | sac | dqn")
    train.add_argument("--strategy", help="future | final | episode | random | none")
    train.add_argument("--replay-k", type=float, help="paper's k; relabel_prob = k/(k+1)")
    train.add_argument("--total-steps", type=int, help="total env steps to train for")
    train.add_argument("--seed", type=int)
    train.add_argument("--num-envs", type=int, help="parallel envs (rollout batch)")
    train.add_argument("--horizon", type=int, help="episode length T if the env has no limit")
    train.add_argument("--batch-size", type=int)
    train.add_argument("--torch-threads", type=int)
    train.add_argument("--device", help="torch device, e.g. cpu or cuda")
    train.add_argument(
        "--single-goal",
        action="store_true",
        default=None,
        help="same desired goal every episode (paper section 4.3)",
    )
    train.add_argument(
        "--reward",
        help="env (default) | shaped: lambda*|g-ag|^p - |g-ag'|^p, set reward.shaped_lambda "
        "and reward.shaped_p with --set; add a count bonus with --set reward.count_bonus=B",
    )
    train.add_argument(
        "--workers",
        type=int,
        help="ranks on this machine, each with its own envs (torch.distributed); "
        "for several machines use torchrun instead (docs/distributed.md)",
    )
    train.add_argument("--out", help="run directory (default runs/default)")
    train.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any config field, e.g. --set ddpg.polyak=0.9 (JSON value)",
    )
    ev = sub.add_parser("eval", help="evaluate a trained run's checkpoint")
    ev.add_argument("run_dir")
    ev.add_argument("--episodes", type=int, default=100)
    ev.add_argument("--seed", type=int, default=12345)
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    sub.add_parser("presets", help="list packaged presets")
    return parser


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    overrides: dict[str, Any] = {}
    if args.preset:
        overrides.update(_flatten(presets.load(args.preset)))
    for flag, key in FLAG_KEYS.items():
        value = getattr(args, flag)
        if value is not None:
            overrides[key] = value
    if args.env_kwargs:
        overrides["env_kwargs"] = _json(args.env_kwargs, "--env-kwargs")
    for item in args.set:
        key, sep, raw = item.partition("=")
        if not sep:
            raise ConfigError(f"--set expects KEY=VALUE, got {item!r}")
        overrides[key.strip()] = _parse_value(raw)
    return replace(TrainConfig(), overrides)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "train":
            return _train(args)
        if args.command == "eval":
            return _eval(args)
        for name, line in presets.available().items():
            print(f"{name:16s} {line}")
        return 0
    except (ConfigError, ValueError, RuntimeError) as exc:
        print(f"hindsight: error: {exc}", file=sys.stderr)
        return 2


def _train(args: argparse.Namespace) -> int:
    from hindsight.distributed import launch
    from hindsight.train import train

    config = config_from_args(args)
    result = launch(train, config)
    if result is None:  # a torchrun rank other than 0: rank 0 reports
        return 0
    print(
        f"final eval success rate {result.final_success_rate:.3f} "
        f"(best {result.best_success_rate:.3f}) after {result.env_steps} env steps"
    )
    print(f"results in {result.out}: config.json progress.csv checkpoint.pt learning_curve.png")
    return 0


def _eval(args: argparse.Namespace) -> int:
    from hindsight.policy import evaluate_run

    stats = evaluate_run(args.run_dir, args.episodes, args.seed)
    figures = {
        "episodes": args.episodes,
        "success_rate": stats.success_rate,
        "mean_return": stats.mean_return,
        "mean_length": float(stats.lengths.mean()),
    }
    if args.json:
        print(json.dumps(figures))
    else:
        print(
            f"success rate {figures['success_rate']:.3f} over {args.episodes} episodes "
            f"(mean return {figures['mean_return']:.2f}, length {figures['mean_length']:.1f})"
        )
    return 0


def _flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict) and key != "env_kwargs":
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[prefix + key] = value
    return flat


def _parse_value(raw: str) -> Any:
    try:
        return json.loads(raw)
    except json.JSONDecodeError:
        return raw  # a bare string such as --set strategy=final


def _json(raw: str, flag: str) -> Any:
    try:
        return json.loads(raw)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{flag} must be a JSON object: {exc}") from exc
