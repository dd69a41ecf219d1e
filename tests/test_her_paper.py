"""The HER-paper pipeline without training: the verdict rule on synthetic scores, skipping and
resuming runs, starting only runs that finish before --until, and the summary JSON written
from synthetic CSVs."""

from __future__ import annotations

import csv
import json
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest

from benchmarks.her_paper import (
    experiment,
    markers,
    multi_goal,
    runner,
    schedule,
    single_goal,
    slide_8workers,
    slide_8workers_forms,
    stats,
    tables,
)
from benchmarks.her_paper.stats import Estimate

HIGH = np.array([0.9, 1.0, 0.95, 0.9, 1.0])
LOW = np.array([0.0, 0.1, 0.05, 0.0, 0.1])


@pytest.fixture(params=["installed", "numpy"])
def backend(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Every statistics test runs on the numpy bootstrap, and on rliable where installed."""
    if request.param == "numpy":
        monkeypatch.setattr(stats, "_rly", None)
    return str(request.param)


def judged(better: np.ndarray, worse: np.ndarray) -> stats.Verdict:
    est = stats.final_estimates({"a": better[:, None], "b": worse[:, None]}, reps=500)
    return stats.verdict(est["a"]["iqm"], est["b"]["iqm"])


def test_separated_cis_in_the_claimed_direction_confirm(backend: str) -> None:
    assert judged(HIGH, LOW) == "confirmed"


def test_separated_cis_against_the_claim_refute(backend: str) -> None:
    assert judged(LOW, HIGH) == "refuted"


def test_overlapping_cis_are_inconclusive(backend: str) -> None:
    assert judged(np.array([0.2, 0.6, 0.9, 0.4]), np.array([0.1, 0.5, 0.8, 0.3])) == "inconclusive"


def test_the_verdict_reads_only_the_ci_bounds() -> None:
    assert stats.verdict(Estimate(0.5, 0.41, 0.6), Estimate(0.3, 0.2, 0.4)) == "confirmed"
    assert stats.verdict(Estimate(0.5, 0.4, 0.6), Estimate(0.3, 0.2, 0.4)) == "inconclusive"
    assert stats.verdict(Estimate(0.3, 0.2, 0.39), Estimate(0.5, 0.4, 0.6)) == "refuted"


def test_a_finding_is_refuted_by_one_claim_and_confirmed_only_by_all() -> None:
    assert stats.combine(["confirmed", "refuted", "inconclusive"]) == "refuted"
    assert stats.combine(["confirmed", "confirmed"]) == "confirmed"
    assert stats.combine(["confirmed", "inconclusive"]) == "inconclusive"


def test_iqm_trims_a_quarter_on_each_side_and_ci_holds_the_point(backend: str) -> None:
    scores = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.0, 1.0])
    assert stats.iqm(scores) == pytest.approx(np.mean([0.4, 0.6, 0.8, 1.0]))
    est = stats.final_estimates({"m": scores[:, None]}, reps=500)["m"]
    assert est["iqm"].lo <= est["iqm"].point <= est["iqm"].hi
    assert est["mean"].point == pytest.approx(scores.mean())


def test_bootstrap_stratifies_by_task(backend: str) -> None:
    """Each task's runs are resampled on their own: a task whose runs all agree keeps its
    value in every resample, so the per-task mean of that column has a zero-width CI."""
    scores = np.column_stack([np.full(6, 0.5), np.linspace(0, 1, 6)])
    ((points, cis),) = stats.interval_estimates({"m": scores}, lambda s: s.mean(0), 300).values()
    assert cis[:, 0] == pytest.approx([0.5, 0.5])
    assert cis[0, 1] < points[1] < cis[1, 1]


def two_level(scores: dict[str, list[float]], episodes: int) -> dict[str, dict[str, Estimate]]:
    matrices = {k: np.array(v)[:, None] for k, v in scores.items()}
    trials = {k: np.full_like(m, episodes, dtype=np.int64) for k, m in matrices.items()}
    return stats.final_estimates(matrices, reps=2000, trials=trials)


def test_two_runs_that_score_alike_still_carry_their_eval_noise() -> None:
    """Two runs at 0.92 on 100 episodes each: the run bootstrap alone gives the point
    [0.92, 0.92]; the two-level one a CI about as wide as 200 episodes' binomial (+-0.04)."""
    alone = stats.final_estimates({"m": np.array([[0.92], [0.92]])}, reps=500)["m"]["mean"]
    assert (alone.lo, alone.hi) == (0.92, 0.92)
    est = two_level({"m": [0.92, 0.92]}, 100)["m"]["mean"]
    assert est.lo == pytest.approx(0.92 - 1.96 * np.sqrt(0.92 * 0.08 / 200), abs=0.015)
    assert est.hi == pytest.approx(0.92 + 1.96 * np.sqrt(0.92 * 0.08 / 200), abs=0.015)


def test_a_gap_of_a_few_eval_episodes_between_two_seeds_each_is_no_confirmation() -> None:
    """0.96 and 0.97 against 0.92 twice (Fig 6's future-k4 > future-k1 on 100 episodes): the
    run bootstrap confirms it, the two-level bootstrap cannot tell them apart; the same gap
    on 10,000 episodes a run is confirmed again."""
    scores = {"a": [0.96, 0.97], "b": [0.92, 0.92]}
    alone = stats.final_estimates({k: np.array(v)[:, None] for k, v in scores.items()}, 500)
    assert stats.verdict(alone["a"]["iqm"], alone["b"]["iqm"]) == "confirmed"
    est = two_level(scores, 100)
    assert stats.verdict(est["a"]["iqm"], est["b"]["iqm"]) == "inconclusive"
    est = two_level(scores, 10_000)
    assert stats.verdict(est["a"]["iqm"], est["b"]["iqm"]) == "confirmed"


def test_a_methods_two_level_ci_depends_on_its_own_runs_only() -> None:
    """Adding a method, or a run to another method, leaves a method's CI as it was."""
    alone = two_level({"m": [0.07]}, 100)["m"]["iqm"]
    beside = two_level({"a": [0.77], "m": [0.07]}, 100)["m"]["iqm"]
    more = two_level({"a": [0.77, 0.93], "m": [0.07]}, 100)["m"]["iqm"]
    assert alone == beside == more


def test_a_score_with_no_episodes_is_taken_as_exact(monkeypatch: pytest.MonkeyPatch) -> None:
    """trials 0: only the runs are resampled, the numpy run bootstrap's CI exactly."""
    monkeypatch.setattr(stats, "_rly", None)
    scores = {"m": np.array([[0.2], [0.5], [0.9]])}
    plain = stats.interval_estimates(scores, stats.aggregates, 300, seed=3)
    exact = stats.interval_estimates(
        scores, stats.aggregates, 300, seed=3, trials={"m": np.zeros((3, 1), np.int64)}
    )
    assert exact["m"][1] == pytest.approx(plain["m"][1])


def test_a_two_level_bootstrap_refuses_scores_that_are_not_rates() -> None:
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        stats.final_estimates({"m": np.array([[1.5], [0.5]])}, 100, trials={"m": np.ones((2, 1))})


def test_a_gap_asks_for_more_seeds_and_no_gap_for_more_steps() -> None:
    more_seeds = stats.needed_budget(
        Estimate(0.6, 0.4, 0.8), Estimate(0.4, 0.2, 0.6), 3, 1000, 800_000
    )
    assert (more_seeds.env_steps, more_seeds.seeds) == (1000, 12)  # 3 * ((0.2 + 0.2) / 0.2)^2
    more_steps = stats.needed_budget(
        Estimate(0.1, 0.0, 0.2), Estimate(0.1, 0.0, 0.2), 3, 1000, 800_000
    )
    assert (more_steps.env_steps, more_steps.seeds) == (800_000, 3)


def test_a_published_number_is_matched_within_the_tolerance() -> None:
    assert stats.reference_verdict(Estimate(0.7, 0.65, 0.75), 0.712, 0.1) == "confirmed"
    assert stats.reference_verdict(Estimate(0.3, 0.2, 0.4), 0.712, 0.1) == "refuted"
    assert stats.reference_verdict(Estimate(0.6, 0.4, 0.8), 0.712, 0.1) == "inconclusive"


ALL = ("--variants", "ddpg", "ddpg+count", "her-future-k4")
"""Fig 4's three variants (by default it runs two of them)."""


def tiny_plan(tmp_path: Path, *extra: str) -> list[runner.Run]:
    argv = ["--budget", "800", "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs")]
    args = experiment.parser(single_goal.FIGURE).parse_args([*argv, *extra])
    return experiment.plan(single_goal.FIGURE, args)


def fake_finished(run: runner.Run, success: list[float], args: list[str] | None = None) -> None:
    run.csv.parent.mkdir(parents=True, exist_ok=True)
    with open(run.csv, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=runner.CSV_COLUMNS)
        writer.writeheader()
        for i, s in enumerate(success, 1):
            row = (400 * i, i, 10.0 * i, s, 0.0)
            writer.writerow(dict(zip(runner.CSV_COLUMNS, row, strict=True)))
    run.marker.write_text(json.dumps({"args": list(run.args) if args is None else args}))


def test_a_command_that_trains_some_variants_summarises_the_whole_matrix(tmp_path: Path) -> None:
    argv = ["--seeds", "2", "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs")]
    asked = [*argv, "--variants", "ddpg+count"]
    args = experiment.parser(single_goal.FIGURE).parse_args(asked)
    assert [r.variant for r in experiment.plan(single_goal.FIGURE, args)] == ["ddpg+count"] * 2
    covered = [(r.variant, r.seed) for r in experiment.scope(single_goal.FIGURE, args)]
    assert covered == [(v, s) for v in ("ddpg", "ddpg+count", "her-future-k4") for s in (1, 2)]
    one_task = [*argv, "--envs", "FetchPush-v4", "--variants", "ddpg"]
    args = experiment.parser(multi_goal.FIGURE).parse_args(one_task)
    tasks = {(r.env, r.variant) for r in experiment.scope(multi_goal.FIGURE, args)}
    assert tasks == {(e, v.name) for e in multi_goal.ENVS for v in multi_goal.VARIANTS}


def test_no_seeds_is_refused_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="--seeds and --budget must be >= 1"):
        tiny_plan(tmp_path, "--seeds", "0")


def test_a_finished_run_is_skipped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    runs = tiny_plan(tmp_path, "--seeds", "1", "--variants", "ddpg")
    fake_finished(runs[0], [0.0, 0.1])

    def no_launch(run: runner.Run) -> None:
        raise AssertionError(f"{run.run_dir} was launched although it is finished")

    monkeypatch.setattr(runner, "launch", no_launch)
    assert runner.state(runs[0]) == "done"
    runner.execute(runs, jobs=1)


def test_a_marker_of_another_budget_is_refused(tmp_path: Path) -> None:
    run = tiny_plan(tmp_path, "--seeds", "1", "--variants", "ddpg")[0]
    fake_finished(run, [0.0], args=[*run.args[:-1], "other"])
    with pytest.raises(SystemExit, match="made with other arguments"):
        runner.state(run)


def partial_run(tmp_path: Path) -> runner.Run:
    """A run stopped part-way: its planned arguments and a checkpoint."""
    run = tiny_plan(tmp_path, "--seeds", "1", "--variants", "ddpg")[0]
    run.run_dir.mkdir(parents=True)
    (run.run_dir / "checkpoint.pt").write_bytes(b"")
    (run.run_dir / runner.PLANNED).write_text(json.dumps(list(run.args)))
    return run


def test_a_run_with_a_checkpoint_is_resumed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = partial_run(tmp_path)
    started: list[list[str]] = []
    monkeypatch.setattr(runner.subprocess, "Popen", lambda cmd, **kw: started.append(cmd))
    assert runner.state(run) == "partial"
    runner.launch(run)
    assert started[0][-4:] == ["--resume", str(run.run_dir), "--total-steps", "800"]
    assert (run.run_dir / "checkpoint.pt").exists()


def test_a_run_without_a_checkpoint_starts_afresh(tmp_path: Path) -> None:
    run = tiny_plan(tmp_path, "--seeds", "1", "--variants", "ddpg")[0]
    run.run_dir.mkdir(parents=True)
    (run.run_dir / runner.PLANNED).write_text(json.dumps(list(run.args)))
    assert runner.state(run) == "new"


@pytest.mark.slow
def test_summary_json_from_synthetic_csvs(tmp_path: Path, backend: str) -> None:
    runs = tiny_plan(tmp_path, *ALL)
    for run in runs:
        high = run.variant == "her-future-k4"
        fake_finished(
            run, [0.0, 0.5 if high else 0.0, (0.9 + 0.02 * run.seed) if high else 0.05 * run.seed]
        )
    argv = ["--budget", "800", "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs")]
    data = experiment.main(single_goal.FIGURE, [*argv, *ALL, "--report-only", "--reps", "300"])
    saved = json.loads((tmp_path / "out" / "single_goal_summary.json").read_text())
    assert saved == json.loads(json.dumps(data))
    assert {"figure", "statistic", "backend", "rule", "methods", "findings"} <= set(saved)
    assert [m["variant"] for m in saved["methods"]] == ["ddpg", "ddpg+count", "her-future-k4"]
    her = saved["methods"][2]
    assert her["runs"] == 3 and her["final_success"] == [0.92, 0.94, 0.96]
    assert set(her["iqm"]) == set(her["mean"]) == {"point", "lo", "hi"}
    (finding,) = saved["findings"]
    assert finding["verdict"] == "confirmed"
    assert [c["verdict"] for c in finding["claims"]] == ["confirmed", "confirmed"]
    for suffix in ("steps", "wall", "profile"):
        assert (tmp_path / "out" / f"single_goal_{suffix}.png").stat().st_size > 0


@pytest.mark.slow
def test_an_inconclusive_finding_names_the_budget(tmp_path: Path) -> None:
    runs = tiny_plan(tmp_path, *ALL)
    for run in runs:
        fake_finished(run, [0.0, 0.1 * (run.seed % 2)])
    argv = ["--budget", "800", "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs")]
    data = experiment.main(single_goal.FIGURE, [*argv, *ALL, "--report-only", "--reps", "300"])
    findings = data["findings"]
    assert isinstance(findings, list)
    (finding,) = findings
    assert finding["verdict"] == "inconclusive"
    assert finding["needed"] == {"env_steps": multi_goal.PUSH_STEPS, "seeds": 3}


def test_the_8_worker_slide_run_is_refuted_only_after_50_epochs(tmp_path: Path) -> None:
    argv = ["--seeds", "2", "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs")]
    runs = experiment.plan(
        slide_8workers.FIGURE, experiment.parser(slide_8workers.FIGURE).parse_args(argv)
    )
    for run in runs:
        fake_finished(run, [0.1, 0.5])  # 2 of the 50 epochs, both bests below 0.612
    assert slide_8workers.compare(runs, 200)["verdict"] == "inconclusive"
    for run in runs:  # 2 epochs again, both bests already at 0.7: epoch 50 can only add
        fake_finished(run, [0.1, 0.7])
    assert slide_8workers.compare(runs, 200)["verdict"] == "confirmed"
    for run in runs:  # 50 epochs of 40,000 env steps, the best at 0.75 and 0.8
        rows = [
            (40_000 * e, e, 60.0 * e, 0.75 + 0.05 * (run.seed - 1) if e == 40 else 0.5, 0.0)
            for e in range(1, 51)
        ]
        with open(run.csv, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(runner.CSV_COLUMNS)
            writer.writerows(rows)
    result = slide_8workers.compare(runs, 200)
    assert result["verdict"] == "confirmed"
    assert result["best_up_to_epoch_50"]["runs"] == [0.75, 0.8]


def test_the_8_worker_slide_run_waits_for_every_planned_seed(tmp_path: Path) -> None:
    """One finished seed of three, far above 0.612: its one-run CI is a point, no verdict."""
    argv = ["--seeds", "3", "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs")]
    runs = experiment.plan(
        slide_8workers.FIGURE, experiment.parser(slide_8workers.FIGURE).parse_args(argv)
    )
    fake_finished(runs[0], [0.1, 0.9])
    result = slide_8workers.compare(runs, 200)
    assert (result["finished_seeds"], result["planned_seeds"]) == (1, 3)
    assert result["verdict"] == "inconclusive" and result["needed_seeds"] == 3
    for run in runs[1:]:
        fake_finished(run, [0.1, 0.9])
    assert slide_8workers.compare(runs, 200)["verdict"] == "confirmed"


def test_a_finished_process_gets_its_csv_then_its_marker(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(markers, "evaluate", lambda run_dir, episodes, seed: {"success_rate": 0.4})
    run = tiny_plan(tmp_path, "--seeds", "1", "--variants", "ddpg")[0]
    run.run_dir.mkdir(parents=True)
    (run.run_dir / "train.log").write_text(  # one resume; hindsight's hint is not another
        "hindsight: interrupted (SIGTERM) at step 400; checkpoint saved; resume with: "
        "hindsight train --resume x\npython -m hindsight train --resume x\n"
    )
    with open(run.run_dir / "progress.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*runner.CSV_COLUMNS, "critic_loss"])
        writer.writerows([(400, 1, 10.0, 0.1, 0.0, 0.5), (800, 2, 20.0, 0.3, 0.1, 0.4)])
    marker = runner.finish(run)
    assert (marker["env_steps"], marker["env_steps_per_s"], marker["resumes"]) == (800, 40.0, 1)
    assert runner.state(run) == "done"
    with open(run.csv, newline="") as f:
        assert [r["eval_success_rate"] for r in csv.DictReader(f)] == ["0.1", "0.3"]


class Launched(Exception):
    """Raised by a stand-in `launch`: the runner decided to start this run."""


def refuse_launch(run: runner.Run) -> None:
    raise Launched(run.run_dir.name)


def test_until_reads_a_clock_time_a_span_or_a_date_and_refuses_the_past() -> None:
    now = datetime(2026, 12, 17, 7, 0)
    assert schedule.parse_until("09:30", now) == datetime(2026, 12, 17, 9, 30).timestamp()
    assert schedule.parse_until("+90m", now) == datetime(2026, 12, 17, 8, 30).timestamp()
    assert schedule.parse_until("+2h", now) == datetime(2026, 12, 17, 9, 0).timestamp()
    assert (
        schedule.parse_until("2026-12-18T06:30", now) == datetime(2026, 12, 18, 6, 30).timestamp()
    )
    with pytest.raises(SystemExit, match="already past"):
        schedule.parse_until("06:30", now)
    with pytest.raises(SystemExit, match="is not a time; give HH:MM"):
        schedule.parse_until("soon", now)


def test_the_expected_speed_is_the_median_of_the_tasks_own_finished_runs(tmp_path: Path) -> None:
    runs = tiny_plan(tmp_path, "--seeds", "3", "--variants", "ddpg")
    for run, rate, eval_s in zip(runs, (100.0, 300.0, 200.0), (10.0, 30.0, 20.0), strict=True):
        fake_finished(run, [0.0])
        marker = json.loads(run.marker.read_text())
        marker.update(env_steps_per_s=rate, final_eval_seconds=eval_s)
        run.marker.write_text(json.dumps(marker))
    results = runs[0].marker.parent.parent
    copy = results / "other_fig" / runs[0].marker.name
    copy.parent.mkdir()
    copy.write_text(json.dumps({**marker, "env_steps_per_s": 1.0, "shared_from": "x"}))
    other_budget = [*marker["args"]]
    other_budget[other_budget.index("--total-steps") + 1] = "4000"
    tiny = results / "other_fig" / "tiny.done.json"
    tiny.write_text(json.dumps({**marker, "args": other_budget, "env_steps_per_s": 1.0}))
    speed = schedule.speeds(results)[schedule.kind(runs[0].args)]
    assert (speed.env_steps_per_s, speed.eval_seconds, speed.runs) == (200.0, 20.0, 3)


def test_until_starts_a_run_only_if_it_finishes_in_time(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    runs = tiny_plan(tmp_path, "--seeds", "1", "--variants", "ddpg")  # 800 steps
    monkeypatch.setattr(runner, "launch", refuse_launch)
    speed = {
        schedule.kind(runs[0].args): schedule.Speed(env_steps_per_s=10.0, eval_seconds=20.0, runs=2)
    }
    now = time.time()
    runner.execute(runs, jobs=1, deadline=schedule.Deadline(now + 90, speed))  # needs 100 s
    assert "needs ~2 min (800 steps at 10/s, median of 2 finished runs)" in capsys.readouterr().out
    with pytest.raises(Launched):
        runner.execute(runs, jobs=1, deadline=schedule.Deadline(now + 110, speed))


def test_until_counts_only_the_steps_a_partial_run_has_left(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = partial_run(tmp_path)
    (run.run_dir / "progress.csv").write_text("env_steps,epoch\n400,1\n600,2\n")
    monkeypatch.setattr(runner, "launch", refuse_launch)
    speed = {
        schedule.kind(run.args): schedule.Speed(env_steps_per_s=10.0, eval_seconds=0.0, runs=1)
    }
    with pytest.raises(Launched):  # 200 steps left: 20 s, within 30 s
        runner.execute([run], jobs=1, deadline=schedule.Deadline(time.time() + 30, speed))


def test_until_without_a_known_speed_asks_for_rate(tmp_path: Path) -> None:
    runs = tiny_plan(tmp_path, "--seeds", "1", "--variants", "ddpg", "--until", "+1h")
    args = experiment.parser(single_goal.FIGURE).parse_args(
        ["--out", str(tmp_path / "out"), "--until", "+1h"]
    )
    with pytest.raises(SystemExit, match="no finished run of FetchPush-v4 .* give --rate"):
        experiment.deadline(args, runs)
    args.rate = 50.0
    (speed,) = experiment.deadline(args, runs).speeds.values()  # type: ignore[union-attr]
    assert speed == schedule.Speed(50.0, 0.0, 0)
    args.until = None
    with pytest.raises(SystemExit, match="give --until too"):
        experiment.deadline(args, runs)


def test_slide_8workers_forms_project_a_seed_from_cycles_and_evaluations(tmp_path: Path) -> None:
    """Three evaluations, 5 cycles apart: 40 s between the first and the last, 8 s of it
    evaluating, so a cycle takes 3.2 s and an evaluation 4 s; a seed is 50 epochs of 50
    cycles and one evaluation: 50 * (160 + 4) s."""
    rows = [(4000, 10.0, 2.0), (8000, 30.0, 4.0), (12000, 50.0, 4.0)]
    with open(tmp_path / "progress.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["env_steps", "wall_seconds", "time_eval"])
        writer.writerows(rows)
    got = slide_8workers_forms.timing(tmp_path, cycles=5)
    assert got["env_steps_per_s"] == 200.0 and got["s_per_cycle"] == pytest.approx(3.2)
    assert got["s_per_eval"] == 4.0
    assert got["projected_h_per_seed"] == pytest.approx(50 * 164 / 3600, abs=0.01)


def test_the_8_worker_slide_row_says_what_is_still_missing(tmp_path: Path) -> None:
    argv = ["--seeds", "3", "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs")]
    runs = experiment.plan(
        slide_8workers.FIGURE, experiment.parser(slide_8workers.FIGURE).parse_args(argv)
    )
    assert "not run yet" in tables.slide_8workers_rows(slide_8workers.FIGURE, None)[-1]
    fake_finished(runs[0], [0.1, 0.7])
    row = tables.slide_8workers_rows(
        slide_8workers.FIGURE, {"slide_8workers": slide_8workers.compare(runs, 200)}
    )[-1]
    assert "0.70 [0.70, 0.70] (1 runs)" in row and "| inconclusive |" in row
    assert "3 seeds x 2,000k env steps (1 of 3 finished)" in row
