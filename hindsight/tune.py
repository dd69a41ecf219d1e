"""Search a preset's settings with Optuna: each trial trains `hindsight train` with sampled
`--set` overrides for a fixed step budget, on one or more seeds at once, and scores the mean
over its periodic evals of the mean success over its seeds (the area under its learning curve,
so a recipe that learns sooner scores higher; `--score final` takes the last eval instead).

    hindsight tune --preset fetch-push --steps 100000 --trials 20 --out runs/tune-push \\
        --param learner.critic_lr=float:3e-4:3e-3:log --param replay.n_step=int:1:5 \\
        --param learner.layer_norm=choice:true,false --stop-below 60000:0.2

The study lives in an SQLite file (OUT/study.db unless --storage names another): repeating a
stopped command resumes the search, and two processes given the same file share it. Finished
trials (complete or pruned) are kept and never rerun; a trial left running by a search that
was stopped or killed is failed (a killed one once its heartbeat stops) and is tried again,
once, with the same settings when a search next opens the study.

The stop rule (`--stop-below STEPS:SUCCESS`) is fixed when the study is created, before any
trial runs: the pruner stops a trial once it has passed STEPS env steps with no eval above
SUCCESS from STEPS/2 on. A later command with another rule, budget, seeds or space is refused.

`--grid` tries every combination of the choices once, in place of TPE's draws: a screen of
named candidates. Two processes sharing a grid study each take a combination no one has begun.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hindsight.config import ConfigError

if TYPE_CHECKING:
    import optuna
    from optuna.trial import TrialState

EPS = 1e-6
"""Success rates are means of float32 flags: 0.2 may be stored as 0.19999999."""
HEARTBEAT_S = 20
"""A running trial's heartbeat interval; one silent for GRACE_S is taken as dead."""
GRACE_S = 60
POLL_S = 2.0
"""How often a trial reads its seeds' progress.csv."""


class TuneError(ConfigError):
    """A bad tuning argument or a failed trial; the CLI prints it as one line (exit 2)."""


@dataclass(frozen=True)
class Param:
    """One searched config key: a float or int range (log-scaled or not), or choices."""

    key: str
    kind: str
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    choices: tuple[str, ...] = ()

    def suggest(self, trial: optuna.Trial) -> str:
        """The `--set` value this trial tries, as text the CLI parses."""
        if self.kind == "choice":
            return str(trial.suggest_categorical(self.key, list(self.choices)))
        if self.kind == "int":
            return str(trial.suggest_int(self.key, int(self.low), int(self.high), log=self.log))
        return repr(trial.suggest_float(self.key, self.low, self.high, log=self.log))


def parse_param(text: str) -> Param:
    """`KEY=float:LO:HI[:log]`, `KEY=int:LO:HI[:log]` or `KEY=choice:A,B,...` -> Param."""
    hint = (
        f"--param takes KEY=float:LO:HI[:log], KEY=int:LO:HI[:log] or KEY=choice:A,B; got {text!r}"
    )
    key, _, spec = text.partition("=")
    kind, _, rest = spec.partition(":")
    if not key or not rest:
        raise TuneError(hint)
    if kind == "choice":
        choices = tuple(c for c in rest.split(",") if c)
        if len(choices) < 2:
            raise TuneError(f"{hint} (a choice needs two values or more)")
        return Param(key, kind, choices=choices)
    if kind not in ("float", "int"):
        raise TuneError(hint)
    parts = rest.split(":")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
        raise TuneError(hint)
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise TuneError(hint) from None
    if not low < high or (len(parts) == 3 and low <= 0):
        raise TuneError(f"{hint} (LO < HI, and LO > 0 on a log scale)")
    return Param(key, kind, low, high, log=len(parts) == 3)


def parse_stop_rule(text: str) -> tuple[int, float] | None:
    """`STEPS:SUCCESS` -> (steps, success); '' -> None."""
    if not text:
        return None
    try:
        steps, success = text.split(":")
        return int(float(steps)), float(success)
    except ValueError:
        raise TuneError(f"--stop-below takes STEPS:SUCCESS, e.g. 60000:0.2; got {text!r}") from None


def hopeless(curve: dict[int, float], rule: tuple[int, float] | None) -> bool:
    """The stop rule: True once the curve has passed rule's env steps with no eval above its
    success in the second half of those steps (the first evals of an untrained policy can
    score by chance, so they do not count)."""
    if rule is None or not curve or max(curve) < rule[0]:
        return False
    late = [success for steps, success in curve.items() if steps > rule[0] / 2]
    return bool(late) and max(late) <= rule[1] + EPS


def stop_rule_pruner(rule: tuple[int, float] | None) -> optuna.pruners.BasePruner:
    """The pruner that applies `rule` to a trial's reported curve (env steps -> mean eval
    success over its seeds); None never prunes."""
    import optuna

    class StopRulePruner(optuna.pruners.BasePruner):
        def prune(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> bool:
            return hopeless(dict(trial.intermediate_values), rule)

    return StopRulePruner()


def read_curve(progress: Path) -> dict[int, float]:
    """env steps -> eval success of one seed's progress.csv so far ({} before its first row)."""
    from hindsight.runio.plots import read_progress

    if not progress.exists():
        return {}
    data = read_progress(progress)
    if not data:
        return {}
    return {
        int(s): float(v) for s, v in zip(data["env_steps"], data["eval_success_rate"], strict=True)
    }


def mean_curve(curves: list[dict[int, float]]) -> dict[int, float]:
    """The mean over seeds at each eval step every seed has reached."""
    common = set.intersection(*(set(c) for c in curves)) if curves else set()
    return {s: sum(c[s] for c in curves) / len(curves) for s in sorted(common)}


def score(curve: dict[int, float], kind: str) -> float:
    """A finished trial's score: the mean of its evals (auc) or its last one (final)."""
    if not curve:
        raise TuneError("the trial logged no evaluation: raise --steps past one epoch")
    values = [curve[s] for s in sorted(curve)]
    return values[-1] if kind == "final" else sum(values) / len(values)


class Search:
    """One study's settings and its trials' runs (OUT/trial_N/sSEED)."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.out = Path(args.out)
        self.params = [parse_param(p) for p in args.param]
        self.rule = parse_stop_rule(args.stop_below)
        self.seeds = _seeds(args.seeds)
        if not self.params:
            raise TuneError("give at least one --param KEY=RANGE to search")
        if args.grid and any(p.kind != "choice" for p in self.params):
            raise TuneError(
                "--grid tries every combination of choices: give each --param as KEY=choice:A,B"
            )
        self.settings = {
            "preset": args.preset,
            "steps": args.steps,
            "seeds": self.seeds,
            "set": list(args.set),
            "param": list(args.param),
            "stop_below": args.stop_below,
            "score": args.score,
            "grid": args.grid,
        }

    def grid_size(self) -> int:
        """How many combinations a grid search holds (1 when the search is not a grid)."""
        return math.prod(len(p.choices) for p in self.params) if self.args.grid else 1

    def sampler(self) -> optuna.samplers.BaseSampler:
        """TPE, or the grid sampler with --grid: it hands each combination to one trial only,
        also when two processes share the study."""
        import optuna

        if self.args.grid:
            space = {p.key: list(p.choices) for p in self.params}
            return optuna.samplers.GridSampler(space, seed=self.args.sampler_seed)
        return optuna.samplers.TPESampler(seed=self.args.sampler_seed)

    def train_args(self, seed: int, sets: list[str]) -> list[str]:
        args = [
            "--seed",
            str(seed),
            "--progress",
            "lines",
            "--set",
            f"total_steps={self.args.steps}",
        ]
        if self.args.preset:
            args = ["--preset", self.args.preset, *args]
        for item in [*self.args.set, *sets]:
            args += ["--set", item]
        return args

    def objective(self, trial: optuna.Trial) -> float:
        import optuna

        sets = [f"{p.key}={p.suggest(trial)}" for p in self.params]
        home = self.out / f"trial_{trial.number}"
        procs = [self.start(home / f"s{seed}", self.train_args(seed, sets)) for seed in self.seeds]
        reported: set[int] = set()
        try:
            while True:
                running = any(p.poll() is None for p in procs)
                curve = mean_curve(
                    [read_curve(home / f"s{s}" / "progress.csv") for s in self.seeds]
                )
                for steps in sorted(set(curve) - reported):
                    trial.report(curve[steps], steps)
                    reported.add(steps)
                if reported and trial.should_prune():
                    self.stop(procs)
                    print(f"trial {trial.number}: pruned at {max(reported)} env steps", flush=True)
                    raise optuna.TrialPruned()
                if not running:
                    break
                time.sleep(POLL_S)
        except BaseException:
            self.stop(procs)
            raise
        failed = [(s, p.returncode) for s, p in zip(self.seeds, procs, strict=True) if p.returncode]
        if failed:
            seed, code = failed[0]
            log = home / f"s{seed}" / "train.log"
            raise TuneError(f"trial {trial.number} seed {seed} failed (exit {code}); see {log}")
        value = score(curve, self.args.score)
        print(f"trial {trial.number}: {self.args.score} {value:.4f}  {' '.join(sets)}", flush=True)
        return value

    @staticmethod
    def start(run: Path, args: list[str]) -> subprocess.Popen[bytes]:
        run.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "hindsight", "train", "--out", str(run), "--overwrite", *args]
        log = open(run / "train.log", "wb")  # noqa: SIM115 (closed with the process)
        log.write((" ".join(cmd) + "\n").encode())
        log.flush()
        return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)

    @staticmethod
    def stop(procs: list[subprocess.Popen[bytes]]) -> None:
        for proc in procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in procs:
            try:
                proc.wait(timeout=120)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise TuneError(f"--seeds takes comma-separated integers, e.g. 0,1; got {text!r}") from None
    if not seeds:
        raise TuneError(f"--seeds takes comma-separated integers, e.g. 0,1; got {text!r}")
    return seeds


def open_study(search: Search, storage_path: Path) -> optuna.Study:
    """The study of `storage_path`, created with this search's settings or resumed when they
    match the ones it was created with."""
    import optuna
    from optuna.storages import RDBStorage

    storage_path.parent.mkdir(parents=True, exist_ok=True)
    url = f"sqlite:///{storage_path}"
    storage = RDBStorage(url, heartbeat_interval=HEARTBEAT_S, grace_period=GRACE_S)
    study = optuna.create_study(
        storage=storage,
        study_name=search.args.study,
        direction="maximize",
        load_if_exists=True,
        sampler=search.sampler(),
        pruner=stop_rule_pruner(search.rule),
    )
    retry_interrupted(study)
    before = study.user_attrs.get("settings")
    if before is None:
        study.set_user_attr("settings", search.settings)
    elif before != search.settings:
        raise TuneError(
            f"study {search.args.study!r} in {storage_path} was created with {before}, not "
            f"{search.settings}: repeat its arguments to resume it, or give another --study"
        )
    return study


def retry_interrupted(study: optuna.Study) -> None:
    """Queue once more, with the same settings, each trial a stop or a crash left failed
    (Ctrl-C, SIGTERM, a killed search), so an interrupted search loses none of its plan."""
    import optuna
    from optuna.trial import TrialState

    optuna.storages.fail_stale_trials(study)
    retried = set(study.user_attrs.get("retried", []))
    failed = study.get_trials(deepcopy=False, states=(TrialState.FAIL,))
    for trial in failed:
        if trial.number not in retried and trial.params:
            study.enqueue_trial(trial.params)
            retried.add(trial.number)
    study.set_user_attr("retried", sorted(retried))


def count(study: optuna.Study, *states: TrialState) -> int:
    """How many of the study's trials are in any of these states."""
    return len(study.get_trials(deepcopy=False, states=states))


def finished(study: optuna.Study) -> int:
    from optuna.trial import TrialState

    return count(study, TrialState.COMPLETE, TrialState.PRUNED)


def begun(study: optuna.Study) -> int:
    from optuna.trial import TrialState

    return count(study, TrialState.COMPLETE, TrialState.PRUNED, TrialState.RUNNING)


def best_overrides(study: optuna.Study) -> dict[str, Any]:
    """The best complete trial: its number, score and `--set` items."""
    best = study.best_trial
    return {
        "trial": best.number,
        "score": best.value,
        "set": [f"{k}={v}" for k, v in best.params.items()],
    }


def run(args: argparse.Namespace) -> int:
    """`hindsight tune`: trials until the study holds --trials finished ones, then the best."""
    import importlib.util
    import warnings

    if importlib.util.find_spec("optuna") is None:
        raise TuneError("hindsight tune needs Optuna: pip install 'hindsight-rl[tune]'")
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    # Heartbeats and stale-trial checks are marked experimental; the search relies on them.
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    search = Search(args)
    storage_path = Path(args.storage) if args.storage else search.out / "study.db"
    study = open_study(search, storage_path)
    done = finished(study)
    if done:
        print(f"study {args.study!r}: {done} finished trial(s) kept from {storage_path}")
    # A grid process stops once every combination has begun somewhere: none runs twice.
    progress = begun if args.grid else finished
    wanted = min(args.trials, search.grid_size()) if args.grid else args.trials
    while progress(study) < wanted:
        study.optimize(search.objective, n_trials=1, catch=())
    try:
        best = best_overrides(study)
    except ValueError:
        from optuna.trial import TrialState

        running = count(study, TrialState.RUNNING)
        later = f"; {running} still running in another process" if running else ""
        print(f"no trial has completed: {finished(study)} pruned by the stop rule{later}")
        return 0
    (search.out / "best.json").write_text(json.dumps(best, indent=2) + "\n")
    print(f"best: trial {best['trial']}, {args.score} {best['score']:.4f}")
    print(" ".join(f"--set {item}" for item in best["set"]))
    return 0


def add_parser(sub: argparse._SubParsersAction[Any]) -> None:
    """The `tune` command's flags (the CLI imports optuna only when it runs)."""
    tune = sub.add_parser(
        "tune",
        help="search a preset's settings with Optuna within a step budget",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    tune.add_argument("--preset", help="the recipe to start from (see `hindsight presets`)")
    tune.add_argument("--steps", type=int, required=True, help="env steps of each trial")
    tune.add_argument(
        "--trials", type=int, default=20, help="finished trials the study should hold"
    )
    tune.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=RANGE",
        help="a searched key: KEY=float:LO:HI[:log], KEY=int:LO:HI[:log] or KEY=choice:A,B",
    )
    tune.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a fixed override for every trial, e.g. --set env_id=MyEnv-v0",
    )
    tune.add_argument("--seeds", default="0", help="comma-separated seeds trained per trial")
    tune.add_argument("--stop-below", default="", metavar="STEPS:SUCCESS", help="the stop rule")
    tune.add_argument("--score", choices=["auc", "final"], default="auc")
    tune.add_argument("--out", default="runs/tune", help="trial runs, study.db and best.json")
    tune.add_argument("--storage", help="the SQLite file of the study (default OUT/study.db)")
    tune.add_argument("--study", default="tune", help="the study's name in its storage")
    tune.add_argument(
        "--grid",
        action="store_true",
        help="try every combination of the choices once (all --param must be choices)",
    )
    tune.add_argument("--sampler-seed", type=int, default=0, help="seeds the sampler")
