"""benchmarks.fetch --summarize-only: a tag's JSON rebuilt from its run directories alone, with
the update cost per env step, the recipe each run's config.json records and its machine."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from benchmarks import fetch
from hindsight.config import TrainConfig, presets, with_overrides
from hindsight.config.build import flatten

PRESET = "fetch-push-3x256"
"""The previous fetch-push recipe: 3x256 nets, the FLOP figures below."""
RUN = f"{PRESET}-t"
FETCH_ENV = {"obs_dim": 25, "goal_dim": 3, "action_dim": 4, "horizon": 50}


def finished_run(root: Path, name: str, seed: int, overrides: dict, success: list[float]) -> Path:
    """A run directory as benchmarks.fetch leaves it, one epoch of 4,000 steps per eval."""
    run = root / f"{name}_s{seed}"
    run.mkdir(parents=True)
    base = flatten(presets.load(PRESET))
    config = with_overrides(TrainConfig().to_dict(), {**base, "seed": seed, **overrides})
    (run / "config.json").write_text(config.to_json())
    (run / "env.json").write_text(json.dumps({**FETCH_ENV, "discrete_actions": None}))
    rows = ["env_steps,wall_seconds,eval_success_rate,updates,time_update"]
    for i, rate in enumerate(success, 1):
        rows.append(f"{4000 * i},{10.0 * i},{rate},{400 * i},{4.0}")
    (run / "progress.csv").write_text("\n".join(rows) + "\n")
    final = {"episodes": 100, "success_rate": success[-1], "stopped_by_rule": False}
    (run / "final_eval_100.json").write_text(json.dumps(final))
    return run


def summarize(monkeypatch, tmp_path: Path, *extra: str) -> dict:
    argv = ["fetch", "--preset", PRESET, "--tag", "t", "--summarize-only", "--threshold"]
    argv += ["0.9", "--runs", str(tmp_path / "runs"), "--results", str(tmp_path / "out"), *extra]
    monkeypatch.setattr(sys, "argv", argv)
    fetch.main()
    figures: dict = json.loads((tmp_path / "out" / "fetch_fetchpush-t.json").read_text())
    return figures


@pytest.mark.slow
def test_seeds_trained_apart_are_found_and_described_by_their_config(monkeypatch, tmp_path):
    recipe = {"batch_size": 512, "ddpg.hidden_sizes": [128, 128, 128]}
    finished_run(tmp_path / "runs", RUN, 0, recipe, [0.0, 0.9, 0.95])
    finished_run(tmp_path / "runs", RUN, 2, recipe, [0.0, 0.5, 0.9])
    figures = summarize(monkeypatch, tmp_path)
    assert [e["seed"] for e in figures["seeds"]] == [0, 2]
    assert figures["overrides"] == ["batch_size=512", "ddpg.hidden_sizes=[128,128,128]"]
    assert not figures["recipe_differs_between_seeds"]
    for key in ("median_steps_to_threshold", "median_final_success_100", "machine"):
        assert key in figures
    assert figures["median_seconds_to_threshold"] == pytest.approx(25.0)  # 20 and 30 s


@pytest.mark.slow
def test_cost_fields_follow_the_flop_count(monkeypatch, tmp_path):
    finished_run(tmp_path / "runs", RUN, 0, {}, [0.0, 0.9])
    figures = summarize(monkeypatch, tmp_path)
    seed = figures["seeds"][0]
    assert seed["gflop_per_update"] == pytest.approx(2.824, abs=1e-3)  # 3x256, batch 1024
    assert seed["updates_per_env_step"] == pytest.approx(0.1)  # 40 per 8 x 50 env steps
    assert figures["gflop_per_env_step"] == pytest.approx(0.2824, abs=1e-4)
    assert seed["update_tflop_to_threshold"] == pytest.approx(0.2824 * 8000 / 1000, abs=1e-3)
    assert figures["median_update_tflop_to_threshold"] == seed["update_tflop_to_threshold"]


@pytest.mark.slow
def test_runs_without_a_recorded_machine_get_this_one_marked_so(monkeypatch, tmp_path):
    finished_run(tmp_path / "runs", RUN, 0, {}, [0.0])
    figures = summarize(monkeypatch, tmp_path)
    assert figures["machine"]["recorded"].startswith("at summary time")
    assert figures["machine"]["torch_threads"] == 2  # the run's own: the preset has 2
    assert figures["median_steps_to_threshold"] is None


def test_a_named_seed_without_a_final_eval_is_refused(monkeypatch, tmp_path):
    run = finished_run(tmp_path / "runs", RUN, 0, {}, [0.0])
    (run / "final_eval_100.json").unlink()
    with pytest.raises(SystemExit, match="no finished run"):
        summarize(monkeypatch, tmp_path, "--seeds", "0")


class Launches:
    """Stands in for the two launchers, recording what benchmarks.fetch asked of them."""

    def __init__(self, monkeypatch):
        self.calls: list[tuple[str, list[str]]] = []
        monkeypatch.setattr(fetch, "start_train", self.record("start"))
        monkeypatch.setattr(fetch, "resume_train", self.record("resume"))
        monkeypatch.setattr(fetch, "cpu_model", lambda: "test cpu")

    def record(self, kind: str):
        def launcher(run: Path, args: list[str]):
            if kind == "start":
                run.mkdir(parents=True, exist_ok=True)
            self.calls.append((kind, list(args)))
            return "process"

        return launcher


def bench_args(monkeypatch, tmp_path: Path, *extra: str):
    argv = ["fetch", "--preset", PRESET, "--tag", "t", "--runs", str(tmp_path), *extra]
    monkeypatch.setattr(sys, "argv", argv)
    return fetch.parse_args()


def test_a_fresh_seed_keeps_its_storage_and_records_its_arguments(monkeypatch, tmp_path):
    launches = Launches(monkeypatch)
    args = bench_args(monkeypatch, tmp_path, "--set", "batch_size=512")
    run = tmp_path / f"{RUN}_s3"
    assert fetch.launch(run, 3, args) == "process"
    kind, train = launches.calls[0]
    assert kind == "start" and "--save-storage" in train
    assert train[train.index("--seed") + 1] == "3" and "batch_size=512" in train
    recorded = json.loads((run / fetch.ARGS_FILE).read_text())
    assert recorded == {"preset": PRESET, "seed": 3, "set": ["batch_size=512"], "stop_below": ""}
    assert json.loads((run / "sittings.jsonl").read_text())["from_step"] == 0


def test_a_stopped_seed_continues_from_its_checkpoint(monkeypatch, tmp_path):
    launches = Launches(monkeypatch)
    args = bench_args(monkeypatch, tmp_path, "--set", "batch_size=512", "--minutes", "30")
    run = tmp_path / f"{RUN}_s0"
    fetch.launch(run, 0, args)
    (run / "checkpoint.pt").write_bytes(b"")
    (run / "progress.csv").write_text("env_steps,wall_seconds,eval_success_rate\n8000,20,0.1\n")
    fetch.launch(run, 0, args)
    kind, train = launches.calls[1]
    assert kind == "resume"
    assert "--seed" not in train and "time_limit_s=1800.0" in train  # the rest is in the run
    sittings = (run / "sittings.jsonl").read_text().splitlines()
    assert [json.loads(line)["from_step"] for line in sittings] == [0, 8000]


def test_a_continuation_with_other_arguments_is_refused(monkeypatch, tmp_path):
    Launches(monkeypatch)
    run = tmp_path / f"{RUN}_s0"
    fetch.launch(run, 0, bench_args(monkeypatch, tmp_path, "--set", "batch_size=512"))
    (run / "checkpoint.pt").write_bytes(b"")
    other = bench_args(monkeypatch, tmp_path, "--set", "batch_size=256")
    with pytest.raises(SystemExit, match="repeat its arguments"):
        fetch.launch(run, 0, other)


def test_a_stopped_run_of_an_older_benchmark_is_not_guessed_at(monkeypatch, tmp_path):
    Launches(monkeypatch)
    run = tmp_path / f"{RUN}_s0"
    run.mkdir()
    (run / "checkpoint.pt").write_bytes(b"")
    with pytest.raises(SystemExit, match="hindsight train --resume"):
        fetch.launch(run, 0, bench_args(monkeypatch, tmp_path))


def test_a_finished_seed_is_never_trained_again(monkeypatch, tmp_path):
    launches = Launches(monkeypatch)
    run = finished_run(tmp_path, RUN, 0, {}, [0.0, 0.95])
    before = (run / "progress.csv").read_text()
    fetch.train_and_evaluate(run, 0, bench_args(monkeypatch, tmp_path))
    assert launches.calls == [] and (run / "progress.csv").read_text() == before
