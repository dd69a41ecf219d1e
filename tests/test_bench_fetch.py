"""benchmarks.fetch --summarize-only: a tag's JSON rebuilt from its run directories (or, for a
seed whose directory is gone, from the last summary), with the update cost per env step, the
recipe each run's config.json records and its machine."""

from __future__ import annotations

import json
import shutil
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


def summarize(monkeypatch, tmp_path: Path, *extra: str, train: bool = False) -> dict:
    argv = ["fetch", "--preset", PRESET, "--tag", "t", *([] if train else ["--summarize-only"])]
    argv += ["--threshold", "0.9", "--runs", str(tmp_path / "runs")]
    argv += ["--results", str(tmp_path / "out"), *extra]
    monkeypatch.setattr(sys, "argv", argv)
    fetch.main()
    figures: dict = json.loads((tmp_path / "out" / "fetch_fetchpush-t.json").read_text())
    return figures


@pytest.mark.slow
def test_seeds_trained_apart_are_found_and_described_by_their_config(monkeypatch, tmp_path):
    recipe = {"batch_size": 512, "learner.hidden_sizes": [128, 128, 128]}
    finished_run(tmp_path / "runs", RUN, 0, recipe, [0.0, 0.9, 0.95])
    finished_run(tmp_path / "runs", RUN, 2, recipe, [0.0, 0.5, 0.9])
    figures = summarize(monkeypatch, tmp_path)
    assert [e["seed"] for e in figures["seeds"]] == [0, 2]
    assert figures["overrides"] == ["batch_size=512", "learner.hidden_sizes=[128,128,128]"]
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


@pytest.mark.slow
def test_seeds_from_before_a_machine_field_existed_still_share_their_machine(monkeypatch, tmp_path):
    host = {"cpu": "AMD EPYC", "cores": 2, "torch": "2.13.0+cpu", "torch_threads": 2}
    for seed, extra in ((0, {}), (1, {"native_bf16": True})):  # seed 0 recorded before it
        run = finished_run(tmp_path / "runs", RUN, seed, {}, [0.5])
        record = {**host, **extra, "load_average_1min": 1.0 + seed}
        (run / "machine.json").write_text(json.dumps(record))
    figures = summarize(monkeypatch, tmp_path)
    assert figures["machine"] == {**host, "recorded": "at training"}
    (tmp_path / "runs" / f"{RUN}_s1" / "machine.json").write_text(json.dumps({**host, "cores": 8}))
    assert summarize(monkeypatch, tmp_path)["machine"].startswith("differs between seeds")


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
    protocol = ["cycles_per_epoch=25", "eval_episodes=50"]  # 10k steps of 8 envs x 50 steps
    assert [x for x in train if x in protocol] == protocol
    sets = [*protocol, "batch_size=512"]
    assert recorded == {"preset": PRESET, "seed": 3, "set": sets, "stop_below": ""}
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


def protocol_run(root: Path, seed: int, success: list[float], final: float) -> Path:
    """A finished run of the report protocol: an eval of 50 episodes every 10k steps."""
    run = finished_run(root, RUN, seed, {"cycles_per_epoch": 25, "eval_episodes": 50}, success)
    rows = ["env_steps,wall_seconds,eval_success_rate,updates,time_update"]
    for i, rate in enumerate(success, 1):
        rows.append(f"{10_000 * i},{20.0 * i + seed - 100},{rate},{1000 * i},{4.0}")
    (run / "progress.csv").write_text("\n".join(rows) + "\n")
    (run / "final_eval_100.json").write_text(json.dumps({"episodes": 100, "success_rate": final}))
    return run


@pytest.mark.slow
def test_steps_to_threshold_is_the_first_step_where_the_mean_over_seeds_reaches_it(
    monkeypatch, tmp_path
):
    # seed 100 alone reaches 0.9 at 20k; the mean of both (0.5, 0.7, 0.9) first at 30k.
    protocol_run(tmp_path / "runs", 100, [0.4, 0.9, 0.9], 0.96)
    protocol_run(tmp_path / "runs", 101, [0.6, 0.5, 0.9], 0.90)
    figures = summarize(monkeypatch, tmp_path)
    over = figures["over_seeds"]
    assert over["seeds"] == [100, 101] and over["eval_episodes"] == 50
    assert [p["mean"] for p in over["curve"]] == pytest.approx([0.5, 0.7, 0.9])
    assert over["steps_to_threshold"] == 30_000
    assert over["seeds_steps_to_threshold"] == [20_000, 30_000]
    assert over["seconds_to_threshold"] == pytest.approx(60.5)  # 60 s and 61 s
    assert over["update_tflop_to_threshold"] == pytest.approx(0.2824 * 30, abs=1e-3)
    assert over["final_success_100"]["mean"] == pytest.approx(0.93)
    assert figures["seeds_untuned"] and figures["tuning_seeds"] == [0, 1, 2]


@pytest.mark.slow
def test_the_ci_over_seeds_holds_the_mean_and_widens_with_their_spread(monkeypatch, tmp_path):
    protocol_run(tmp_path / "runs", 100, [0.2, 1.0], 1.0)
    protocol_run(tmp_path / "runs", 101, [0.2, 0.6], 0.5)
    over = summarize(monkeypatch, tmp_path)["over_seeds"]
    (lo0, hi0), (lo1, hi1) = (p["ci"] for p in over["curve"])
    assert lo0 == hi0 == pytest.approx(0.2)  # the seeds agree: a point
    assert lo1 < 0.8 < hi1 and hi1 - lo1 >= 0.3
    assert over["steps_to_threshold"] is None  # the mean never reaches 0.9
    final = over["final_success_100"]
    assert final["ci"][0] < final["mean"] < final["ci"][1]


@pytest.mark.slow
def test_a_seed_whose_run_directory_is_gone_is_summarised_from_the_last_summary(
    monkeypatch, tmp_path
):
    protocol_run(tmp_path / "runs", 100, [0.4, 0.9, 0.9], 0.96)
    protocol_run(tmp_path / "runs", 101, [0.6, 0.5, 0.9], 0.90)
    before = summarize(monkeypatch, tmp_path)
    shutil.rmtree(tmp_path / "runs" / f"{RUN}_s100")
    protocol_run(tmp_path / "runs", 102, [0.5, 0.7, 0.9], 0.93)
    after = summarize(monkeypatch, tmp_path)
    assert [e["seed"] for e in after["seeds"]] == [100, 101, 102]
    assert after["seeds"][:2] == before["seeds"]
    assert [p["mean"] for p in after["over_seeds"]["curve"]] == pytest.approx([0.5, 0.7, 0.9])
    assert after["over_seeds"]["final_success_100"]["seeds"] == [0.96, 0.90, 0.93]
    # Named, it is found the same way; a seed with neither a run nor a record is refused.
    assert summarize(monkeypatch, tmp_path, "--seeds", "100")["seeds"] == before["seeds"][:1]
    with pytest.raises(SystemExit, match="nor a record of it"):
        summarize(monkeypatch, tmp_path, "--seeds", "103")


@pytest.mark.slow
def test_training_one_seed_adds_it_to_the_seeds_summarised_before(monkeypatch, tmp_path):
    protocol_run(tmp_path / "runs", 100, [0.4, 0.9, 0.9], 0.96)
    summarize(monkeypatch, tmp_path)
    shutil.rmtree(tmp_path / "runs" / f"{RUN}_s100")
    trained = []

    def train_and_evaluate(run: Path, seed: int, args) -> None:
        trained.append(seed)
        protocol_run(tmp_path / "runs", seed, [0.6, 0.5, 0.9], 0.90)

    monkeypatch.setattr(fetch, "train_and_evaluate", train_and_evaluate)
    figures = summarize(monkeypatch, tmp_path, "--seeds", "101", train=True)
    assert trained == [101]
    assert figures["over_seeds"]["seeds"] == [100, 101]
    assert figures["over_seeds"]["steps_to_threshold"] == 30_000


def test_a_report_on_a_seed_that_tuned_the_recipe_is_refused(monkeypatch, tmp_path):
    Launches(monkeypatch)
    argv = ["fetch", "--preset", PRESET, "--seeds", "2,100", "--runs", str(tmp_path)]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit, match=r"seeds \[2\] tuned the fetch-push-3x256 recipe"):
        fetch.main()


def test_report_seeds_are_the_default_and_a_bad_seed_list_is_one_line(monkeypatch, tmp_path):
    assert bench_args(monkeypatch, tmp_path).seeds is None
    assert fetch.REPORT_SEEDS == (100, 101, 102, 103, 104)
    with pytest.raises(SystemExit, match="--seeds takes comma-separated integers"):
        fetch.parse_seeds("x")


def test_an_eval_interval_that_is_not_whole_cycles_is_refused(monkeypatch, tmp_path):
    args = bench_args(monkeypatch, tmp_path, "--eval-every", "1000")
    with pytest.raises(SystemExit, match="multiple of 400"):
        fetch.protocol_sets(args)
