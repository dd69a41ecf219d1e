"""Command line: `hindsight train`, `hindsight eval`, `hindsight presets`."""

from __future__ import annotations

import argparse
import dataclasses
import json
import signal
import types
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from hindsight import tune
from hindsight.config import HerConfig, TrainConfig, presets, replace
from hindsight.config.build import field_docs, flatten
from hindsight.config.checks import ConfigError
from hindsight.config.fields import OneOf
from hindsight.config.learners import LEARNERS, SECTION
from hindsight.runio import failures, runlock, stopping
from hindsight.runio.failures import BAD_INPUT, CRASHED, STOPPED
from hindsight.runio.rundir import check_out_dir

__all__ = ["BAD_INPUT", "CRASHED", "STOPPED", "build_parser", "config_from_args", "main"]
ALIASES = {"env": "env_id", "strategy": "her.strategy", "replay_k": "her.replay_k"}
"""Short flags for config keys whose own name is longer or nested (--env, --strategy, ...)."""
RUN_FLAGS = {
    "reward": (
        "reward.kind",
        "env (default) | shaped: lambda*|g-ag|^p - |g-ag'|^p, with "
        "--set reward.shaped_lambda / reward.shaped_p; add --set reward.count_bonus=B",
    ),
}


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (problem and where to look), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"hindsight: error: {message}; see `{self.prog} --help`\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="hindsight", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    train = sub.add_parser(
        "train",
        help="train an agent; writes config, progress, checkpoint",
        description="Train an agent. Flags set config fields (defaults < --preset < flags < "
        "--set); every field is listed below the flags.",
        epilog=_nested_fields_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    train.add_argument("--preset", help="start from a packaged recipe (see `hindsight presets`)")
    _add_config_flags(train)
    train.add_argument(
        "--resume",
        metavar="RUN_DIR",
        help="continue RUN_DIR from its latest checkpoint with its saved config; "
        "flags given here (e.g. a larger --total-steps) override it",
    )
    train.add_argument(
        "--overwrite",
        action="store_true",
        help="--out may hold an earlier run: delete all of it (config, progress, checkpoints, "
        "numbered copies) once this run has started; without it such an --out is refused",
    )
    train.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any config field, e.g. --set learner.tau=0.1 (JSON value)",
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
    tune.add_parser(sub)
    return parser


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    overrides = overrides_from_args(args)
    if args.resume:
        from hindsight.runio.checkpoint import resumed_config

        overrides.pop("out", None)
        return resumed_config(args.resume, overrides)
    return replace(TrainConfig(), overrides)


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """Config keys the user set: preset first, then flags, then --set (last wins). A preset's
    learner fields apply to the run's algo, another than the preset's too."""
    preset, own = _preset_and_own(args)
    return {**preset, **own}


def _preset_and_own(args: argparse.Namespace) -> tuple[dict[str, Any], dict[str, Any]]:
    """(the preset's fields, the keys of the flags and --set options, in that order)."""
    preset = flatten(presets.load(args.preset)) if args.preset else {}
    overrides: dict[str, Any] = {}
    for dest, key in _flag_keys().items():
        value = getattr(args, dest)
        if value is not None:
            overrides[key] = _json(value, "--env-kwargs") if key == "env_kwargs" else value
    for item in args.set:
        key, sep, raw = item.partition("=")
        if not sep:
            raise ConfigError(f"--set expects KEY=VALUE, got {item!r}")
        overrides[key.strip()] = _parse_value(raw)
    return preset, overrides


def main(argv: Sequence[str] | None = None) -> int:
    """Exit statuses: see `hindsight.runio.failures` (0 done, 1 crash, 2 refused input, 3
    non-finite, 128+N a signal)."""
    args = build_parser().parse_args(argv)
    stopping.reset()
    previous = stopping.install()
    context: dict[str, Path] = {}
    try:
        return _command(args, context)
    except KeyboardInterrupt:  # no handler here (not the main thread)
        return failures.report(stopping.Interrupted(signal.SIGINT), None, False)
    except Exception as exc:
        return failures.report(exc, context.get("run_dir"), stopping.started())
    finally:
        stopping.restore(previous)


def _command(args: argparse.Namespace, context: dict[str, Path]) -> int:
    if args.command == "train":
        return _train(args, context)
    if args.command == "eval":
        return _eval(args)
    if args.command == "tune":
        return tune.run(args)
    if args.command == "plot":
        from hindsight.runio.plots import plot_runs

        print(f"wrote {plot_runs(args.run_dirs, args.output, x=args.x)}")
        return 0
    if args.command == "video":
        from hindsight.policy import load
        from hindsight.runio.video import record_video

        _at_least_one(episodes=args.episodes, fps=args.fps)
        _seed(args.seed)
        policy = load(args.run_dir)
        path, frames = record_video(policy, args.output, args.episodes, args.seed, args.fps)
        print(f"wrote {path} ({frames} frames, {args.episodes} episodes)")
        return 0
    for name, line in presets.available().items():
        print(f"{name:16s} {line}")
    return 0


def _seed(seed: int) -> None:
    if seed < 0:
        raise ConfigError(f"--seed must be a whole number >= 0 (got {seed}); e.g. --seed 0")


def _same_path(a: str, b: str) -> bool:
    return Path(a).resolve() == Path(b).resolve()


def _at_least_one(**values: int) -> None:
    for flag, value in values.items():
        if value < 1:
            raise ConfigError(f"--{flag} must be >= 1 (got {value}); e.g. --{flag} 10")


def _train(args: argparse.Namespace, context: dict[str, Path]) -> int:
    from hindsight.distributed import launch
    from hindsight.training.runs import continue_run, train, train_overwriting

    if args.resume and args.overwrite:
        raise ConfigError("--overwrite deletes a run and --resume continues one: give one")
    if args.resume and args.out is not None and not _same_path(args.out, args.resume):
        raise ConfigError(
            f"--resume writes into {args.resume} itself, not into --out {args.out}: drop "
            f"--out, or copy the run first (cp -r {args.resume} {args.out}) and resume the copy"
        )
    if args.resume:
        runlock.check_unlocked(args.resume)  # a live run: refused before its files are read
    config = config_from_args(args)
    check_out_dir(config.out)  # before any env is built: a bad --out fails in a second
    if not args.resume:
        runlock.check_new_run(config.out, args.overwrite)
    context["run_dir"] = Path(config.out)
    fn = continue_run if args.resume else train_overwriting if args.overwrite else train
    result = launch(fn, config)
    if result is None:  # a torchrun rank other than 0: rank 0 reports
        return 0
    if result.untrained:
        print(f"nothing trained: {result.untrained}")
    print(
        f"{'last logged' if result.untrained else 'final'} eval success rate "
        f"{result.final_success_rate:.3f} (best {result.best_success_rate:.3f}) after "
        f"{result.env_steps} env steps"
    )
    print(f"results in {result.out}: config.json progress.csv checkpoint.pt learning_curve.png")
    return 0


def _eval(args: argparse.Namespace) -> int:
    from hindsight.policy import evaluate_run

    _at_least_one(episodes=args.episodes)
    _seed(args.seed)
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


def _flag_keys() -> dict[str, str]:
    """argparse dest -> config key, for every generated flag."""
    keys = {dest: key for dest, (key, _) in RUN_FLAGS.items()}
    keys.update(ALIASES)
    for f in dataclasses.fields(TrainConfig):
        if f.name not in ALIASES.values() and not _is_section(f.name):
            keys[f.name] = f.name
    return keys


def _is_section(name: str) -> bool:
    return name == SECTION or dataclasses.is_dataclass(typing.get_type_hints(TrainConfig)[name])


def _add_config_flags(parser: argparse.ArgumentParser) -> None:
    """One flag per top-level config field, typed from its annotation, helped by its docstring
    (the config's dataclasses are the single source of both)."""
    hints = typing.get_type_hints(TrainConfig)
    docs = {**field_docs(TrainConfig), **{f"her.{k}": v for k, v in field_docs(HerConfig).items()}}
    for dest, key in _flag_keys().items():
        if dest in RUN_FLAGS:
            parser.add_argument("--" + dest, help=RUN_FLAGS[dest][1])
            continue
        hint = hints[key] if "." not in key else typing.get_type_hints(HerConfig)[key[4:]]
        flag = "--" + dest.replace("_", "-")
        kwargs: dict[str, Any] = {"help": docs.get(key, ""), "dest": dest}
        choices = [r for r in getattr(hint, "__metadata__", ()) if isinstance(r, OneOf)]
        if choices:
            kwargs["metavar"] = "{" + ",".join(choices[0].choices) + "}"
        inner = [a for a in typing.get_args(hint) if a is not type(None)]
        base = inner[0] if typing.get_origin(hint) in (typing.Union, types.UnionType) else hint
        if base is bool:
            kwargs.update(action="store_true", default=None)
        elif typing.get_origin(base) is typing.Literal:
            # Shown, not enforced here: the config refuses other values in one line.
            kwargs["metavar"] = "{" + ",".join(typing.get_args(base)) + "}"
        elif base in (int, float):
            kwargs["type"] = base
        elif typing.get_origin(base) is tuple:
            kwargs.update(type=_parse_value, metavar="JSON")  # a list such as [0, 1]
        if key == "env_kwargs":
            kwargs["metavar"] = "JSON"
        parser.add_argument(flag, **kwargs)


def _nested_fields_help() -> str:
    """Every field of every section, as `--set` keys with their docstrings; the learner
    section's fields for each algo."""
    lines = ["config sections (set with --set KEY=VALUE):"]
    hints = typing.get_type_hints(TrainConfig)
    for f in dataclasses.fields(TrainConfig):
        if f.name != SECTION and _is_section(f.name):
            lines += _section_help(f.name, hints[f.name])
    for algo, spec in LEARNERS.items():
        lines.append(f"learner section of --algo {algo} ([learner] in a preset):")
        lines += _section_help(SECTION, spec.config)
    return "\n".join(lines)


def _section_help(name: str, cls: type) -> list[str]:
    docs, lines = field_docs(cls), []
    for sub in dataclasses.fields(cls):
        doc = docs.get(sub.name, "")
        default = getattr(cls(), sub.name)
        if dataclasses.is_dataclass(default):
            lines.append(f"  {name}.{sub.name}.*: {doc} (its fields as --algo {sub.name}'s)")
            continue
        lines.append(f"  {name}.{sub.name} = {default!r}" + (f": {doc}" if doc else ""))
    return lines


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
