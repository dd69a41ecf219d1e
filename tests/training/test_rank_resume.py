"""Per-rank resume: every rank of a multi-rank run saves its own state beside rank 0's
checkpoint and takes it back on resume, so a stopped and resumed run is the uninterrupted
one, rank by rank. A rank file that does not fit (missing, another moment, another number
of ranks) is not used, and a line says which and why."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from benchmarks.crash import checkpoint_state, compare, progress_rows
from hindsight.runio.checkpoint import save_checkpoint
from hindsight.runio.ranks import mismatch, rank_home, resume_state, weights_only
from hindsight.runio.rundir import remove_orphans
from hindsight.runio.runlock import clear_run

FLAGS = [
    "--env", "FetchReach-v4", "--algo", "ddpg", "--seed", "5", "--num-envs", "2",
    "--batch-size", "32", "--progress", "none", "--set", "cycles_per_epoch=1",
    "--set", "updates_per_cycle=2", "--set", "eval_episodes=1",
    "--set", "learner.hidden_sizes=[16,16]", "--set", "save_storage=true",
    "--set", "checkpoint_every=1",
]  # fmt: skip
"""The scale of the two-rank tests in tests/test_distributed.py, with 2 envs: two ranks x 2
envs x T = 50 is 200 env steps an epoch (episodes of FetchReach never end early)."""


def saved(config: dict[str, Any], epoch: int, rank: int, world_size: int = 2) -> dict[str, Any]:
    """The parts of a saved payload that decide whether a rank file fits rank 0's."""
    counters = {"epoch": epoch, "cycle": 0, "env_steps": 200 * epoch, "updates": 2 * epoch}
    return {
        "config": config,
        "counters": counters,
        "rank": {"rank": rank, "world_size": world_size},
        "rng": {"numpy": rank},
        "storage": {"size": rank},
    }


def test_a_rank_file_of_the_same_save_fits_rank_zeros_checkpoint():
    assert mismatch(saved({"seed": 3}, 4, 0), saved({"seed": 3}, 4, 1), rank=1) == ""


@pytest.mark.parametrize(
    ("own", "why"),
    [
        (saved({"seed": 3}, 3, 1), "it is from epoch 3, 600 env steps, checkpoint.pt from epoch 4"),
        (saved({"seed": 3}, 4, 2), "it holds the state of rank 2"),
        (saved({"seed": 3}, 4, 1, world_size=3), "saved by 3 ranks, checkpoint.pt by 2"),
        (saved({"seed": 7}, 4, 1), "another config than checkpoint.pt"),
    ],
    ids=["another-epoch", "another-rank", "another-world-size", "another-run"],
)
def test_a_rank_file_of_another_save_does_not_fit_and_says_why(own, why):
    assert why in mismatch(saved({"seed": 3}, 4, 0), own, rank=1)


def test_rank_zero_keeps_its_checkpoint_and_other_ranks_take_their_own_file(tmp_path, capsys):
    main, own = saved({"seed": 3}, 4, 0), saved({"seed": 3}, 4, 1)
    save_checkpoint(rank_home(tmp_path, 1) / "checkpoint.pt", own)
    assert resume_state(tmp_path, main, 0, 2) is main
    assert resume_state(tmp_path, main, 1, 2)["storage"] == {"size": 1}
    assert capsys.readouterr().err == ""


def test_a_rank_without_its_file_resumes_from_the_weights_alone_and_says_so(tmp_path, capsys):
    main = saved({"seed": 3}, 4, 0)
    state = resume_state(tmp_path, main, 1, 2)
    assert state == weights_only(main) and "storage" not in state and "rng" not in state
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hindsight: note: rank 1 resumes from rank 0's")
    assert "empty replay storage" in err[0]
    assert "ranks/rank_1/checkpoint.pt does not exist" in err[0]


def test_a_stale_rank_file_is_not_mixed_in(tmp_path, capsys):
    save_checkpoint(rank_home(tmp_path, 1) / "checkpoint.pt", saved({"seed": 3}, 3, 1))
    state = resume_state(tmp_path, saved({"seed": 3}, 4, 0), 1, 2)
    assert "storage" not in state
    assert "does not fit: it is from epoch 3" in capsys.readouterr().err


def test_another_number_of_ranks_is_reported_once_by_rank_zero(tmp_path, capsys):
    main = saved({"seed": 3}, 4, 0)
    save_checkpoint(rank_home(tmp_path, 1) / "checkpoint.pt", saved({"seed": 3}, 4, 1))
    states = [resume_state(tmp_path, main, rank, 3) for rank in range(3)]
    assert states[0] is main and all("storage" not in s for s in states[1:])
    (line,) = capsys.readouterr().err.splitlines()
    assert "ranks 1-2 resume from rank 0's weights alone" in line
    assert "checkpoint.pt was saved by 2 rank(s), this run has 3" in line


def test_a_single_process_checkpoint_names_no_world_size_and_one_process_resumes_it(
    tmp_path, capsys
):
    main = saved({"seed": 3}, 4, 0)
    del main["rank"]
    assert resume_state(tmp_path, main, 0, 1) is main
    assert capsys.readouterr().err == ""


def test_a_checkpoint_from_before_rank_files_is_known_by_its_workers(tmp_path, capsys):
    main = saved({"seed": 3, "workers": 2}, 4, 0)
    del main["rank"]  # written by 2 ranks before ranks saved files of their own
    assert "storage" not in resume_state(tmp_path, main, 1, 2)
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("hindsight: note: rank 1 resumes") and "does not exist" in line


def test_temp_files_in_rank_folders_are_removed_and_overwrite_deletes_them(tmp_path):
    orphans = [
        rank_home(tmp_path, 1) / "checkpoint.pt.abc.tmp",
        rank_home(tmp_path, 3) / "checkpoints" / "epoch_0002.pt.x.tmp",
    ]
    for orphan in orphans:
        orphan.parent.mkdir(parents=True, exist_ok=True)
        orphan.write_bytes(b"half a file")
    assert sorted(remove_orphans(tmp_path)) == sorted(orphans)
    assert tmp_path / "ranks" in clear_run(tmp_path) and not (tmp_path / "ranks").exists()


# --- real ranks ----------------------------------------------------------------------------


def train(out: Path, total_steps: int, *extra: str, resume: bool = False) -> str:
    """`hindsight train --workers 2` (or `--resume`); returns its stderr."""
    where = ["--resume", str(out)] if resume else ["--out", str(out), "--workers", "2", *FLAGS]
    cmd = [sys.executable, "-m", "hindsight", "train", *where, "--total-steps", str(total_steps)]
    proc = subprocess.run([*cmd, *extra], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stderr


def run_state(out: Path) -> dict[str, Any]:
    """Every checkpoint file of a run (each rank's latest and numbered copies), by path."""
    files = sorted(p.relative_to(out) for p in out.rglob("*.pt"))
    return {str(path): checkpoint_state(out / path) for path in files}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A two-rank run of 3 epochs, and the same run stopped after its first and resumed."""
    root = tmp_path_factory.mktemp("rank_resume")
    train(root / "whole", 600)
    train(root / "split", 200)
    shutil.copytree(root / "split", root / "stopped")  # for a resume by another world size
    err = train(root / "split", 600, resume=True)
    assert "hindsight: note" not in err, err  # every rank had its own file, and it fit
    return {"whole": root / "whole", "split": root / "split", "stopped": root / "stopped"}


@pytest.mark.slow
def test_each_rank_saves_its_own_checkpoint_beside_rank_zeros(runs):
    files = set(run_state(runs["whole"]))
    assert {"checkpoint.pt", "ranks/rank_1/checkpoint.pt"} <= files
    assert {"checkpoints/epoch_0001.pt", "ranks/rank_1/checkpoints/epoch_0001.pt"} <= files
    rank0 = checkpoint_state(runs["whole"] / "checkpoint.pt")
    rank1 = checkpoint_state(runs["whole"] / "ranks/rank_1/checkpoint.pt")
    assert rank0["rank"] == {"rank": 0, "world_size": 2} and rank1["rank"]["rank"] == 1
    assert compare(rank0["storage"], rank1["storage"])  # the ranks collected different data


@pytest.mark.slow
def test_a_stopped_two_rank_run_resumes_bit_for_bit_on_every_rank(runs):
    whole, split = run_state(runs["whole"]), run_state(runs["split"])
    assert whole.keys() == split.keys()
    for path in whole:  # weights, storage, sampler, generators, counters of each rank
        assert compare(whole[path], split[path], path) == []
    rows = progress_rows(runs["whole"] / "progress.csv")
    assert rows == progress_rows(runs["split"] / "progress.csv") and len(rows) == 3


@pytest.mark.slow
def test_a_resume_by_another_number_of_ranks_says_so_and_runs_on(runs):
    # `--resume --workers 3` is refused (the run's config is kept); torchrun sets the ranks.
    out = runs["stopped"]
    torchrun = [sys.executable, "-m", "torch.distributed.run", "--standalone"]
    cmd = [*torchrun, "--nproc-per-node", "3", "-m", "hindsight", "train", "--resume", str(out),
           "--total-steps", "500"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    notes = [line for line in proc.stderr.splitlines() if line.startswith("hindsight: note: ranks")]
    assert notes == [
        "hindsight: note: ranks 1-2 resume from rank 0's weights alone, with fresh streams and an "
        "empty replay storage: checkpoint.pt was saved by 2 rank(s), this run has 3"
    ]
    rank = [checkpoint_state(rank_home(out, r) / "checkpoint.pt") for r in range(3)]
    assert rank[0]["counters"]["env_steps"] == 200 + 300  # one more epoch, of 3 x 2 x 50
    # Rank 0 kept its episodes of epoch 1; ranks 1 and 2 hold only those of epoch 2.
    assert [r["storage"]["size"] for r in rank] == [4, 2, 2]


@pytest.mark.slow
def test_sigterm_stops_every_rank_at_one_cycle_and_the_resume_is_the_uninterrupted_run(tmp_path):
    """A stop signal to `hindsight train --workers 2` reaches both ranks once; they stop
    between two cycles of an epoch with their checkpoints saved, exit 143, and the resumed
    run ends exactly as the run that was never stopped."""
    flags = ["--set", "cycles_per_epoch=4"]  # 800 env steps an epoch: stops land mid-epoch
    train(tmp_path / "whole", 8000, *flags)
    out = tmp_path / "stopped"
    cmd = [sys.executable, "-m", "hindsight", "train", "--out", str(out), "--workers", "2",
           *FLAGS, *flags, "--total-steps", "8000"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while len(progress_rows(out / "progress.csv") if (out / "progress.csv").exists() else []) < 1:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 143, err
    (line,) = [x for x in err.splitlines() if x.startswith("hindsight: interrupted")]
    steps = int(line.split(" at step ")[1].split(";")[0])
    assert "checkpoint saved" in line and 800 <= steps < 8000
    for rank in range(2):  # both ranks saved the same moment
        counters = checkpoint_state(rank_home(out, rank) / "checkpoint.pt")["counters"]
        assert counters["env_steps"] == steps
    err = train(out, 8000, resume=True)
    assert "hindsight: note" not in err, err  # every rank had its own file, and it fit
    whole, resumed = run_state(tmp_path / "whole"), run_state(out)
    assert whole.keys() == resumed.keys()
    for path in whole:
        assert compare(whole[path], resumed[path], path) == []
    assert progress_rows(tmp_path / "whole" / "progress.csv") == progress_rows(out / "progress.csv")
