"""Every bad input is refused with exit status 2 and one line on stderr that names the problem
and the fix: no traceback, no training, and nothing left behind for a later --resume to trip on.

Each case runs `hindsight.cli.main` in-process and fails before any env trains; a few run as
real subprocesses to prove the exit status a shell sees.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import torch

from hindsight.cli import main
from hindsight.config import TrainConfig
from hindsight.training.runs import train

BIT = ["--env", "BitFlipping-v0", "--env-kwargs", '{"n_bits": 4}', "--algo", "dqn"]
"""A run that would train in a second if the input were good."""
NO_KWARGS = ["--env-kwargs", "{}"]
TD = "replay.prioritized is not supported with algo {algo}: it needs a learner that reports"

TRAIN_CASES = [
    # (id, flags after `train` + BIT, problem, fix)
    ("horizon-0", ["--horizon", "0"], "horizon must be >= 1", "leave it out"),
    ("horizon-negative", ["--horizon", "-3"], "horizon must be >= 1", "leave it out"),
    ("horizon-1-default-gamma", ["--horizon", "1"], "horizon 1 leaves the default gamma", "gamma"),
    ("horizon-not-int", ["--horizon", "abc"], "invalid int value: 'abc'", "--help"),
    ("torch-threads-0", ["--torch-threads", "0"], "torch_threads must be >= 1", "give a value"),
    ("eval-episodes-0", ["--set", "eval_episodes=0"], "eval_episodes must be >= 1", "give a"),
    (
        "updates-negative",
        ["--set", "updates_per_cycle=-1"],
        "updates_per_cycle must be >= 0",
        "give",
    ),
    ("buffer-0", ["--set", "buffer_size=0"], "buffer_size must be >= 1", "give a value"),
    ("buffer-negative", ["--set", "buffer_size=-100"], "buffer_size must be >= 1", "give"),
    ("buffer-under-episode", ["--set", "buffer_size=3"], "less than one episode", "N >= 4"),
    ("buffer-vs-horizon", ["--horizon", "8", "--set", "buffer_size=5"], "one episode", "N >= 8"),
    (
        "dqn-gamma-2",
        ["--set", "learner.gamma=2"],
        "learner.gamma must be in (0, 1]",
        "give a value",
    ),
    (
        "dqn-gamma-0",
        ["--set", "learner.gamma=0"],
        "learner.gamma must be in (0, 1]",
        "give a value",
    ),
    ("gamma-1-clipped", ["--set", "learner.gamma=1"], "target clip", "clip_target=false"),
    ("device-gpu0", ["--device", "gpu0"], "not a torch device", "use cpu"),
    ("seed-negative", ["--seed", "-1"], "seed must be >= 0", "give a value"),
    ("num-envs-0", ["--num-envs", "0"], "num_envs must be >= 1", "give a value"),
    ("batch-0", ["--batch-size", "0"], "batch_size must be >= 1", "give a value"),
    ("total-steps-0", ["--total-steps", "0"], "total_steps must be >= 1", "give a value"),
    ("replay-k-negative", ["--replay-k", "-1"], "replay_k must be >= 0", "relabeling off"),
    ("strategy-typo", ["--strategy", "futur"], "unknown strategy 'futur'", "choose one of"),
    ("algo-unknown", ["--algo", "a2c"], "unknown algo 'a2c'", "choose one of"),
    ("lr-0", ["--set", "learner.lr=0"], "learner.lr must be > 0", "give a value"),
    ("lr-nan", ["--set", "learner.lr=NaN"], "learner.lr must be a finite number", "finite value"),
    (
        "gcsl-lr-negative",
        ["--algo", "gcsl", "--set", "learner.lr=-1"],
        "learner.lr must be > 0",
        "give",
    ),
    (
        "gcsl-gamma-2",
        ["--algo", "gcsl", "--set", "learner.gamma=2"],
        "learner.gamma must be in",
        "give",
    ),
    (
        "random-eps-1.5",
        ["--algo", "gcsl", "--set", "learner.random_eps=1.5"],
        "a probability in [0, 1]",
        "give",
    ),
    ("epsilon-2", ["--set", "learner.epsilon_start=2"], "a probability in [0, 1]", "give a value"),
    ("td3-tau-0", ["--set", "learner.tau=0"], "learner.tau must be in (0, 1]", "give a value"),
    (
        "sac-log-std",
        ["--algo", "sac", "--set", "learner.log_std_bounds=[2,-2]"],
        "low < high",
        "e.g.",
    ),
    ("cycles-0", ["--set", "cycles_per_epoch=0"], "cycles_per_epoch must be >= 1", "give"),
    ("episodes-per-cycle-0", ["--set", "episodes_per_cycle=0"], "must be >= 1", "give"),
    ("checkpoint-every-negative", ["--set", "checkpoint_every=-1"], "must be >= 0", "give"),
    ("workers-0", ["--workers", "0"], "workers must be >= 1", "give a value"),
    ("time-limit-negative", ["--set", "time_limit_s=-5"], "time_limit_s must be > 0", "give"),
    ("normalizer-clip-0", ["--set", "normalizer.clip=0"], "normalizer.clip must be > 0", "give"),
    ("hidden-size-0", ["--set", "learner.hidden_sizes=[0]"], "positive layer widths", "e.g."),
    ("hidden-sizes-scalar", ["--set", "learner.hidden_sizes=16"], "must be a list", "e.g."),
    ("section-not-table", ["--set", "learner=3"], "learner must be a table of fields", "e.g."),
    ("unknown-key", ["--set", "nosuchkey=1"], "unknown config key 'nosuchkey'", "spelling"),
    ("wrong-type", ["--set", "batch_size=big"], "batch_size must be of type int", "give"),
    ("bool-for-int", ["--set", "batch_size=true"], "must be an integer", "whole number"),
    ("set-without-equals", ["--set", "batch_size"], "--set expects KEY=VALUE", "KEY=VALUE"),
    ("env-kwargs-not-json", ["--env-kwargs", "{n_bits: 4}"], "must be a JSON object", "JSON"),
    ("env-kwargs-list", ["--env-kwargs", "[4]"], "env_kwargs must be a JSON object", "e.g."),
    ("vector-mode", ["--set", "vector_mode=threads"], "unknown vector_mode", "choose one of"),
    ("reward-kind", ["--reward", "dense"], "unknown reward.kind 'dense'", "choose"),
    ("dqn-loss", ["--set", "learner.loss=l1"], "unknown learner.loss 'l1'", "choose one of"),
    ("progress-choice", ["--progress", "fancy"], "unknown progress 'fancy'", "choose one of"),
    *[
        (
            f"{algo}-prioritized",
            ["--algo", algo, "--set", "replay.prioritized=true"],
            TD.format(algo=algo),
            "drop",
        )
        for algo in ("gcsl", "ppo", "coop")
    ],
    ("unknown-flag", ["--epochs", "3"], "unrecognized arguments: --epochs", "--help"),
    ("preset-unknown", ["--preset", "fetch-rech"], "unknown preset 'fetch-rech'", "available"),
    (
        "env-unknown",
        ["--env", "NoSuchEnv-v9", *NO_KWARGS],
        "not registered",
        "Give a registered id",
    ),
    (
        "env-entry-point",
        ["--env", "tests.toy_envs:Nope", *NO_KWARGS],
        "has no env class and registers no env id 'Nope'",
        "give 'tests.toy_envs:ClassName' or 'tests.toy_envs:EnvId'",
    ),
    (
        "env-not-goal-env",
        ["--env", "tests.toy_envs:FlatObsEnv", *NO_KWARGS],
        "needs a Dict space",
        "Wrap",
    ),
    (
        "env-reward-scalar",
        ["--env", "tests.toy_envs:ScalarRewardEnv", *NO_KWARGS],
        "vectorised",
        "vectori",
    ),
    ("env-no-horizon", ["--env", "CartPole-v1", *NO_KWARGS], "needs a Dict space", "goal adapter"),
]
if not torch.cuda.is_available():
    TRAIN_CASES.append(("device-cuda", ["--device", "cuda"], "sees no CUDA GPU", "--device cpu"))

OUT_CASES = [
    # (id, how --out is spoiled, problem, fix)
    ("out-is-file", "file", "is an existing file", "give a directory"),
    ("out-under-file", "under-file", "lies under the file", "give a path under a directory"),
    ("out-unwritable", "sysfs", "is not writable", "give a directory you can write to"),
    ("out-read-only", "read-only", "is not writable", "give a directory you can write to"),
]

RESUME_CASES = [
    # (id, run to resume, how it is spoiled, extra flags, problem, fix)
    ("resume-other-algo", "ddpg", None, ["--algo", "td3"], "with algo='td3'", "drop that flag"),
    ("resume-other-env", "ddpg", None, ["--env", "FetchReach-v4"], "env_id=", "fresh --out"),
    (
        "resume-other-net",
        "dqn",
        None,
        ["--set", "learner.hidden_sizes=[8]"],
        "hidden_sizes",
        "drop",
    ),
    ("resume-horizon", "dqn", None, ["--horizon", "9"], "with horizon=9", "drop that flag"),
    ("resume-other-spaces", "dqn", None, ["--env-kwargs", '{"n_bits": 5}'], "env_kwargs", "fresh"),
    ("resume-lr", "ddpg", None, ["--set", "learner.actor_lr=1e6"], "learning rates", "fresh --out"),
    ("resume-bad-value", "dqn", None, ["--total-steps", "-5"], "total_steps must be", "give"),
    ("resume-cuda", "dqn", None, ["--device", "gpu0"], "not a torch device", "use cpu"),
    ("resume-no-checkpoint", "dqn", "no-checkpoint", [], "no checkpoint at", "train first"),
    ("resume-corrupt", "dqn", "corrupt", [], "not a hindsight checkpoint", "for safety"),
    ("resume-foreign-file", "dqn", "foreign", [], "not a hindsight checkpoint", "not a"),
    ("resume-version", "dqn", "version", [], "checkpoint version 99", "reads version"),
    ("resume-copied-checkpoint", "ddpg", "dqn-checkpoint", [], "copied from another run", "put"),
    ("resume-other-progress", "dqn", "progress", [], "from different runs", "put back"),
    ("resume-binary-progress", "dqn", "progress-bytes", [], "progress.csv is damaged", "aside"),
    ("resume-garbled-config", "dqn", "garbled-config", [], "not a JSON config", "restore it"),
]

OTHER_CASES = [
    # (id, argv with {run} for a trained run / {bad} for a spoiled one, spoil, problem, fix)
    ("eval-episodes-0", ["eval", "{run}", "--episodes", "0"], None, "--episodes must be", "e.g."),
    ("eval-episodes-neg", ["eval", "{run}", "--episodes", "-2"], None, "must be >= 1", "e.g."),
    ("eval-missing-run", ["eval", "{bad}"], "no-checkpoint", "no checkpoint at", "train first"),
    ("video-fps-0", ["video", "{run}", "--fps", "0"], None, "--fps must be >= 1", "e.g."),
    ("video-episodes-0", ["video", "{run}", "--episodes", "0"], None, "must be >= 1", "e.g."),
    ("video-suffix", ["video", "{run}", "-o", "{tmp}/a.avi"], None, ".mp4 or .gif", "end in"),
    ("plot-not-a-dir", ["plot", "{tmp}/nothing"], None, "is not a directory", "give"),
    ("plot-no-config", ["plot", "{bad}"], "no-config", "has no config.json", "run directory"),
    ("plot-config-list", ["plot", "{bad}"], "config-list", "holds a JSON list", "restore it"),
    ("plot-config-garbled", ["plot", "{bad}"], "garbled-config", "is not valid JSON", "restore"),
    ("plot-no-progress", ["plot", "{bad}"], "no-progress", "has no progress.csv", "run dir"),
    ("plot-columns", ["plot", "{bad}"], "progress-columns", "lacks the column(s)", "give the"),
    ("plot-non-number", ["plot", "{bad}"], "progress-text", "non-number 'lots'", "fix or delete"),
    ("plot-empty", ["plot", "{bad}"], "progress-empty", "holds no rows", "after the first epoch"),
    ("plot-header-only", ["plot", "{bad}"], "progress-header", "holds no rows", "after the"),
    ("plot-x-choice", ["plot", "{run}", "--x", "epochs"], None, "invalid choice", "--help"),
    ("no-command", [], None, "the following arguments are required", "--help"),
]


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """One tiny DQN run on bit flipping and one tiny DDPG run on a toy point env."""
    root = tmp_path_factory.mktemp("trained")
    tiny: dict[str, Any] = dict(
        num_envs=2, cycles_per_epoch=2, updates_per_cycle=2, eval_episodes=2
    )
    tiny.update(progress="none", save_storage=True)
    train(
        TrainConfig(
            env_id="BitFlipping-v0",
            env_kwargs={"n_bits": 4},
            algo="dqn",
            total_steps=32,
            out=str(root / "dqn"),
            **tiny,
        )
    )
    point = TrainConfig(env_id="tests.toy_envs:PointGoalEnv", algo="ddpg", total_steps=80, **tiny)
    train(replace_out(point, root / "ddpg"))
    return {"dqn": root / "dqn", "ddpg": root / "ddpg"}


def replace_out(config: TrainConfig, out: Path) -> TrainConfig:
    from hindsight.config import replace

    return replace(config, {"out": str(out), "learner.hidden_sizes": [16, 16]})


def run_cli(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's usage errors
        return int(exc.code or 0)


def fill(arg: str, names: dict[str, str]) -> str:
    for key, value in names.items():
        arg = arg.replace("{" + key + "}", value)
    return arg


def tree(root: Path) -> dict[str, str]:
    """Every file under `root` with a hash of its bytes: what a command left behind."""
    return {
        str(p.relative_to(root)): hashlib.sha1(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def assert_refused(capsys, argv: list[str], problem: str, fix: str, root: Path) -> None:
    before = tree(root)
    status = run_cli(argv)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert status == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("hindsight: error: "), err
    assert "Traceback" not in err
    assert problem in lines[0], lines[0]
    assert fix in lines[0], lines[0]
    assert tree(root) == before  # no run directory, no half-written file, nothing changed


@pytest.mark.parametrize(
    ("flags", "problem", "fix"), [c[1:] for c in TRAIN_CASES], ids=[c[0] for c in TRAIN_CASES]
)
def test_a_bad_train_flag_is_one_line_and_trains_nothing(capsys, tmp_path, flags, problem, fix):
    out = tmp_path / "run"
    argv = ["train", *BIT, "--total-steps", "16", "--out", str(out), *flags]
    assert_refused(capsys, argv, problem, fix, tmp_path)
    assert not out.exists()


def spoil_out(tmp_path: Path, how: str) -> Path:
    if how == "file":
        (tmp_path / "taken").write_text("not a run")
        return tmp_path / "taken"
    if how == "under-file":
        (tmp_path / "taken").write_text("not a run")
        return tmp_path / "taken" / "run"
    if how == "sysfs":
        return Path("/sys/hindsight-run")
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    return locked / "run"


@pytest.mark.parametrize(
    ("how", "problem", "fix"), [c[1:] for c in OUT_CASES], ids=[c[0] for c in OUT_CASES]
)
def test_an_unusable_out_is_refused_before_any_env_is_built(
    capsys, tmp_path, monkeypatch, how, problem, fix
):
    if how == "read-only" and os.geteuid() == 0:
        pytest.skip("root may write to a read-only (0555) directory")
    if how == "sysfs" and not Path("/sys").is_dir():
        pytest.skip("no /sys here")
    out = spoil_out(tmp_path, how)

    def no_envs(*args, **kwargs):
        raise AssertionError("an env was built before --out was checked")

    monkeypatch.setattr(sys.modules["hindsight.envs.setup"], "make_env", no_envs)
    argv = ["train", *BIT, "--total-steps", "16", "--out", str(out)]
    assert_refused(capsys, argv, problem, fix, tmp_path)


def spoil(run: Path, how: str | None, runs: dict[str, Path]) -> None:
    """Damage a copy of a trained run the way a user or a crash might."""
    checkpoint = run / "checkpoint.pt"
    if how == "no-checkpoint":
        shutil.rmtree(run)
        run.mkdir()
    elif how == "corrupt":
        checkpoint.write_bytes(checkpoint.read_bytes()[:100])
    elif how == "foreign":
        torch.save({"weights": torch.zeros(2)}, checkpoint)
    elif how == "version":
        data = torch.load(checkpoint, weights_only=True)
        torch.save({**data, "version": 99}, checkpoint)
    elif how == "dqn-checkpoint":
        shutil.copy(runs["dqn"] / "checkpoint.pt", checkpoint)
    elif how == "progress":
        csv_path = run / "progress.csv"
        lines = csv_path.read_text().splitlines()
        lines[-1] = "999" + lines[-1][lines[-1].index(",") :]
        csv_path.write_text("\n".join(lines) + "\n")
    elif how == "garbled-config":
        (run / "config.json").write_text('{"algo": "dqn",')
    elif how == "config-list":
        (run / "config.json").write_text("[1, 2]")
    elif how == "no-config":
        (run / "config.json").unlink()
    elif how == "progress-bytes":
        with open(run / "progress.csv", "ab") as f:
            f.write(bytes(range(128, 256)))  # not UTF-8
    elif how == "no-progress":
        (run / "progress.csv").unlink()
    elif how == "progress-columns":
        (run / "progress.csv").write_text("step,score\n1,0.5\n")
    elif how == "progress-text":
        (run / "progress.csv").write_text("env_steps,wall_seconds,eval_success_rate\nlots,1,0\n")
    elif how == "progress-empty":
        (run / "progress.csv").write_text("")
    elif how == "progress-header":
        (run / "progress.csv").write_text("env_steps,wall_seconds,eval_success_rate\n")


@pytest.mark.parametrize(
    ("which", "how", "flags", "problem", "fix"),
    [c[1:] for c in RESUME_CASES],
    ids=[c[0] for c in RESUME_CASES],
)
def test_a_bad_resume_is_one_line_and_leaves_the_run_as_it_was(
    capsys, tmp_path, runs, which, how, flags, problem, fix
):
    run = tmp_path / "run"
    shutil.copytree(runs[which], run)
    spoil(run, how, runs)
    assert_refused(capsys, ["train", "--resume", str(run), *flags], problem, fix, tmp_path)


@pytest.mark.parametrize(
    ("argv", "how", "problem", "fix"), [c[1:] for c in OTHER_CASES], ids=[c[0] for c in OTHER_CASES]
)
def test_bad_eval_plot_and_video_inputs_are_one_line(
    capsys, tmp_path, runs, argv, how, problem, fix
):
    bad = tmp_path / "bad"
    shutil.copytree(runs["dqn"], bad)
    spoil(bad, how, runs)
    names = {"run": str(runs["dqn"]), "bad": str(bad), "tmp": str(tmp_path)}
    assert_refused(capsys, [fill(a, names) for a in argv], problem, fix, tmp_path)


def test_the_suite_covers_at_least_forty_bad_inputs():
    assert len(TRAIN_CASES) + len(OUT_CASES) + len(RESUME_CASES) + len(OTHER_CASES) >= 40


@pytest.mark.slow
@pytest.mark.parametrize(
    ("argv", "problem"),
    [
        (["train", *BIT, "--horizon", "0", "--out", "{tmp}/run"], "horizon must be >= 1"),
        (["train", *BIT, "--out", "{tmp}/taken"], "is an existing file"),
        (["train", "--resume", "{ddpg}", "--algo", "td3"], "with algo='td3'"),
        (["eval", "{dqn}", "--episodes", "0"], "--episodes must be >= 1"),
        (["train", *BIT, "--horizon", "abc"], "invalid int value"),
    ],
    ids=["range", "out-file", "resume-algo", "eval-episodes", "argparse"],
)
def test_a_shell_sees_exit_status_2_and_one_line(tmp_path, runs, argv, problem):
    (tmp_path / "taken").write_text("not a run")
    names = {"tmp": str(tmp_path), **{k: str(v) for k, v in runs.items()}}
    before = tree(runs["ddpg"])
    proc = subprocess.run(
        [sys.executable, "-m", "hindsight", *(fill(a, names) for a in argv)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and problem in proc.stderr, proc.stderr
    assert not (tmp_path / "run").exists() and tree(runs["ddpg"]) == before


def test_the_saved_config_of_a_refused_resume_is_untouched(runs):
    # A refused resume must not rewrite config.json (the DQN-into-DDPG bug did).
    assert json.loads((runs["ddpg"] / "config.json").read_text())["algo"] == "ddpg"
