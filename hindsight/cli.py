"""Command line: `hindsight train`, `hindsight eval`, `hindsight presets`."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from hindsight import presets
from hindsight.config import ConfigError, TrainConfig, replace
from hindsight.guards import NonFiniteError
from hindsight.rundir import check_out_dir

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
    "tensorboard": "tensorboard",
    "progress": "progress",
}


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (problem and where to look), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"hindsight: error: {message}; see `{self.prog} --help`\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="hindsight", description=__doc__)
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
        "--resume",
        metavar="RUN_DIR",
        help="continue RUN_DIR from its latest checkpoint with its saved config; "
        "flags given here (e.g. a larger --total-steps) override it",
    )
    train.add_argument(
        "--tensorboard",
        action="store_true",
        default=None,
        help="also write TensorBoard event files to OUT/tensorboard",
    )
    train.add_argument(
        "--progress",
        choices=["auto", "bar", "lines", "none"],
        help="console output (auto: a live bar on a terminal, lines otherwise)",
    )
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
    plot = sub.add_parser("plot", help="overlay learning curves; seeds of one config -> mean+band")
    plot.add_argument("run_dirs", nargs="+")
    plot.add_argument("-o", "--output", default="curves.png")
    plot.add_argument("--x", choices=["env_steps", "wall_seconds"], default="env_steps")
    video = sub.add_parser("video", help="render a trained policy to MP4 or GIF")
    video.add_argument("run_dir")
    video.add_argument("-o", "--output", default="policy.mp4", help="*.mp4 or *.gif")
    video.add_argument("--episodes", type=int, default=3)
    video.add_argument("--seed", type=int, default=0)
    video.add_argument("--fps", type=int, default=25)
    return parser


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    overrides = overrides_from_args(args)
    if args.resume:
        from hindsight.train import resumed_config

        overrides.pop("out", None)
        return resumed_config(args.resume, overrides)
    return replace(TrainConfig(), overrides)


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """Config keys the user set: preset first, then flags, then --set (last wins)."""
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
    return overrides


BAD_INPUT = 2
"""Exit status of a refused input (as argparse's usage errors)."""
STOPPED = 3
"""Exit status of a run stopped by a non-finite number (guards.NonFiniteError)."""


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return _command(args)
    except NonFiniteError as exc:
        return _fail(exc, STOPPED)
    except (ConfigError, ValueError, RuntimeError) as exc:
        return _fail(exc, BAD_INPUT)
    except OSError as exc:  # a path that cannot be read or written
        where = f" {exc.filename}" if exc.filename else ""
        reason = f"{exc.strerror or exc}"
        return _fail(f"cannot use{where}: {reason}; check the path and its permissions", BAD_INPUT)


def _fail(problem: object, status: int) -> int:
    """One line on stderr, whatever the message held (env errors may span lines)."""
    print(f"hindsight: error: {' '.join(str(problem).split())}", file=sys.stderr)
    return status


def _command(args: argparse.Namespace) -> int:
    if args.command == "train":
        return _train(args)
    if args.command == "eval":
        return _eval(args)
    if args.command == "plot":
        from hindsight.plots import plot_runs

        print(f"wrote {plot_runs(args.run_dirs, args.output, x=args.x)}")
        return 0
    if args.command == "video":
        from hindsight.video import record_video

        _at_least_one(episodes=args.episodes, fps=args.fps)
        path, frames = record_video(args.run_dir, args.output, args.episodes, args.seed, args.fps)
        print(f"wrote {path} ({frames} frames, {args.episodes} episodes)")
        return 0
    for name, line in presets.available().items():
        print(f"{name:16s} {line}")
    return 0


def _at_least_one(**values: int) -> None:
    for flag, value in values.items():
        if value < 1:
            raise ConfigError(f"--{flag} must be >= 1 (got {value}); e.g. --{flag} 10")


def _train(args: argparse.Namespace) -> int:
    from hindsight.distributed import launch
    from hindsight.train import continue_run, train

    config = config_from_args(args)
    check_out_dir(config.out)  # before any env is built: a bad --out fails in a second
    result = launch(continue_run if args.resume else train, config)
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

    _at_least_one(episodes=args.episodes)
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
        rows = [
            ("episodes", f"{args.episodes}"),
            ("success rate", f"{figures['success_rate']:.3f}"),
            ("mean return", f"{figures['mean_return']:.2f}"),
            ("mean episode length", f"{figures['mean_length']:.1f}"),
        ]
        print(f"{args.run_dir}")
        for name, value in rows:
            print(f"  {name:<20s} {value:>10s}")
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
