"""The HER-paper runs after training, without training: runs shared between figures, the final
policy's 100-episode score in the markers, and what the summary and the tables make of them."""

from __future__ import annotations

import csv
import dataclasses
import json
import re
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchmarks.flops import args_cost
from benchmarks.her_paper import (
    experiment,
    extensions_push,
    markers,
    multi_goal,
    report,
    runner,
    shaped_reward,
    single_goal,
    stats,
    strategies,
    tables,
)

FIGURES = {
    f.name: f
    for f in (multi_goal.FIGURE, single_goal.FIGURE, shaped_reward.FIGURE, strategies.FIGURE)
}
FIGURES[extensions_push.FIGURE.name] = extensions_push.FIGURE


def planned(tmp_path: Path, figure: experiment.Figure, *extra: str) -> list[runner.Run]:
    argv = ["--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs"), *extra]
    return experiment.plan(figure, experiment.parser(figure).parse_args(argv))


def one(tmp_path: Path, figure: experiment.Figure, variant: str, *extra: str) -> runner.Run:
    runs = planned(
        tmp_path, figure, "--seeds", "1", "--envs", "FetchPush-v4", "--variants", variant, *extra
    )
    (run,) = runs
    return run


def finished(run: runner.Run, success: list[float], **fields: Any) -> None:
    """A run as the runner leaves it: the CSV (eval every 400 steps, 100 s each), the marker."""
    run.csv.parent.mkdir(parents=True, exist_ok=True)
    with open(run.csv, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(runner.CSV_COLUMNS)
        writer.writerows((400 * i, i, 100.0 * i, s, 0.0) for i, s in enumerate(success, 1))
    marker = {"args": list(run.args), "env_steps": 400 * len(success)}
    run.marker.write_text(json.dumps({**marker, **fields}))


def with_checkpoint(run: runner.Run, last_steps: int) -> None:
    run.run_dir.mkdir(parents=True, exist_ok=True)
    (run.run_dir / "checkpoint.pt").write_bytes(b"")
    (run.run_dir / "progress.csv").write_text(f"env_steps,epoch\n400,1\n{last_steps},2\n")


@pytest.fixture
def evals(monkeypatch: pytest.MonkeyPatch) -> list[Path]:
    """`hindsight eval` replaced: every final policy scores 0.87; the calls are recorded."""
    calls: list[Path] = []

    def fake(run_dir: Path, episodes: int, seed: int) -> dict[str, float]:
        assert (episodes, seed) == (100, markers.EVAL_SEED)
        calls.append(run_dir)
        return {"success_rate": 0.87}

    monkeypatch.setattr(markers, "evaluate", fake)
    return calls


def args_of(figure: str, variant: str, seed: int = 1) -> tuple[str, ...]:
    fig = FIGURES[figure]
    variants = [v for v in fig.variants if v.name == variant]
    return runner.run_args("FetchPush-v4", variants[0], seed, multi_goal.PUSH_STEPS, None, ())


def test_the_markers_of_the_runs_in_flight_keep_their_arguments() -> None:
    """multi_goal's Push runs were started with these arguments (collect_mode=sync,
    random_steps=0 and precision=fp32 written out later: they were the preset's way then);
    `state()` refuses others."""
    head = ["--preset", "fetch-push", "--env", "FetchPush-v4", "--seed", "1"]
    head += ["--total-steps", "384000", "--set", "save_storage=true", "--set", "torch_threads=1"]
    head += ["--set", "collect_mode=sync", "--set", "exploration.random_steps=0"]
    head += ["--set", "precision=fp32"]
    head += ["--progress", "lines"]
    assert list(args_of("multi_goal", "ddpg")) == [*head, "--strategy", "none"]
    assert list(args_of("multi_goal", "her-future-k4")) == [
        *head,
        *("--strategy", "future", "--replay-k", "4"),
    ]


@pytest.mark.parametrize(
    ("figure", "variant", "same_as"),
    [
        ("shaped_reward", "her-sparse", "her-future-k4"),
        ("shaped_reward", "ddpg-sparse", "ddpg"),
        ("strategies", "future-k4", "her-future-k4"),
        ("strategies", "final-k1", "her-final-k1"),
        ("extensions_push", "her-future-k4", "her-future-k4"),
    ],
)
def test_the_same_training_in_two_figures_has_the_same_arguments(
    figure: str, variant: str, same_as: str
) -> None:
    for seed in (1, 2):
        assert args_of(figure, variant, seed) == args_of("multi_goal", same_as, seed)


def test_a_single_goal_run_is_another_training() -> None:
    her = [v for v in single_goal.FIGURE.variants if v.name == "her-future-k4"][0]
    extra = single_goal.FIGURE.extra
    args = runner.run_args("FetchPush-v4", her, 1, multi_goal.PUSH_STEPS, None, extra)
    assert args != args_of("multi_goal", "her-future-k4")


def test_a_run_finished_by_another_figure_is_copied_not_trained(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    source = one(tmp_path, multi_goal.FIGURE, "her-future-k4", "--budget", "800")
    finished(source, [0.2, 0.9], final_success_100=0.93)
    (twin,) = planned(
        tmp_path, strategies.FIGURE, "--seeds", "1", "--budget", "800", "--variants", "future-k4"
    )
    monkeypatch.setattr(runner, "launch", lambda run: pytest.fail(f"{run.run_dir} launched"))
    runner.execute([twin], jobs=1)
    assert runner.state(twin) == "done"
    assert twin.csv.read_text() == source.csv.read_text()
    marker = markers.read(twin.marker)
    assert marker["shared_from"] == "multi_goal/FetchPush-v4__her-future-k4__s1"
    assert marker["final_success_100"] == 0.93 and marker["args"] == list(twin.args)


def test_a_copy_names_the_original_not_the_copy(tmp_path: Path) -> None:
    source = one(tmp_path, multi_goal.FIGURE, "her-future-k4", "--budget", "800")
    finished(source, [0.5])
    (copy,) = markers.share_finished(
        [one(tmp_path, strategies.FIGURE, "future-k4", "--budget", "800")]
    )
    source.marker.unlink()  # now only the copy has these arguments
    source.csv.unlink()
    (again,) = markers.share_finished(
        [one(tmp_path, extensions_push.FIGURE, "her-future-k4", "--budget", "800")]
    )
    assert markers.read(again.marker)["shared_from"] == "multi_goal/FetchPush-v4__her-future-k4__s1"


def test_other_arguments_or_a_checkpoint_of_its_own_mean_no_sharing(tmp_path: Path) -> None:
    finished(one(tmp_path, multi_goal.FIGURE, "her-future-k4", "--budget", "800"), [0.5])
    other_budget = one(tmp_path, strategies.FIGURE, "future-k4", "--budget", "1200")
    single = one(tmp_path, single_goal.FIGURE, "her-future-k4", "--budget", "800")
    partial = one(tmp_path, extensions_push.FIGURE, "her-future-k4", "--budget", "800")
    with_checkpoint(partial, 400)
    assert markers.share_finished([other_budget, single, partial]) == []
    assert not any(r.marker.exists() for r in (other_budget, single, partial))


def test_a_finished_run_is_marked_with_its_100_episode_score(
    tmp_path: Path, evals: list[Path]
) -> None:
    run = one(tmp_path, multi_goal.FIGURE, "ddpg", "--budget", "800")
    with_checkpoint(run, 800)
    (run.run_dir / "train.log").write_text("python -m hindsight train\n")
    with open(run.run_dir / "progress.csv", "w", newline="") as f:
        csv.writer(f).writerows(
            [runner.CSV_COLUMNS, (400, 1, 10.0, 0.1, 0.0), (800, 2, 20.0, 0.3, 0.1)]
        )
    marker = runner.finish(run)
    assert evals == [run.run_dir]
    saved = markers.read(run.marker)
    assert saved == marker
    assert (saved["final_success"], saved["final_success_100"]) == (0.3, 0.87)
    assert (saved["final_eval_episodes"], saved["final_eval_seed"]) == (100, markers.EVAL_SEED)


def test_a_failed_final_eval_still_marks_the_run_without_a_score(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(run_dir: Path, episodes: int, seed: int) -> dict[str, float]:
        raise subprocess.CalledProcessError(1, ["hindsight", "eval"], stderr="no checkpoint")

    monkeypatch.setattr(markers, "evaluate", broken)
    run = one(tmp_path, multi_goal.FIGURE, "ddpg", "--budget", "800")
    run.run_dir.mkdir(parents=True)
    (run.run_dir / "train.log").write_text("")
    with open(run.run_dir / "progress.csv", "w", newline="") as f:
        csv.writer(f).writerows([runner.CSV_COLUMNS, (800, 1, 10.0, 0.2, 0.0)])
    runner.finish(run)
    assert runner.state(run) == "done"
    assert "final_success_100" not in markers.read(run.marker)


def test_backfill_scores_old_markers_whose_checkpoint_is_the_marked_epoch(
    tmp_path: Path, evals: list[Path]
) -> None:
    runs = planned(tmp_path, multi_goal.FIGURE, "--budget", "800", "--envs", "FetchPush-v4")
    ready, gone, moved, scored = runs[:4]
    for run in runs[:4]:
        finished(run, [0.1, 0.4])  # markers at 800 env steps, as the old finish() wrote them
    with_checkpoint(ready, 800)
    with_checkpoint(moved, 1200)  # trained on after its marker: not the marked policy
    with_checkpoint(scored, 800)
    scored.marker.write_text(json.dumps({**markers.read(scored.marker), "final_success_100": 0.5}))
    assert markers.backfill(runs) == 1
    assert evals == [ready.run_dir]
    assert markers.read(ready.marker)["final_success_100"] == 0.87
    for run in (gone, moved):
        assert "final_success_100" not in markers.read(run.marker)
    assert markers.read(scored.marker)["final_success_100"] == 0.5


def test_backfill_of_a_shared_run_scores_the_original_once(
    tmp_path: Path, evals: list[Path]
) -> None:
    source = one(tmp_path, multi_goal.FIGURE, "her-future-k4", "--budget", "800")
    finished(source, [0.1, 0.4])
    with_checkpoint(source, 800)
    copies = [
        one(tmp_path, strategies.FIGURE, "future-k4", "--budget", "800"),
        one(tmp_path, shaped_reward.FIGURE, "her-sparse", "--budget", "800"),
    ]
    assert markers.share_finished(copies[:1]) and markers.share_finished(copies[1:])
    assert markers.backfill(copies) == 2
    assert evals == [source.run_dir]
    for marker in (source.marker, *(c.marker for c in copies)):
        assert markers.read(marker)["final_success_100"] == 0.87


def summary_of(runs: list[runner.Run]) -> dict[str, Any]:
    fig = single_goal.FIGURE
    return report.summary("single_goal", fig.title, runs, fig.findings, fig.budgets, reps=200)


def test_the_summary_scores_a_method_by_100_episodes_only_when_every_run_has_them(
    tmp_path: Path,
) -> None:
    runs = planned(
        tmp_path, single_goal.FIGURE, "--budget", "1200", "--variants", "ddpg", "her-future-k4"
    )
    for run in runs:
        her = run.variant == "her-future-k4"
        fields = {"final_success_100": 0.9 + 0.01 * run.seed} if her or run.seed < 3 else {}
        finished(run, [0.0, 0.2, 1.0 if her else 0.1], **fields)
    methods = {m["variant"]: m for m in summary_of(runs)["methods"]}
    her, ddpg = methods["her-future-k4"], methods["ddpg"]
    assert her["score"] == "final_success_100" and her["mean"]["point"] == pytest.approx(0.92)
    assert ddpg["score"] == "last_eval" and ddpg["mean"]["point"] == pytest.approx(0.1)
    assert ddpg["final_success_100"] == [0.91, 0.92, None]
    data = summary_of(runs)
    (finding,) = data["findings"]
    assert finding["claims"][0]["scores"] == ["final_success_100", "last_eval"]
    assert "final_success_100" in str(data["statistic"]) and "last_eval" in str(data["statistic"])


def test_steps_to_0_9_are_the_first_eval_at_it_and_their_median_counts_misses_as_slowest(
    tmp_path: Path,
) -> None:
    runs = planned(
        tmp_path, single_goal.FIGURE, "--budget", "1600", "--variants", "ddpg", "her-future-k4"
    )
    curves = {
        ("her-future-k4", 1): [0.0, 0.9, 0.5, 1.0],
        ("her-future-k4", 2): [0.0, 0.3, 0.95, 1.0],
        ("her-future-k4", 3): [0.0, 0.3, 0.5, 0.8],
        ("ddpg", 1): [0.0, 0.3, 0.5, 0.95],
    }
    for run in runs:
        finished(run, curves.get((run.variant, run.seed), [0.0] * 4))
    methods = {m["variant"]: m for m in summary_of(runs)["methods"]}
    assert methods["her-future-k4"]["steps_to_0.9"] == [800, 1200, None]
    assert methods["her-future-k4"]["steps_to_0.9_median"] == 1200
    assert methods["ddpg"]["steps_to_0.9"] == [1600, None, None]
    assert methods["ddpg"]["steps_to_0.9_median"] is None


def test_core_hours_are_the_runs_wall_seconds_times_the_cores_its_processes_used(
    tmp_path: Path,
) -> None:
    runs = planned(
        tmp_path, single_goal.FIGURE, "--budget", "1200", "--variants", "ddpg", "her-future-k4"
    )
    for run in runs:
        finished(run, [0.0, 0.1, 0.2])  # 300 wall seconds each
    shared = runs[0]
    shared.marker.write_text(json.dumps({**markers.read(shared.marker), "shared_from": "x/y"}))
    data = summary_of(runs)
    assert data["core_hours"] == pytest.approx(6 * 300 / 3600, abs=0.01)
    assert data["core_hours_shared"] == pytest.approx(300 / 3600, abs=0.01)
    assert data["recipe"] == ["fetch-push"]
    eight = dataclasses.replace(report.read_curve(runs[1].csv), marker={"args": ["--workers", "8"]})
    assert report.core_hours([eight]) == pytest.approx(8 * 300 / 3600)
    on_two = dataclasses.replace(eight, marker={**eight.marker, "cpus": 2})
    assert report.core_hours([on_two]) == pytest.approx(2 * 300 / 3600)  # 8 ranks on 2 cores


def test_update_tflop_is_each_runs_gflop_per_env_step_times_its_env_steps(
    tmp_path: Path,
) -> None:
    """Machine-free cost beside the core-hours: fetch-push's 0.0741 GFLOP per env step (the
    formula of benchmarks.flops on the run's own arguments) over each run's 1,200 steps."""
    runs = planned(
        tmp_path, single_goal.FIGURE, "--budget", "1200", "--variants", "ddpg", "her-future-k4"
    )
    for run in runs:
        finished(run, [0.0, 0.1, 0.2])
    gflop = args_cost(tuple(runs[0].args))
    assert gflop is not None and gflop.gflop_per_env_step == pytest.approx(0.0741, abs=1e-4)
    data = summary_of(runs)
    assert data["update_tflop"] == pytest.approx(6 * 1200 * 0.0741 / 1000, abs=0.06)
    assert data["update_tflop_shared"] == 0.0
    assert {m["update_tflop"] for m in data["methods"]} == {round(3 * 1200 * 0.0741e-3, 1)}
    unknown = dataclasses.replace(report.read_curve(runs[0].csv), marker={"args": ["--nope"]})
    assert report.update_tflop([unknown]) is None  # arguments this version refuses
    bare = dataclasses.replace(unknown, marker={})
    assert report.update_tflop([bare]) is None  # no arguments: not the default config's cost
    assert args_cost(("--env", "NoSuchEnv-v0")) is None


def test_the_tables_fill_the_rows_that_ran_and_say_not_run_yet_for_the_others(
    tmp_path: Path,
) -> None:
    runs = planned(
        tmp_path, extensions_push.FIGURE, "--budget", "800", "--variants", "her-future-k4", "fresh"
    )
    for run in runs:
        # 40 evals of 10 episodes: 20 at 0.5, then 20 at 0.9 (fresh) or 0.6 (the recipe)
        late = 0.9 if run.variant == "fresh" else 0.6
        finished(run, [0.5] * 20 + [late] * 20, final_success_100=0.8)
    fig = extensions_push.FIGURE
    data = report.summary(fig.name, fig.title, runs, fig.findings, fig.budgets, reps=200)
    text = tables.section(fig, json.loads(json.dumps(data)), "")
    fresh, speed = [line for line in text.splitlines() if "fresh > her-future-k4" in line]
    # 3 runs at 0.8 on 100 episodes each: the CI is the binomial noise of 300 episodes
    assert re.search(r"0\.80 \[0\.7\d, 0\.8\d\] / 0\.80", fresh)
    assert "final_success_100" in fresh
    assert "8,400 (3/3) / not reached (0/3)" in fresh  # steps to 0.9: fresh / baseline
    assert "| inconclusive |" in fresh  # both end at 0.8 over 100 episodes
    # learning speed: the mean eval over the run, 0.70 against 0.55, on 400 episodes a run
    assert "(learning speed)" in speed and "| auc |" in speed and "| confirmed |" in speed
    assert re.search(r"0\.70 \[0\.6\d, 0\.7\d\] / 0\.70 \[0\.6\d, 0\.7\d\] \(n = 3\)", speed)
    assert re.search(r"0\.55 \[0\.5\d, 0\.5\d\]", speed)
    gcsl = [line for line in text.splitlines() if "gcsl > her-future-k4" in line]
    assert "not run yet" in gcsl[0] and "3 seeds x 384k" in gcsl[0]
    assert "Recipe fetch-push" in text
    empty = tables.section(fig, None, "")
    assert empty.count("not run yet") == 2 * len(fig.findings)


def test_a_speed_claim_without_a_gap_says_so_instead_of_asking_for_steps() -> None:
    """Two methods with the same curve: more env steps would not make one learn faster."""
    finding = report.Finding("f", "paper", (report.Claim("E", "a", "b", measure="auc"),))
    curve = report.Curve(np.array([4.0, 8.0]), np.array([1.0, 2.0]), np.array([0.5, 1.0]))
    curves = {("E", "a"): [curve] * 3, ("E", "b"): [curve] * 3}
    aucs = {k: np.array([[c.auc] for c in curves[("E", k)]]) for k in ("a", "b")}
    est = stats.final_estimates({f"E|{k}": v for k, v in aucs.items()}, 200)
    out = report.judge(finding, {}, curves, {"E": 8}, {("E", "a"): 3, ("E", "b"): 3}, est)
    (claim,) = out["claims"]
    assert claim["verdict"] == "inconclusive" and claim["scores"] == ["auc", "auc"]
    assert "needed" not in claim and claim["note"].startswith("no gap")
    assert curve.auc == 0.75


def test_a_score_claim_without_a_gap_at_the_full_budget_asks_for_nothing_more() -> None:
    """Both sides solve the task within the planned budget (Fig 4 here): asking for that same
    budget again would say nothing; short of it, the full budget is what it needs."""
    finding = report.Finding("f", "paper", (report.Claim("E", "a", "b"),))

    def ending(*ends: float) -> list[report.Curve]:
        steps, wall = np.array([4.0, 8.0]), np.array([1.0, 2.0])
        return [report.Curve(steps, wall, np.array([0.5, end])) for end in ends]

    curves = {("E", "a"): ending(0.99, 0.99, 0.95), ("E", "b"): ending(0.93, 0.96, 0.96)}
    scores = {f"E|{k}": np.array(report.scores(curves[("E", k)]))[:, None] for k in "ab"}
    est = stats.final_estimates(scores, 200)
    planned = {("E", "a"): 3, ("E", "b"): 3}
    (spent,) = report.judge(finding, est, curves, {"E": 8}, planned)["claims"]
    assert spent["verdict"] == "inconclusive" and "needed" not in spent
    assert "at the full budget" in spent["note"] and "budget is spent" in spent["note"]
    (short,) = report.judge(finding, est, curves, {"E": 16}, planned)["claims"]
    assert short["needed"]["env_steps"] == 16 and "note" not in short


def test_a_claim_waits_for_every_planned_run_before_a_verdict() -> None:
    """One run a side gives point CIs that always look separated: not a verdict."""
    finding = report.Finding("f", "paper", (report.Claim("E", "a", "b"),))
    one = report.Curve(np.array([4.0]), np.array([1.0]), np.array([1.0]))
    low = report.Curve(np.array([4.0]), np.array([1.0]), np.array([0.0]))
    curves = {("E", "a"): [one], ("E", "b"): [low]}
    est = stats.final_estimates({"E|a": np.array([[1.0]]), "E|b": np.array([[0.0]])}, 200)
    partial = report.judge(finding, est, curves, {"E": 4}, {("E", "a"): 3, ("E", "b"): 3})
    assert partial["verdict"] == "inconclusive"
    assert partial["claims"][0]["incomplete"] == "a: 1 of 3 runs, b: 1 of 3 runs"
    whole = report.judge(finding, est, curves, {"E": 4}, {("E", "a"): 1, ("E", "b"): 1})
    assert whole["verdict"] == "confirmed"


def test_a_finding_with_planned_claims_not_run_is_not_confirmed() -> None:
    """Claims the matrix plans but has not run keep the finding open; claims outside the
    reduced matrix (Fig 5's six other shapes) do not: its verdict is on the planned ones."""
    finding = report.Finding(
        "f", "paper", (report.Claim("E", "a", "b"), report.Claim("F", "a", "b"))
    )
    curves = {
        ("E", "a"): [report.Curve(np.array([4.0]), np.array([1.0]), np.array([1.0]))],
        ("E", "b"): [report.Curve(np.array([4.0]), np.array([1.0]), np.array([0.0]))],
    }
    est = stats.final_estimates({"E|a": np.array([[1.0]]), "E|b": np.array([[0.0]])}, 200)
    on_e = {("E", "a"): 1, ("E", "b"): 1}
    waiting = report.judge(
        finding, est, curves, {"E": 4, "F": 4}, {**on_e, ("F", "a"): 1, ("F", "b"): 1}
    )
    assert waiting["claims"][0]["verdict"] == "confirmed"
    assert waiting["verdict"] == "inconclusive"
    assert waiting["partial"] == "1 of 2 claims confirmed, 1 not run yet"
    reduced = report.judge(finding, est, curves, {"E": 4, "F": 4}, on_e)
    assert reduced["verdict"] == "confirmed"
    assert reduced["partial"] == "on the 1 planned of 2 claims (1 outside the planned matrix)"


def test_each_score_brings_the_eval_episodes_behind_it() -> None:
    """The two-level bootstrap's trials: 100 for final_success_100, one periodic eval's
    episodes (as the run's arguments resolve them) for last_eval, all of them for auc."""
    args = ["--preset", "fetch-push", "--env", "FetchPush-v4", "--eval-episodes", "80"]
    steps, wall = np.array([4.0, 8.0]), np.array([1.0, 2.0])
    scored = report.Curve(
        steps,
        wall,
        np.array([0.5, 1.0]),
        {"args": args, markers.SCORE: 0.9, "final_eval_episodes": 100},
    )
    assert report.trials([scored]) == [100]
    unscored = dataclasses.replace(scored, marker={"args": args})
    assert report.trials([unscored]) == [80]
    assert report.trials([unscored], report.AUC) == [160]
    from_preset = dataclasses.replace(scored, marker={"args": args[:4]})
    assert report.trials([from_preset]) == [10]  # the fetch-push preset's eval_episodes
    assert report.trials([dataclasses.replace(scored, marker={})]) == [0]  # no arguments
