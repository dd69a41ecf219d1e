"""benchmarks.goal_envs: every case starts, and seeds run apart merge into one summary whose
target is judged on the mean final success of three seeds."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks import goal_envs
from benchmarks.goal_envs import SUITE, Case
from hindsight.envs import inspect_goal_env, make_env


@pytest.mark.parametrize("name", list(SUITE))
def test_each_case_builds_and_passes_the_start_up_probes(name):
    case = SUITE[name]
    if case.needs and importlib.util.find_spec(case.needs) is None:
        pytest.skip(f"{case.needs} is not installed (the bench extra)")
    env = make_env(case.env, case.kwargs)
    try:
        info = inspect_goal_env(env, case.horizon)
    finally:
        env.close()
    assert info.horizon <= case.budget
    assert case.target is None or 0 < case.target <= 1


def test_an_unknown_env_name_is_refused_in_one_line(capsys):
    with pytest.raises(SystemExit):
        goal_envs.main(["--envs", "pointmaze-medium", "no-such-env"])
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "no-such-env" in err and "pointmaze-medium" in err


def test_seeds_take_comma_separated_integers_or_say_so():
    assert goal_envs.parse_seeds("0,1,2") == [0, 1, 2]
    with pytest.raises(SystemExit, match="--seeds"):
        goal_envs.parse_seeds("0,x")


CASE = Case("PointMaze_Medium-v3", 4_000)


def finished_run(root: Path, seed: int, success: list[float], final: float) -> None:
    """A run directory as the suite leaves it: one evaluation per 2,000 env steps."""
    run = root / "default" / f"pointmaze-medium_s{seed}"
    run.mkdir(parents=True)
    rows = ["env_steps,wall_seconds,eval_success_rate,updates"]
    rows += [f"{2000 * i},{20.0 * i},{rate},{1000 * i}" for i, rate in enumerate(success, 1)]
    (run / "progress.csv").write_text("\n".join(rows) + "\n")
    (run / "train.log").write_text("python -m hindsight train\nenv PointMaze_Medium-v3: ...\n")
    (run / "load.csv").write_text("unix_time,load_1min\n0,2.0\n30,4.0\n")
    (run / "final_eval_50.json").write_text(json.dumps({"success_rate": final}))


def summarize(monkeypatch, tmp_path: Path, seeds: str) -> dict:
    monkeypatch.setattr(goal_envs, "RESULTS", tmp_path / "results")
    monkeypatch.setitem(goal_envs.SUITE, "pointmaze-medium", CASE)
    runs = str(tmp_path / "runs")
    argv = ["--envs", "pointmaze-medium", "--seeds", seeds, "--runs", runs, "--summarize-only"]
    goal_envs.main(argv)
    summary: dict = json.loads((tmp_path / "results" / "goal_envs.json").read_text())
    return summary["envs"]["pointmaze-medium"]


def test_a_summary_records_the_flags_each_run_was_trained_with(monkeypatch, tmp_path):
    finished_run(tmp_path / "runs", 0, [0.5, 0.9], 0.9)
    flags = ["--set", "learner.hidden_sizes=[128,128,128]"]
    args = goal_envs.train_args(CASE, 0, flags)
    (run_dir(tmp_path) / goal_envs.ARGS_FILE).write_text(json.dumps(args))
    summarize(monkeypatch, tmp_path, "0")  # a command without those flags
    envs = json.loads((tmp_path / "results" / "goal_envs.json").read_text())["envs"]
    assert envs["pointmaze-medium"]["seeds"]["0"]["extra_flags"] == flags


def test_seeds_summarized_apart_merge_and_three_judge_the_target(monkeypatch, tmp_path):
    runs = tmp_path / "runs"
    finished_run(runs, 0, [0.5, 0.9], 0.96)
    finished_run(runs, 1, [0.3, 0.8], 0.9)
    finished_run(runs, 2, [0.6, 1.0], 0.9)
    entry = summarize(monkeypatch, tmp_path, "0,1")
    assert entry["target_met"] is None  # two seeds say nothing yet
    entry = summarize(monkeypatch, tmp_path, "2")
    assert entry["seeds_counted"] == ["0", "1", "2"]
    assert entry["mean_final_success_50"] == pytest.approx(0.92)
    assert entry["target_met"] is True
    seed = entry["seeds"]["0"]
    assert seed["curve"] == [[2000, 0.5], [4000, 0.9]]
    assert seed["steps_to_0.9"] == 4000 and seed["env_steps_per_s"] == 100.0
    assert seed["machine"]["load_during_run"] == {"mean_1min": 3.0, "max_1min": 4.0, "samples": 2}
    assert "[2000, 0.5]," in (tmp_path / "results" / "goal_envs.json").read_text()  # a line each


def test_a_later_summary_keeps_the_machine_a_run_trained_on(monkeypatch, tmp_path):
    finished_run(tmp_path / "runs", 0, [0.5, 0.9], 0.9)
    monkeypatch.setattr(goal_envs.os, "getloadavg", lambda: (1.5, 1.0, 1.0))
    first = summarize(monkeypatch, tmp_path, "0")["seeds"]["0"]["machine"]
    monkeypatch.setattr(goal_envs.os, "getloadavg", lambda: (7.0, 1.0, 1.0))
    again = summarize(monkeypatch, tmp_path, "0")["seeds"]["0"]["machine"]
    assert first["load_average_1min"] == again["load_average_1min"] == 1.5
    assert again == first


def test_a_mean_below_the_target_is_not_met(monkeypatch, tmp_path):
    for seed, final in enumerate([1.0, 1.0, 0.6]):
        finished_run(tmp_path / "runs", seed, [0.5, 0.9], final)
    assert summarize(monkeypatch, tmp_path, "0,1,2")["target_met"] is False


def test_a_run_short_of_its_budget_is_not_summarized(monkeypatch, tmp_path):
    finished_run(tmp_path / "runs", 0, [0.5], 0.5)  # 2,000 of 4,000 env steps
    with pytest.raises(SystemExit, match="4000 env steps"):
        summarize(monkeypatch, tmp_path, "0")


def test_an_entry_of_one_run_before_seeds_were_kept_becomes_its_seed():
    old = {"seed": 0, "budget_steps": 40_000, "final_success_100": 1.0, "best_eval_success": 1.0}
    seeds = goal_envs.seeds_of(old)
    assert seeds == {"0": {k: v for k, v in old.items() if k != "seed"}}
    entry = goal_envs.env_entry(Case("PointMaze_UMaze-v3", 40_000), seeds)
    assert entry["seeds_counted"] == ["0"] and entry["mean_final_success_50"] is None


def test_a_trained_seed_records_the_load_sampled_while_it_ran(monkeypatch, tmp_path):
    def fake_train(out: Path, args: list[str]) -> subprocess.Popen[bytes]:
        assert args[:4] == ["--env", CASE.env, "--total-steps", "4000"]
        finished_run(tmp_path / "runs", 0, [0.5, 0.9], 0.9)
        (out / "load.csv").unlink()  # a run leaves none: the suite samples it
        return fake_process()

    monkeypatch.setattr(goal_envs, "start_train", fake_train)
    monkeypatch.setattr(goal_envs, "RESULTS", tmp_path / "results")
    monkeypatch.setitem(goal_envs.SUITE, "pointmaze-medium", CASE)
    goal_envs.main(["--envs", "pointmaze-medium", "--runs", str(tmp_path / "runs")])
    envs = json.loads((tmp_path / "results" / "goal_envs.json").read_text())["envs"]
    load = envs["pointmaze-medium"]["seeds"]["0"]["machine"]["load_during_run"]
    assert load["samples"] == 1
    assert (tmp_path / "results" / "goal_envs" / "pointmaze-medium_s0.csv").exists()


def fake_process() -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-c", "pass"])


def run_dir(tmp_path: Path) -> Path:
    return tmp_path / "runs" / "default" / "pointmaze-medium_s0"


def test_a_stopped_seed_continues_from_its_checkpoint(monkeypatch, tmp_path):
    finished_run(tmp_path / "runs", 0, [0.5], 0.5)  # 2,000 of 4,000 env steps
    (run_dir(tmp_path) / "checkpoint.pt").write_bytes(b"")
    args = goal_envs.train_args(CASE, 0, [])
    (run_dir(tmp_path) / goal_envs.ARGS_FILE).write_text(json.dumps(args))
    resumed = []

    def fake_resume(run: Path, extra: list[str]) -> subprocess.Popen[bytes]:
        resumed.append(run)
        finished_run(tmp_path / "runs2", 0, [0.5, 0.9], 0.9)
        (tmp_path / "runs2" / "default" / "pointmaze-medium_s0" / "progress.csv").replace(
            run / "progress.csv"
        )
        return fake_process()

    monkeypatch.setattr(goal_envs, "resume_train", fake_resume)
    monkeypatch.setattr(goal_envs, "RESULTS", tmp_path / "results")
    monkeypatch.setitem(goal_envs.SUITE, "pointmaze-medium", CASE)
    goal_envs.main(["--envs", "pointmaze-medium", "--runs", str(tmp_path / "runs")])
    assert resumed == [run_dir(tmp_path)]


def test_a_stopped_seed_of_other_arguments_is_refused(monkeypatch, tmp_path):
    finished_run(tmp_path / "runs", 0, [0.5], 0.5)
    (run_dir(tmp_path) / "checkpoint.pt").write_bytes(b"")
    (run_dir(tmp_path) / goal_envs.ARGS_FILE).write_text(json.dumps(["--env", "other"]))
    monkeypatch.setitem(goal_envs.SUITE, "pointmaze-medium", CASE)
    with pytest.raises(SystemExit, match="other arguments"):
        goal_envs.main(["--envs", "pointmaze-medium", "--runs", str(tmp_path / "runs")])


def test_a_finished_seed_is_summarized_not_trained_again(monkeypatch, tmp_path):
    finished_run(tmp_path / "runs", 0, [0.5, 0.9], 0.9)
    monkeypatch.setattr(goal_envs, "start_train", lambda *a: pytest.fail("trained again"))
    assert summarize(monkeypatch, tmp_path, "0")["final_success_50"] == {"0": 0.9}
