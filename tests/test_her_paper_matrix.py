"""The paper figures' matrix as one queue (`benchmarks.her_paper.matrix`): the order rows
fill in, each set of run arguments once, runs on every core alone, and speeds only where a
kind has finished."""

from __future__ import annotations

import json
import signal
import time
from collections.abc import Sequence
from pathlib import Path

import pytest

from benchmarks.her_paper import (
    experiment,
    matrix,
    multi_goal,
    runner,
    schedule,
    shaped_reward,
    single_goal,
    slide_8workers,
)


def test_the_queue_fills_every_row_with_a_seed_before_any_row_gets_a_second(
    tmp_path: Path,
) -> None:
    todo = matrix.queue(tmp_path / "out", tmp_path / "runs")
    first = [(f.name, r.env, r.variant, r.seed) for f, r in todo[:5]]
    assert first == [
        ("multi_goal", "FetchPush-v4", v, 1)
        for v in ("ddpg", "ddpg+count", "her-final-k1", "her-future-k4")
    ] + [("multi_goal", "FetchPush-v4", "ddpg", 2)]
    places = [f.name if f is not multi_goal.FIGURE else f"multi_goal {r.env}" for f, r in todo]
    assert list(dict.fromkeys(places)) == [
        "multi_goal FetchPush-v4",
        "single_goal",
        "shaped_reward",
        "strategies",
        "extensions_push",
        "multi_goal FetchPickAndPlace-v4",
        "slide_8workers",
    ]


def test_a_partial_run_is_queued_before_every_new_one(tmp_path: Path) -> None:
    todo = matrix.queue(tmp_path / "out", tmp_path / "runs")
    slide = next(r for f, r in todo if f is slide_8workers.FIGURE)  # last in the order
    slide.run_dir.mkdir(parents=True)
    (slide.run_dir / "checkpoint.pt").write_bytes(b"")
    (slide.run_dir / runner.PLANNED).write_text(json.dumps(list(slide.args)))
    again = matrix.queue(tmp_path / "out", tmp_path / "runs")
    assert again[0][1] == slide
    assert [r for _, r in again[1:]] == [r for _, r in todo if r != slide]  # the rest in order


def test_the_queue_holds_every_planned_run_once_by_its_arguments(tmp_path: Path) -> None:
    todo = matrix.queue(tmp_path / "out", tmp_path / "runs")
    queued = [r.args for _, r in todo]
    assert len(queued) == len(set(queued))
    for figure in {f.name: f for f, _ in matrix.QUEUE}.values():
        argv = ["--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs")]
        planned = experiment.plan(figure, experiment.parser(figure).parse_args(argv))
        assert {r.args for r in planned} <= set(queued), figure.name
    assert not any(f is shaped_reward.FIGURE and r.variant == "her-sparse" for f, r in todo)


class Launched(Exception):
    """Raised by a stand-in launch: the runner got this far."""


def small_runs(tmp_path: Path) -> tuple[runner.Run, runner.Run, runner.Run]:
    """Fig 4's ddpg at 800 steps, the two-thread 8-worker FetchSlide run at its 2M, Fig 4's HER
    at 800."""
    argv = ["--seeds", "1", "--out", str(tmp_path / "o"), "--runs", str(tmp_path / "r")]
    fig4 = experiment.parser(single_goal.FIGURE).parse_args([*argv, "--budget", "800"])
    one, two = experiment.plan(single_goal.FIGURE, fig4)
    report_args = experiment.parser(slide_8workers.FIGURE).parse_args(argv)
    (whole,) = experiment.plan(slide_8workers.FIGURE, report_args)
    return one, whole, two


def test_a_run_keeps_busy_its_ranks_times_their_torch_threads() -> None:
    fixed = ["--set", "torch_threads=1"]  # what runner.run_args gives every run
    assert runner.cores(fixed) == 1
    assert runner.cores([*fixed, "--workers", "8"]) == 8
    assert runner.cores([*fixed, "--set", "torch_threads=2"]) == 2  # the last --set wins
    assert runner.cores(["--workers", "4", *fixed, "--set", "torch_threads=2"]) == 8
    # read as train reads them: the preset's own threads (fetch-pickandplace-grasp: 2), then flags
    assert runner.cores(["--preset", "fetch-pickandplace-grasp"]) == 2
    assert runner.cores(["--preset", "fetch-pickandplace-grasp", *fixed]) == 1
    assert runner.cores(["--preset", "fetch-pickandplace-grasp", "--workers", "3"]) == 6


def test_a_run_resolves_its_cores_once_though_the_runner_asks_at_every_poll(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    one, whole, _ = small_runs(tmp_path)
    resolved: list[tuple[str, ...]] = []
    real = runner.known_train_config

    def counted(args: Sequence[str]) -> object:
        resolved.append(tuple(args))
        return real(args)

    monkeypatch.setattr(runner, "known_train_config", counted)
    assert [runner.slots(whole, 2) for _ in range(5)] == [2] * 5
    assert [one.cores for _ in range(5)] == [1] * 5
    assert resolved == [whole.args, one.args]


def test_a_run_on_every_core_waits_for_every_slot_and_holds_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    one, whole, two = small_runs(tmp_path)
    assert (whole.cores, runner.slots(whole, 2), runner.slots(whole, 16)) == (2, 2, 2)
    log: list[str] = []

    class Child:  # exits (with a failure, so no marker is written) when first polled
        def __init__(self, run: runner.Run) -> None:
            self.name = run.env
            self.returncode: int | None = None
            log.append(f"start {self.name}")

        def poll(self) -> int | None:
            if self.returncode is None:
                self.returncode = 1
                log.append(f"end {self.name}")
            return self.returncode

    monkeypatch.setattr(runner, "launch", Child)
    monkeypatch.setattr(runner.time, "sleep", lambda s: None)
    with pytest.raises(SystemExit, match="3 run\\(s\\) failed"):
        runner.execute([one, whole, two], jobs=2)
    assert log == [
        "start FetchPush-v4",
        "end FetchPush-v4",
        "start FetchSlide-v4",  # the two-thread run, alone
        "end FetchSlide-v4",
        "start FetchPush-v4",
        "end FetchPush-v4",
    ]


def test_a_run_on_every_core_that_will_not_fit_leaves_its_slots_to_the_runs_behind_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    one, whole, two = small_runs(tmp_path)
    started: list[runner.Run] = []

    def launch(run: runner.Run) -> None:
        started.append(run)
        if len(started) == 2:
            raise Launched()  # both one-process runs are running at once

    monkeypatch.setattr(runner, "launch", launch)
    known = {schedule.kind(r.args): schedule.Speed(10.0, 0.0, 1) for r in (one, whole)}
    with pytest.raises(Launched):  # 800 steps at 10/s: 80 s, in time; the whole-machine 2M: not
        runner.execute([one, whole, two], 2, schedule.Deadline(time.time() + 600, known))
    assert started == [one, two]
    assert "later" in capsys.readouterr().out


def test_a_kind_with_no_finished_run_waits_unless_rate_gives_its_speed(tmp_path: Path) -> None:
    out = tmp_path / "out"
    todo = matrix.queue(out, tmp_path / "runs")
    push, pnp = todo[0][1], next(r for _, r in todo if r.env == "FetchPickAndPlace-v4")
    marker = out / "multi_goal" / "done_push.done.json"
    marker.parent.mkdir(parents=True)
    marker.write_text(json.dumps({"args": list(push.args), "env_steps_per_s": 200.0}))
    later = schedule.Deadline.filling(time.time() + 3600, out, None, [push, pnp])
    assert later.fits(push, push.total_steps)[0]  # 384k at 200/s: 32 min
    fits, why = later.fits(pnp, pnp.total_steps)
    assert not fits and "no finished run of FetchPickAndPlace-v4" in why and "--rate" in why
    rated = schedule.Deadline.filling(time.time() + 3600, out, 1000.0, [push, pnp])
    assert rated.speeds[schedule.kind(push.args)].env_steps_per_s == 200.0  # measured wins
    assert rated.speeds[schedule.kind(pnp.args)].env_steps_per_s == 1000.0
    assert rated.fits(pnp, pnp.total_steps)[0]  # 848k at 1000/s: 14 min


def test_a_run_finished_during_the_sitting_replaces_rate_for_the_rest_of_its_kind(
    tmp_path: Path,
) -> None:
    out = tmp_path / "out"
    todo = matrix.queue(out, tmp_path / "runs")
    first, second = [r for _, r in todo if r.env == "FetchPickAndPlace-v4"][:2]
    sitting = schedule.Deadline.filling(time.time() + 3600, out, 100.0, [first, second])
    fits, why = sitting.fits(second, second.total_steps)
    assert not fits and "--rate" in why  # 848k at 100/s: 141 min, in a sitting of 60
    first.marker.parent.mkdir(parents=True)
    first.marker.write_text(json.dumps({"args": list(first.args), "env_steps_per_s": 400.0}))
    fits, why = sitting.refreshed().fits(second, second.total_steps)  # as the sitting does
    assert fits and "400/s, median of 1 finished runs" in why  # 35 min


def test_a_run_put_off_starts_in_the_same_sitting_when_a_finished_run_shows_it_fits(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    one, _, two = small_runs(tmp_path)  # Fig 4's two runs: 800 steps each, of one kind
    one.run_dir.mkdir(parents=True)  # one is partial, 700 of its 800 steps done
    (one.run_dir / "checkpoint.pt").write_bytes(b"")
    (one.run_dir / runner.PLANNED).write_text(json.dumps(list(one.args)))
    (one.run_dir / "progress.csv").write_text("env_steps,wall_seconds\n700,7000\n")
    started: list[runner.Run] = []

    class Child:  # finishes when first polled, at 100 env steps/s
        def __init__(self, run: runner.Run) -> None:
            started.append(run)
            self.returncode: int | None = None

        def poll(self) -> int:
            self.returncode = 0
            return 0

    def ended(run: runner.Run, returncode: int | None, stopped: bool) -> bool:
        run.marker.parent.mkdir(parents=True, exist_ok=True)
        run.marker.write_text(json.dumps({"args": list(run.args), "env_steps_per_s": 100.0}))
        return True

    monkeypatch.setattr(runner, "launch", Child)
    monkeypatch.setattr(runner, "_ended", ended)
    monkeypatch.setattr(runner.time, "sleep", lambda s: None)
    # at --rate 0.5: one's last 100 steps take 200 s of the 600 left, two's 800 take 1,600
    deadline = schedule.Deadline.filling(time.time() + 600, tmp_path / "o", 0.5, [one, two])
    runner.execute([one, two], 1, deadline)
    out = capsys.readouterr().out
    assert started == [one, two]  # two, put off at 0.5/s, fits at one's 100/s: 8 s
    assert out.count("later   ") == 1 and "not started" not in out


def test_the_list_counts_done_runs_and_hours_left_at_the_measured_speed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = ["--out", str(out), "--runs", str(tmp_path / "runs"), "--list"]
    todo = matrix.queue(out, tmp_path / "runs")
    push = todo[0][1]
    push.marker.parent.mkdir(parents=True)
    marker = {"args": list(push.args), "env_steps_per_s": 384_000 / 3600, "final_eval_seconds": 0}
    push.marker.write_text(json.dumps(marker))
    matrix.main(argv)
    rows = [line.strip("| ").split(" | ") for line in capsys.readouterr().out.splitlines()]
    by_place = {(row[0], row[1]): row[2:] for row in rows if len(row) == 6}
    assert by_place[("multi_goal", "FetchPush-v4")] == ["1", "11", "4.22M", "11.0"]  # 1 h a run
    assert by_place[("slide_8workers", "FetchSlide-v4")] == ["0", "3", "6.00M", "?"]

    slide = next(r for f, r in todo if f.name == "slide_8workers")  # a first part: 1M in 2 h
    slide.run_dir.mkdir(parents=True)
    (slide.run_dir / "progress.csv").write_text("env_steps,wall_seconds\n1000000,7200\n")
    matrix.main(argv)
    rows = [line.strip("| ").split(" | ") for line in capsys.readouterr().out.splitlines()]
    by_place = {(row[0], row[1]): row[2:] for row in rows if len(row) == 6}
    assert by_place[("slide_8workers", "FetchSlide-v4")] == ["0", "3", "5.00M", "2.0 + ?"]


def test_rate_without_until_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="give --until"):
        matrix.main(["--out", str(tmp_path), "--rate", "100"])


def test_with_span_a_run_longer_than_the_sitting_starts_and_one_that_would_fit_another_waits(
    tmp_path: Path,
) -> None:
    _, whole, _ = small_runs(tmp_path)  # 2M env steps
    speed = {schedule.kind(whole.args): schedule.Speed(200.0, 60.0, 1)}  # ~2.8 h
    now = time.time()
    three_hours = schedule.Deadline(now + 3 * 3600, speed)
    assert three_hours.decide(whole, whole.total_steps, now, span=True)[0] == "start"
    two_hours = schedule.Deadline(now + 2 * 3600, speed)
    assert two_hours.decide(whole, whole.total_steps, now, span=False)[0] == "later"
    verdict, why = two_hours.decide(whole, whole.total_steps, now, span=True)
    assert verdict == "span" and "longer than the sitting" in why
    # Opened 2 h ago with 1 h left: the run fits a fresh sitting of 3 h, so it waits for one.
    assert two_hours.decide(whole, whole.total_steps, now - 3600, span=True)[0] == "later"
    # With under SPAN_MIN_SECONDS left a part would be mostly start-up and saving: none starts.
    nearly_over = schedule.Deadline(now + schedule.SPAN_MIN_SECONDS - 1, speed)
    assert nearly_over.decide(whole, whole.total_steps, now, span=True)[0] == "later"


def test_a_spanning_run_is_stopped_at_until_and_left_to_resume(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _, whole, _ = small_runs(tmp_path)
    signals: list[int] = []

    class Child:  # trains until signalled, then saves and exits 143 as `hindsight train` does
        returncode: int | None = None

        def __init__(self, run: runner.Run) -> None:
            run.run_dir.mkdir(parents=True)
            (run.run_dir / runner.PLANNED).write_text(json.dumps(list(run.args)))
            (run.run_dir / "progress.csv").write_text("env_steps,wall_seconds\n40000,200.0\n")

        def send_signal(self, signum: int) -> None:
            signals.append(signum)
            (whole.run_dir / "checkpoint.pt").write_bytes(b"")
            self.returncode = 143

        def poll(self) -> int | None:
            return self.returncode

    monkeypatch.setattr(runner, "launch", Child)
    speed = {schedule.kind(whole.args): schedule.Speed(200.0, 60.0, 1)}
    monkeypatch.setattr(schedule, "SPAN_MIN_SECONDS", 0.5)
    runner.execute([whole], 2, schedule.Deadline(time.time() + 1.0, speed), span=True)
    out = capsys.readouterr().out
    assert signals == [signal.SIGTERM] and runner.state(whole) == "partial"
    assert "span " in out and "stop " in out and "paused " in out and "FAILED" not in out
    assert "40,000 of 2,000,000 env steps" in out and not whole.marker.exists()
    # The next sitting plans the rest at the run's own speed so far: 200 env steps/s.
    own = schedule.own_speed(whole.run_dir)
    assert own is not None and own.env_steps_per_s == 200.0
    later = schedule.Deadline.filling(time.time() + 60, tmp_path / "o", None, [whole])
    assert "its own so far" in later.fits(whole, whole.total_steps - 40_000)[1]
