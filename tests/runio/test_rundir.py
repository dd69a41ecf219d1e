"""The run directory survives kills: atomic rewrites, orphaned temp files removed, numbered
copies written before the latest checkpoint, curves with one point still visible."""

from __future__ import annotations

from collections.abc import Sized
from typing import Any, cast

import matplotlib.axes
import pytest

from hindsight.config import TrainConfig
from hindsight.runio.checkpoint import load_checkpoint, save_checkpoints
from hindsight.runio.logger import _truncate_after
from hindsight.runio.plots import plot_runs
from hindsight.runio.rundir import check_out_dir, remove_orphans
from hindsight.training.runs import resume, train

TINY: dict[str, Any] = dict(
    env_id="BitFlipping-v0",
    env_kwargs={"n_bits": 4},
    algo="dqn",
    num_envs=2,
    cycles_per_epoch=2,
    updates_per_cycle=2,
    eval_episodes=2,
    progress="none",
)

HEADER = "env_steps,wall_seconds,epoch,eval_success_rate"


def test_resume_keeps_each_checkpointed_epoch_once_and_drops_a_row_cut_short(tmp_path):
    path = tmp_path / "progress.csv"
    rows = ["8,0.1,1,0.0", "16,0.2,2,0.5", "16,0.2,2,0.5", "24,0.3,3,1.0", "32,0.4,4"]
    path.write_text("\n".join([HEADER, *rows]))  # a kill cut the epoch-4 row short
    assert _truncate_after(path, epoch=4) == HEADER.split(",")
    assert path.read_text().splitlines() == [HEADER, *rows[:2], rows[3]]
    assert [p.name for p in tmp_path.iterdir()] == ["progress.csv"]  # no temp file left


def test_a_numbered_copy_is_written_before_the_latest_and_shares_its_bytes(tmp_path):
    latest, numbered = tmp_path / "checkpoint.pt", tmp_path / "checkpoints" / "epoch_0002.pt"
    save_checkpoints(latest, {"counters": {"epoch": 2}}, numbered)
    assert latest.read_bytes() == numbered.read_bytes()
    assert load_checkpoint(latest)["counters"]["epoch"] == 2


def test_a_numbered_copy_survives_a_kill_before_the_latest_is_replaced(tmp_path, monkeypatch):
    latest, numbered = tmp_path / "checkpoint.pt", tmp_path / "checkpoints" / "epoch_0002.pt"
    save_checkpoints(latest, {"counters": {"epoch": 1}}, None)

    def killed(name: str) -> None:
        if name == "numbered":
            raise KeyboardInterrupt("kill -9")

    monkeypatch.setattr("hindsight.runio.checkpoint.crash_point", killed)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoints(latest, {"counters": {"epoch": 2}}, numbered)
    assert load_checkpoint(latest)["counters"]["epoch"] == 1  # still valid, one epoch behind
    assert load_checkpoint(numbered)["counters"]["epoch"] == 2  # and the copy is there


@pytest.mark.slow
def test_temp_files_a_killed_writer_left_are_removed_when_a_run_starts(tmp_path):
    out = tmp_path / "run"
    train(TrainConfig(**TINY, total_steps=16, out=str(out)))
    orphans = [out / "checkpoint.pt.abc123.tmp", out / "checkpoints" / "epoch_0001.pt.x.tmp"]
    for orphan in orphans:
        orphan.parent.mkdir(exist_ok=True)
        orphan.write_bytes(b"half a file")
    resume(out, {"total_steps": 32})
    assert not any(o.exists() for o in orphans)
    assert remove_orphans(out) == []


def test_checking_out_creates_nothing(tmp_path):
    check_out_dir(tmp_path / "a" / "b")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_curve_of_one_epoch_is_drawn_with_markers(tmp_path, monkeypatch):
    out = tmp_path / "run"
    train(TrainConfig(**TINY, total_steps=8, out=str(out)))
    lines = []
    plot = matplotlib.axes.Axes.plot

    def recording_plot(self, *args, **kwargs):
        drawn = plot(self, *args, **kwargs)
        lines.extend(drawn)
        return drawn

    monkeypatch.setattr(matplotlib.axes.Axes, "plot", recording_plot)
    plot_runs([out], tmp_path / "curves.png")
    assert len(lines) == 1 and len(cast(Sized, lines[0].get_xdata())) == 1
    assert lines[0].get_marker() not in (None, "None", "", " ")
