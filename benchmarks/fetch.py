"""Train a Fetch preset over several seeds, evaluate each final policy on 100 episodes, and
record steps and wall seconds to a success threshold, by one protocol:

    python -m benchmarks.fetch --preset fetch-push

- **Report seeds** are 100-104 (`REPORT_SEEDS`, the default), seeds no screen or tuning run
  ever used; `TUNED_ON` lists the seeds each preset's recipe was screened on, and a report on
  one of those is refused. The summary JSON names both.
- **Every 10k env steps, 50 deterministic evaluation episodes** (`--eval-every`,
  `--eval-episodes`; the epoch is set to a whole number of cycles of that length); at the end,
  100 episodes of the final policy.
- The summary gives, per eval step, the mean over the seeds and its 95% bootstrap CI;
  **steps to the threshold = the first eval step where the mean over the seeds reaches it**;
  each seed's own first eval at or above it; the final 100-episode mean with its CI; update
  GFLOP per env step and TFLOP to the threshold; wall seconds and the machine.

    python -m benchmarks.fetch --preset fetch-reach --seeds 0 --threshold 0.95 --minutes 5

Writes benchmarks/results/fetch_<task>.json (one entry per seed under `seeds`, the protocol's
figures under `over_seeds`), fetch_<task>_s<seed>.csv per seed (env steps, wall seconds,
periodic eval success) and fetch_<task>.png (mean and its CI over seeds against env steps and
against wall seconds). Steps to a threshold do not depend on machine load, wall seconds do.

Each seed's entry also carries its update cost in machine-free units (benchmarks.flops):
`gflop_per_update`, `updates_per_env_step`, `gflop_per_env_step` and `update_tflop_to_threshold`
(gflop_per_env_step * steps_to_threshold / 1000), with the recipe read from the run's own
config.json (`overrides`: the keys that differ from the preset) and the `machine` it trained on.

    python -m benchmarks.fetch --preset fetch-push --tag TAG --summarize-only [--seeds 0,1]

re-summarises finished run directories under --runs without training (all PRESET-TAG_sN that
hold a final evaluation, unless --seeds names them), also when the seeds were trained by
separate invocations. A summary holds every finished seed of the tag: training one seed
(`--seeds 103`) adds it to the seeds summarised before. Run directories are not committed; a
seed whose directory is gone is summarised from what the last summary recorded of it (its
entry in fetch_<task>.json and its fetch_<task>_s<seed>.csv), so a tag's seeds can be
trained on different machines and summarised together.

A finished seed (one with final_eval_100.json) is never trained again: the same command run
twice only re-summarises it. A seed that was stopped part-way (Ctrl-C, SIGTERM, a crash, the
end of a session) continues from its checkpoint, bit for bit, because every run keeps its
replay storage in the checkpoint (`--save-storage`); its benchmark arguments are kept in
RUN/benchmark_args.json and a continuation with other arguments is refused. So a 2M-step
FetchSlide seed can be spread over several sittings by repeating one command.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import time
from pathlib import Path

from benchmarks.common import (
    RESULTS,
    cpu_model,
    evaluate,
    record_machine,
    resume_train,
    start_train,
    train_config,
)
from benchmarks.fetch_summary import (
    finished_seeds,
    plot_seeds,
    recorded_seeds,
    seed_entry,
    summarize,
    write_seed_csv,
)
from hindsight import tune
from hindsight.config import presets
from hindsight.runio.plots import read_progress

REPORT_SEEDS = (100, 101, 102, 103, 104)
"""The seeds results are reported on: no screen or tuning run of any preset used them."""
TUNED_ON: dict[str, tuple[int, ...]] = {
    "fetch-reach": (0, 1, 2),
    "fetch-push": (0, 1, 2, 3, 4),
    "fetch-push-3x256": (0, 1, 2),
    "fetch-push-fa": (0, 1, 2),
    "fetch-pickandplace": (0, 1, 2, 3),
    "fetch-pickandplace-grasp": (0, 1, 2),
    "fetch-slide": (0, 1, 2),
}
"""The seeds each preset's recipe was screened or tuned on: 0-2 for every preset, 3 and 4 for
the screens of variants of fetch-push (`hindsight tune --grid` and paired runs), and 3 for
fetch-pickandplace's screen of random first steps."""


def parse_stop_rule(text: str) -> tuple[int, float] | None:
    """`STEPS:SUCCESS` -> (steps, success); '' -> None; the rule of `hindsight tune`."""
    try:
        return tune.parse_stop_rule(text)
    except tune.TuneError as exc:
        raise SystemExit(str(exc)) from None


def hopeless(progress: Path, rule: tuple[int, float] | None) -> bool:
    """The screening rule fixed before the run starts, never a judgement made while watching
    (`hindsight.tune.hopeless`): True once the run has passed rule's env steps with no
    periodic eval above its success in the second half of those steps."""
    return tune.hopeless(tune.read_curve(progress), rule)


def parse_seeds(text: str) -> list[int]:
    """`100,101` -> [100, 101], or a one-line error naming the flag."""
    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise SystemExit(
            f"--seeds takes comma-separated integers, e.g. 100,101; got {text!r}"
        ) from None
    if not seeds or min(seeds) < 0:
        raise SystemExit(f"--seeds takes non-negative integers, e.g. 100,101; got {text!r}")
    return seeds


def cycle_steps(preset: str, sets: list[str]) -> int:
    """Env steps of one full-length collection cycle of the preset with `sets` applied:
    num_envs x episodes_per_cycle x the horizon (the config's, else the env's time limit)."""
    import gymnasium as gym

    from hindsight.envs.make import _register_builtin

    _register_builtin()
    args = ["--preset", preset]
    for item in sets:
        args += ["--set", item]
    config = train_config(args)
    horizon = config.horizon
    if horizon is None:
        horizon = gym.spec(config.env_id).max_episode_steps
    if not horizon:
        raise SystemExit(f"{config.env_id} has no time limit: give --eval-every 0")
    return config.num_envs * config.episodes_per_cycle * int(horizon)


def protocol_sets(args: argparse.Namespace) -> list[str]:
    """The `--set` items that make every epoch `--eval-every` env steps long and evaluate
    `--eval-episodes` episodes at its end; none with --eval-every 0 (the preset's epochs)."""
    if not args.eval_every:
        return []
    per_cycle = cycle_steps(args.preset, args.set)
    cycles, rest = divmod(args.eval_every, per_cycle)
    if rest or not cycles:
        raise SystemExit(
            f"--eval-every {args.eval_every} is not a whole number of collection cycles of "
            f"{per_cycle} env steps; give a multiple of {per_cycle}"
        )
    return [f"cycles_per_epoch={cycles}", f"eval_episodes={args.eval_episodes}"]


ARGS_FILE = "benchmark_args.json"
"""What a seed was started with (preset, seed, --set items, stop rule); a continuation must
match it."""


def launch(run: Path, seed: int, args: argparse.Namespace) -> subprocess.Popen[bytes]:
    """Start seed `seed` into a fresh `run`, or continue it from its checkpoint when `run`
    holds a stopped seed of the same arguments."""
    sets = [*protocol_sets(args), *args.set]
    recorded = {"preset": args.preset, "seed": seed, "set": sets, "stop_below": args.stop_below}
    limit = ["--set", f"time_limit_s={args.minutes * 60}"]
    if (run / "checkpoint.pt").exists():
        saved = run / ARGS_FILE
        if not saved.exists():
            raise SystemExit(
                f"{run} holds a stopped run without {ARGS_FILE} (started by an older "
                f"benchmarks.fetch): continue it with `hindsight train --resume {run}`, or "
                "delete it to start the seed again"
            )
        before = json.loads(saved.read_text())
        if before != recorded:
            raise SystemExit(
                f"{run} was started with {before}, not {recorded}: repeat its arguments to "
                "continue it, or give another --tag"
            )
        print(f"{run.name}: continuing from its checkpoint", flush=True)
        note_sitting(run)
        return resume_train(run, ["--progress", "lines", *limit])
    train = ["--preset", args.preset, "--seed", str(seed), "--progress", "lines", *limit]
    train.append("--save-storage")  # a stopped seed continues bit for bit
    for item in sets:
        train += ["--set", item]
    proc = start_train(run, train)
    (run / ARGS_FILE).write_text(json.dumps(recorded, indent=2) + "\n")
    note_sitting(run)
    return proc


def note_sitting(run: Path) -> None:
    """Append this start to RUN/sittings.jsonl (when, which CPU, from which env step), so the
    wall seconds of a seed spread over several sittings say which machines they came from."""
    progress = run / "progress.csv"
    data = read_progress(progress) if progress.exists() else None
    steps = int(data["env_steps"][-1]) if data and len(data["env_steps"]) else 0
    line = {"started": time.strftime("%Y-%m-%dT%H:%M:%S"), "cpu": cpu_model(), "from_step": steps}
    with open(run / "sittings.jsonl", "a") as handle:
        handle.write(json.dumps(line) + "\n")


def train_seed(proc: subprocess.Popen[bytes], run: Path, rule: tuple[int, float] | None) -> bool:
    """Wait for one seed's training `proc`; stop it when `rule` says the run is hopeless
    (SIGTERM: a job started in the background ignores SIGINT), then wait for its checkpoint.
    Returns whether it was stopped by the rule."""
    stopped = False
    while proc.poll() is None:
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            if not stopped and hopeless(run / "progress.csv", rule):
                stopped = True
                print(f"{run.name}: stop rule {rule} met; stopping", flush=True)
                proc.send_signal(signal.SIGTERM)
    if proc.returncode != 0 and not stopped:
        raise SystemExit(f"training failed (exit {proc.returncode}); see {run / 'train.log'}")
    return stopped


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="fetch-push")
    parser.add_argument(
        "--seeds",
        default=None,
        help="comma-separated seeds to train (default the report seeds 100-104); with "
        "--summarize-only, the seeds to summarise (default every finished or recorded seed)",
    )
    parser.add_argument(
        "--eval-every",
        type=int,
        default=10_000,
        help="env steps between periodic evaluations (0: the preset's epochs)",
    )
    parser.add_argument(
        "--eval-episodes", type=int, default=50, help="episodes of each periodic evaluation"
    )
    parser.add_argument(
        "--tuned-on",
        default=None,
        help="comma-separated seeds the recipe was screened or tuned on (default: TUNED_ON)",
    )
    parser.add_argument("--minutes", type=float, default=60.0, help="wall budget per seed")
    parser.add_argument("--threshold", type=float, default=0.9)
    parser.add_argument("--episodes", type=int, default=100, help="final evaluation episodes")
    parser.add_argument("--set", action="append", default=[], help="passed to hindsight train")
    parser.add_argument("--runs", default=str(RESULTS / "runs"), help="run directories root")
    parser.add_argument("--results", default=str(RESULTS), help="where JSON, CSV, PNG go")
    parser.add_argument(
        "--tag", default="", help="names a variant: runs PRESET-TAG_sN, writes fetch_TASK-TAG.*"
    )
    parser.add_argument(
        "--stop-below",
        default="",
        help="STEPS:SUCCESS: stop a seed whose periodic eval stayed <= SUCCESS "
        "from STEPS/2 to STEPS",
    )
    parser.add_argument(
        "--summarize-only", action="store_true", help="skip training and evaluation"
    )
    return parser.parse_args()


def finished(run: Path) -> bool:
    """Whether `run` holds a trained seed with its final evaluation."""
    return (run / "final_eval_100.json").exists()


def train_and_evaluate(run: Path, seed: int, args: argparse.Namespace) -> None:
    """Train one seed (output in RUN/train.log), evaluate its final policy and record the
    machine it ran on, all inside RUN, so the run can be summarised again later on its own.
    A finished seed is left alone; a stopped one continues (see the module docstring)."""
    if finished(run):
        print(f"{run.name}: finished earlier; kept as it is", flush=True)
        return
    rule = parse_stop_rule(args.stop_below)
    stopped = train_seed(launch(run, seed, args), run, rule)
    final: dict[str, object] = {**evaluate(run, args.episodes), "stopped_by_rule": stopped}
    final["stop_rule"] = args.stop_below or None
    (run / "final_eval_100.json").write_text(json.dumps(final))
    config = json.loads((run / "config.json").read_text())
    sittings = run / "sittings.jsonl"
    extra = {}
    if sittings.exists():
        extra["sittings"] = [json.loads(line) for line in sittings.read_text().splitlines()]
    record_machine(run, int(config["torch_threads"]), str(config["device"]), **extra)


def main() -> None:
    args = parse_args()
    parse_stop_rule(args.stop_below)  # a bad rule fails before any training
    try:
        env_id = str(presets.load(args.preset).get("env_id", "FetchReach-v4"))
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    task = env_id.split("-")[0].lower() + (f"-{args.tag}" if args.tag else "")
    name = args.preset + (f"-{args.tag}" if args.tag else "")
    root, results = Path(args.runs), Path(args.results)
    recorded = recorded_seeds(results, task)
    if args.seeds is not None:
        seeds = parse_seeds(args.seeds)
    elif args.summarize_only:
        seeds = sorted({*finished_seeds(root, name), *recorded})
    else:
        seeds = list(REPORT_SEEDS)
    tuned = parse_seeds(args.tuned_on) if args.tuned_on else list(TUNED_ON.get(args.preset, ()))
    if set(seeds) & set(tuned) and not args.summarize_only:
        raise SystemExit(
            f"seeds {sorted(set(seeds) & set(tuned))} tuned the {args.preset} recipe, so they "
            f"cannot report it; use the report seeds {','.join(map(str, REPORT_SEEDS))}"
        )
    runs = {seed: root / f"{name}_s{seed}" for seed in seeds}
    if args.summarize_only:
        missing = [r.name for s, r in runs.items() if not finished(r) and s not in recorded]
        if missing or not runs:
            raise SystemExit(
                f"no finished run (final_eval_100.json) for {missing or name} in {root}, "
                f"nor a record of it in {results / f'fetch_{task}.json'}"
            )
    else:
        for seed, run in runs.items():
            train_and_evaluate(run, seed, args)
        # The summary holds every finished seed of the tag, not only those trained now.
        for seed in [*finished_seeds(root, name), *recorded]:
            runs.setdefault(seed, root / f"{name}_s{seed}")
    results.mkdir(parents=True, exist_ok=True)
    entries, curves, at_hand = [], [], []
    for seed, run in sorted(runs.items()):
        csv_path = results / f"fetch_{task}_s{seed}.csv"
        if finished(run):
            entries.append(seed_entry(run, seed, args.preset, args.threshold))
            write_seed_csv(run, csv_path)
            at_hand.append(run)
        else:
            print(f"seed {seed}: no run directory at {run}; summarised from {csv_path}", flush=True)
            entries.append(recorded[seed])
        curves.append(read_progress(csv_path))  # the seed's CSV, written just now or before
    figures = summarize(env_id, args.preset, args.tag, args.threshold, entries, curves, at_hand)
    figures = {
        **figures,
        "tuning_seeds": tuned,
        "seeds_untuned": not set(runs) & set(tuned),
    }
    (results / f"fetch_{task}.json").write_text(json.dumps(figures, indent=2) + "\n")
    plot_seeds(curves, results / f"fetch_{task}.png", f"{env_id} preset {args.preset}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
