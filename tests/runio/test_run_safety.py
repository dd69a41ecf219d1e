"""A run directory nobody destroys by accident: no silent overwrite, one writer at a
time, torn progress rows put back, resumes that cannot change the run, exit statuses that
tell refused input (2) from a crash (1), and clear lines for the cases that were vague.

Every case asserts its exit status, exactly one line on stderr with the problem and the fix,
and that the run directory is unchanged (or, after a crash, still resumable).
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import torch

from hindsight.config import TrainConfig, replace
from hindsight.config.checks import ConfigError
from hindsight.runio import runlock
from hindsight.runio.checkpoint import load_checkpoint
from hindsight.runio.logger import ProgressLogger
from hindsight.training.runs import resume, train
from tests.test_bad_inputs import BIT, run_cli, tree

TINY = [
    "--num-envs", "2", "--set", "cycles_per_epoch=2", "--set", "updates_per_cycle=2",
    "--set", "eval_episodes=2", "--progress", "none",
]  # fmt: skip
LIB_TINY = dict(num_envs=2, cycles_per_epoch=2, updates_per_cycle=2, eval_episodes=2)


def bit_config(out: Path, total_steps: int = 40, **extra) -> TrainConfig:
    fields = dict(LIB_TINY, progress="none", save_storage=True, checkpoint_every=1)
    fields.update(extra)
    return TrainConfig(
        env_id="BitFlipping-v0",
        env_kwargs={"n_bits": 4},
        algo="dqn",
        total_steps=total_steps,
        out=str(out),
        **fields,  # type: ignore[arg-type]
    )


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """A finished 3-epoch DQN run on bit flipping with a numbered copy per epoch."""
    out = tmp_path_factory.mktemp("safety") / "bit"
    train(bit_config(out))
    assert load_checkpoint(out)["counters"]["epoch"] >= 3
    return out


@pytest.fixture
def copy(run, tmp_path) -> Path:
    target = tmp_path / "run"
    shutil.copytree(run, target)
    return target


def one_line(capsys, argv: list[str], status: int, *words: str) -> str:
    got = run_cli(argv)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert got == status, err
    assert len(lines) == 1 and "Traceback" not in err, err
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def refused(capsys, argv: list[str], root: Path, *words: str) -> str:
    before = tree(root)
    line = one_line(capsys, argv, 2, *words)
    assert line.startswith("hindsight: error: ")
    assert tree(root) == before
    return line


def train_argv(out: Path, *flags: str) -> list[str]:
    return ["train", *BIT, *TINY, "--total-steps", "16", "--out", str(out), *flags]


# --- 1. no silent overwrite -------------------------------------------------------------

OVERWRITE_CASES = [
    ("same-command", []),
    (
        "other-algo",
        ["--algo", "ddpg", "--env", "tests.toy_envs:PointGoalEnv", "--env-kwargs", "{}"],
    ),
    ("other-seed", ["--seed", "3"]),
    ("more-steps", ["--total-steps", "400"]),
]


@pytest.mark.slow
@pytest.mark.parametrize(
    "flags", [c[1] for c in OVERWRITE_CASES], ids=[c[0] for c in OVERWRITE_CASES]
)
def test_train_into_an_existing_run_is_refused_and_names_resume_and_overwrite(
    capsys, copy, tmp_path, flags
):
    refused(
        capsys, train_argv(copy, *flags), tmp_path, "already holds a run", "--resume", "--overwrite"
    )


@pytest.mark.slow
@pytest.mark.parametrize("keep", ["config.json", "progress.csv", "checkpoint.pt", "checkpoints"])
def test_any_part_of_a_run_counts_as_a_run(capsys, copy, tmp_path, keep):
    for path in copy.iterdir():
        if path.name != keep:
            shutil.rmtree(path) if path.is_dir() else path.unlink()
    refused(capsys, train_argv(copy), tmp_path, "already holds a run", "--overwrite")


@pytest.mark.slow
def test_overwrite_deletes_the_whole_old_run_and_never_mixes_numbered_copies(capsys, copy):
    (copy / "notes.txt").write_text("mine")  # not a run file: stays
    old_copies = sorted(p.name for p in (copy / "checkpoints").iterdir())
    assert len(old_copies) >= 3
    assert (
        run_cli(train_argv(copy, "--overwrite", "--seed", "9", "--set", "checkpoint_every=1")) == 0
    )
    new_copies = sorted(p.name for p in (copy / "checkpoints").iterdir())
    epochs = load_checkpoint(copy)["counters"]["epoch"]
    assert new_copies == [f"epoch_{e:04d}.pt" for e in range(1, epochs + 1)]
    assert len(new_copies) < len(old_copies)  # the old run's later copies are gone
    for name in new_copies:
        assert load_checkpoint(copy / "checkpoints" / name)["config"]["seed"] == 9
    rows = (copy / "progress.csv").read_text().splitlines()[1:]
    assert len(rows) == epochs
    assert (copy / "notes.txt").read_text() == "mine"


@pytest.mark.slow
def test_make_run_repeats_the_same_overwrite_command(capsys, tmp_path):
    out = tmp_path / "reach"
    for _ in range(2):
        assert run_cli(train_argv(out, "--overwrite")) == 0, capsys.readouterr().err
    assert len((out / "progress.csv").read_text().splitlines()) >= 2
    assert "--overwrite" in Path("Makefile").read_text().split("run: $(STAMP)")[1].split("\n\n")[0]


@pytest.mark.slow
def test_a_directory_without_run_files_is_not_a_run(capsys, tmp_path):
    out = tmp_path / "planned"
    out.mkdir()
    (out / "train.log").write_text("launcher notes\n")  # what benchmarks/her_paper leaves
    assert run_cli(train_argv(out)) == 0
    assert (out / "train.log").read_text() == "launcher notes\n"


def test_overwrite_and_resume_together_are_refused(capsys, copy, tmp_path):
    refused(capsys, ["train", "--resume", str(copy), "--overwrite"], tmp_path, "give one")


def test_the_library_refuses_an_existing_run_too(copy):
    from hindsight.config.checks import ConfigError

    before = tree(copy)
    with pytest.raises(ConfigError, match="already holds a run"):
        train(bit_config(copy, total_steps=16))
    assert tree(copy) == before


# --- 2. one writer at a time ------------------------------------------------------------


@pytest.fixture
def holder(copy):
    """Another process holding the run's lock, as a training process does."""
    code = (
        "import fcntl, os, sys, time\n"
        f"fd = os.open({str(copy)!r}, os.O_RDONLY)\n"
        "fcntl.flock(fd, fcntl.LOCK_EX)\n"
        "print('locked', flush=True)\n"
        "time.sleep(3600)\n"  # killed when the test ends
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
    yield proc
    proc.kill()
    proc.wait()


def test_a_second_writer_is_refused_with_the_holders_pid(capsys, copy, tmp_path, holder):
    line = refused(capsys, train_argv(copy, "--overwrite"), tmp_path, "being written")
    assert f"process {holder.pid}" in line and "another --out" in line


def test_resuming_a_run_that_is_still_training_is_refused(capsys, copy, tmp_path, holder):
    line = refused(capsys, ["train", "--resume", str(copy)], tmp_path, "being written")
    assert str(holder.pid) in line


@pytest.mark.slow
def test_eval_and_plot_read_a_live_run(capsys, copy, tmp_path, holder):
    assert run_cli(["eval", str(copy), "--episodes", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 2
    assert run_cli(["plot", str(copy), "-o", str(tmp_path / "live.png")]) == 0
    assert (tmp_path / "live.png").stat().st_size > 0


def test_the_lock_is_released_when_the_writer_ends(copy):
    runlock.acquire(copy)
    runlock.release(copy)
    fd = os.open(copy, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # would raise if still held
    os.close(fd)


@pytest.mark.slow
def test_two_train_processes_on_one_out_one_is_refused(tmp_path):
    out = tmp_path / "shared"
    argv = [sys.executable, "-m", "hindsight", "train", *BIT, *TINY]
    argv += ["--total-steps", "100000000", "--out", str(out)]  # the first runs until killed
    first = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 600
        while not (out / "progress.csv").exists():  # the first holds the lock
            assert first.poll() is None and time.monotonic() < deadline, first.communicate()
            time.sleep(0.1)
        second = subprocess.run(argv, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stderr
        assert second.stderr.count("\n") == 1
        assert "already holds a run" in second.stderr or "being written" in second.stderr
        overwrite = subprocess.run(
            [*argv, "--overwrite"], capture_output=True, text=True, timeout=120
        )
        assert overwrite.returncode == 2 and f"process {first.pid}" in overwrite.stderr
    finally:
        first.kill()
        first.wait()


# --- 3. torn and missing progress rows ---------------------------------------------------


def rows_of(path: Path) -> list[str]:
    return path.read_text().splitlines()[1:]


def tear(path: Path, keep: float | int) -> None:
    """A power cut after the checkpoint's fsync: the last row loses its line end and, with
    `keep` a fraction, the rest of the line after that fraction, or with `keep` -N its last
    N characters (a value cut short: 0.001 kept as 0.0)."""
    data = path.read_bytes()
    body = data.rstrip(b"\r\n")
    start = body.rfind(b"\n") + 1
    if isinstance(keep, float):
        cut = start + max(1, int((len(body) - start) * keep))
    else:
        cut = len(body) + keep
    path.write_bytes(data[:cut])


@pytest.mark.slow
@pytest.mark.parametrize(
    "keep",
    [0.5, 0.1, 0.9, 0, -1, -2],
    ids=["half", "tenth", "most", "no-line-end", "last-digit-cut", "value-cut-short"],
)
def test_a_torn_last_row_is_put_back_from_the_checkpoint(capsys, copy, keep):
    path = copy / "progress.csv"
    before = rows_of(path)
    tear(path, keep)
    epoch = load_checkpoint(copy)["counters"]["epoch"]
    resume(copy, {"total_steps": 56})
    after = rows_of(path)
    assert after[:epoch] == before  # every row of epochs 1..N, as first written
    assert [int(r.split(",")[2]) for r in after] == list(range(1, len(after) + 1))
    err = capsys.readouterr().err
    assert f"the row of epoch {epoch}" in err and "put back from checkpoint.pt" in err


@pytest.mark.slow
def test_a_missing_middle_row_is_reported(capsys, copy):
    path = copy / "progress.csv"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join([lines[0], *lines[2:]]))  # epoch 1's row deleted
    resume(copy, {"total_steps": 56})
    err = capsys.readouterr().err
    assert "lacks the rows of epoch(s) 1" in err and "cannot be restored" in err


@pytest.mark.slow
def test_a_deleted_progress_csv_gets_the_checkpoints_row_back(capsys, copy):
    (copy / "progress.csv").unlink()
    epoch = load_checkpoint(copy)["counters"]["epoch"]
    resume(copy, {"total_steps": 56})
    rows = rows_of(copy / "progress.csv")
    assert rows[0].split(",")[2] == str(epoch)
    err = capsys.readouterr().err
    assert f"the row of epoch {epoch} was missing" in err and f"epoch(s) 1-{epoch - 1}" in err


@pytest.mark.slow
def test_an_intact_log_resumes_without_warnings(capsys, copy):
    resume(copy, {"total_steps": 56})
    assert "warning" not in capsys.readouterr().err


# --- resume may not change the run -------------------------------------------------------

RESUME_CHANGES = [
    ("other-out", ["--out", "{tmp}/other"], "writes into", "drop --out"),
    ("seed", ["--seed", "7"], "cannot change seed", "fresh --out"),
    ("batch-size", ["--batch-size", "99"], "cannot change batch_size", "drop that flag"),
    ("buffer", ["--set", "buffer_size=500"], "cannot change buffer_size", "drop that flag"),
    ("replay-k", ["--replay-k", "2"], "cannot change her.replay_k", "drop that flag"),
    ("num-envs", ["--num-envs", "3"], "cannot change num_envs", "drop that flag"),
    ("workers", ["--workers", "2"], "cannot change workers", "drop that flag"),
    ("eval-episodes", ["--set", "eval_episodes=7"], "cannot change eval_episodes", "drop"),
    ("dqn-tau", ["--set", "learner.tau=0.5"], "cannot change learner.tau", "drop that flag"),
    ("preset", ["--preset", "bitflip"], "cannot change", "resuming"),
]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("flags", "problem", "fix"), [c[1:] for c in RESUME_CHANGES], ids=[c[0] for c in RESUME_CHANGES]
)
def test_a_resume_that_would_change_the_run_is_refused(capsys, copy, tmp_path, flags, problem, fix):
    flags = [f.replace("{tmp}", str(tmp_path)) for f in flags]
    refused(capsys, ["train", "--resume", str(copy), *flags], tmp_path, problem, fix)
    assert not (tmp_path / "other").exists()


EDITS = [
    ("seed", {"seed": 7}, "seed=7"),
    ("batch", {"batch_size": 12}, "batch_size=12"),
    ("nested", {"learner": {"tau": 0.3}}, "learner.tau=0.3"),
    ("kwargs", {"env_kwargs": {"n_bits": 5}}, "env_kwargs="),
]


@pytest.mark.slow
@pytest.mark.parametrize(("edit", "named"), [c[1:] for c in EDITS], ids=[c[0] for c in EDITS])
def test_a_hand_edited_config_json_is_refused_not_ignored(capsys, copy, tmp_path, edit, named):
    path = copy / "config.json"
    config = json.loads(path.read_text())
    for key, value in edit.items():
        config[key] = (
            {**config[key], **value} if isinstance(value, dict) and key != "env_kwargs" else value
        )
    path.write_text(json.dumps(config))
    refused(capsys, ["train", "--resume", str(copy)], tmp_path, named, "undo the edit")


@pytest.mark.slow
def test_a_resume_may_raise_the_budget_and_repeat_the_flags_it_was_made_with(capsys, copy):
    config = json.loads((copy / "config.json").read_text())
    argv = ["train", "--resume", str(copy), "--total-steps", "56", "--seed", str(config["seed"])]
    assert run_cli([*argv, "--progress", "none"]) == 0, capsys.readouterr().err
    assert json.loads((copy / "config.json").read_text())["total_steps"] == 56


# --- checkpoints: corrupt, foreign, only numbered copies ---------------------------------


def spoil_checkpoint(run: Path, how: str) -> None:
    path = run / "checkpoint.pt"
    if how == "corrupt":
        path.write_bytes(path.read_bytes()[:200])
    elif how == "foreign":
        torch.save({"weights": torch.zeros(2)}, path)
    elif how == "pickle":
        import pickle

        path.write_bytes(pickle.dumps({"os": os.getcwd}))
    elif how == "text":
        path.write_text("not a checkpoint")
    elif how == "empty":
        path.write_bytes(b"")


@pytest.mark.slow
@pytest.mark.parametrize("how", ["corrupt", "foreign", "pickle", "text", "empty"])
@pytest.mark.parametrize("command", ["eval", "resume"])
def test_a_corrupt_or_foreign_checkpoint_is_not_loaded_for_safety(
    capsys, copy, tmp_path, how, command
):
    spoil_checkpoint(copy, how)
    argv = ["eval", str(copy)] if command == "eval" else ["train", "--resume", str(copy)]
    line = refused(capsys, argv, tmp_path, "not a hindsight checkpoint", "not loaded, for safety")
    assert "weights_only" not in line
    newest = sorted((copy / "checkpoints").iterdir())[-1]
    assert str(newest) in line  # the newest numbered copy is offered


@pytest.mark.parametrize("command", ["eval", "resume"])
def test_without_checkpoint_pt_the_newest_numbered_copy_is_offered(capsys, copy, tmp_path, command):
    (copy / "checkpoint.pt").unlink()
    newest = sorted((copy / "checkpoints").iterdir())[-1]
    argv = ["eval", str(copy)] if command == "eval" else ["train", "--resume", str(copy)]
    line = refused(capsys, argv, tmp_path, "no checkpoint at", f"newest numbered copy is {newest}")
    assert f"hindsight eval {newest}" in line and f"cp {newest}" in line


def test_a_numbered_copy_can_be_evaluated_directly(capsys, copy):
    newest = sorted((copy / "checkpoints").iterdir())[-1]
    assert run_cli(["eval", str(newest), "--episodes", "2"]) == 0


def flip_bytes(path: Path, count: int = 100) -> None:
    """Flip `count` bytes inside the largest tensor of the checkpoint at `path` (the file is
    replaced, not written through: it may be a hard link to a numbered copy)."""
    data = torch.load(path, weights_only=True)
    tensors = [t for part in ("learner", "storage") for t in leaves(data.get(part, {}))]
    raw = max(tensors, key=lambda t: t.numel()).numpy().tobytes()
    content = bytearray(path.read_bytes())
    start = content.find(raw[:256])
    assert start >= 0 and len(raw) > 2 * count
    for i in range(start + 8, start + 8 + count):
        content[i] ^= 0xFF
    path.unlink()
    path.write_bytes(bytes(content))


def leaves(value: object) -> list[torch.Tensor]:
    if torch.is_tensor(value):
        return [value]
    if isinstance(value, dict):
        return [t for v in value.values() for t in leaves(v)]
    return []


@pytest.mark.slow
@pytest.mark.parametrize("command", ["eval", "resume"])
def test_a_damaged_checkpoint_is_refused_naming_the_newest_good_copy(
    capsys, copy, tmp_path, command
):
    copies = sorted((copy / "checkpoints").iterdir())
    flip_bytes(copy / "checkpoint.pt")
    flip_bytes(copies[-1])  # the newest copy is damaged too: the one before is offered
    argv = ["eval", str(copy)] if command == "eval" else ["train", "--resume", str(copy)]
    line = refused(capsys, argv, tmp_path, f"{copy / 'checkpoint.pt'} is damaged", "not loaded")
    assert f"newest good numbered copy is {copies[-2]}" in line, line
    assert f"cp {copies[-2]} {copy / 'checkpoint.pt'}" in line


@pytest.mark.slow
def test_resuming_a_checkpoint_older_than_the_run_is_refused_and_rewrites_nothing(
    capsys, copy, tmp_path
):
    # checkpoint.pt put back from a backup: the run has two later epochs.
    copies = sorted((copy / "checkpoints").iterdir())
    shutil.copy(copies[0], copy / "checkpoint.pt")
    line = refused(capsys, ["train", "--resume", str(copy)], tmp_path, "is at epoch 1 but")
    assert f"progress.csv logs epoch {len(copies)}" in line
    assert f"continue from the latest: cp {copies[-1]} {copy / 'checkpoint.pt'}" in line
    assert "move aside the progress.csv rows and numbered copies after it" in line
    with pytest.raises(ConfigError, match="is at epoch 1 but"):
        resume(copy)  # the library refuses it too


@pytest.mark.slow
def test_a_malicious_pickle_is_refused_in_one_line_without_torch_warnings(copy):
    import pickle

    (copy / "checkpoint.pt").write_bytes(pickle.dumps({"os": os.getcwd}))
    cmd = [sys.executable, "-m", "hindsight", "eval", str(copy)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "not loaded, for safety" in proc.stderr, proc.stderr


# --- memory and disk ---------------------------------------------------------------------

MEMORY_CASES = [
    ("buffer-1e12", ["--set", "buffer_size=1000000000000"], "replay storage"),
    ("batch-1e9", ["--batch-size", "1000000000"], "per minibatch"),
    ("both", ["--set", "buffer_size=100000000000", "--batch-size", "100000000"], "GB"),
]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("flags", "figure"), [c[1:] for c in MEMORY_CASES], ids=[c[0] for c in MEMORY_CASES]
)
def test_a_buffer_or_batch_too_large_for_memory_is_refused_with_the_figure(
    capsys, tmp_path, flags, figure
):
    out = tmp_path / "run"
    line = refused(
        capsys, train_argv(out, *flags), tmp_path, "GB available", "lower --set buffer_size"
    )
    assert figure in line
    assert not out.exists()


def full_disk(monkeypatch, free: int = 1000) -> None:
    usage = shutil.disk_usage("/")
    monkeypatch.setattr(
        "hindsight.runio.rundir.shutil.disk_usage",
        lambda _: type(usage)(usage.total, usage.total, free),
    )


def test_a_full_disk_at_the_checkpoint_names_the_path_and_the_space(capsys, tmp_path, monkeypatch):
    full_disk(monkeypatch)

    def enforce_fail(*args, **kwargs):
        raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 64 vs 0")

    monkeypatch.setattr(torch, "save", enforce_fail)
    out = tmp_path / "run"
    line = one_line(
        capsys, train_argv(out), 1, "no space left to write", "checkpoint.pt", "needs about"
    )
    assert "enforce fail" not in line and "error.log" in line
    assert not list(out.glob("*.tmp"))  # no half-written checkpoint left


def test_a_full_disk_at_a_progress_row_names_the_file(capsys, tmp_path, monkeypatch):
    full_disk(monkeypatch, free=0)

    def no_space(name: str) -> None:
        if name == "progress-append":
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("hindsight.runio.logger.crash_point", no_space)
    out = tmp_path / "run"
    line = one_line(capsys, train_argv(out), 1, f"no space left to write {out / 'progress.csv'}")
    assert "free some space" in line


@pytest.mark.parametrize("command", ["plot", "video"])
def test_plot_and_video_on_a_full_disk_leave_no_empty_file(
    capsys, run, tmp_path, monkeypatch, command
):
    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    if command == "plot":
        monkeypatch.setattr("matplotlib.figure.Figure.savefig", no_space)
        target = tmp_path / "curve.png"
    else:
        monkeypatch.setattr("hindsight.runio.video._write", no_space)
        target = tmp_path / "policy.gif"
    one_line(
        capsys, [command, str(run), "-o", str(target)], 1, "no space left to write", str(target)
    )
    assert list(tmp_path.iterdir()) == []  # neither a 0-byte file nor a temp file


def test_a_write_torch_stops_part_way_says_cannot_write_not_enforce_fail(tmp_path):
    from hindsight.runio.rundir import DiskFullError, disk_full_error

    torn = RuntimeError(
        "[enforce fail at inline_container.cc:783] . PytorchStreamWriter failed writing file "
        "data/3: file write failed"
    )
    error = disk_full_error(tmp_path / "checkpoint.pt", 60_000, torn)
    assert isinstance(error, DiskFullError) and error.strerror is not None
    assert error.strerror.startswith(f"cannot write {tmp_path / 'checkpoint.pt'} (about 60.0 KB)")
    assert "enforce" not in error.strerror and "file-size limit" in error.strerror


@pytest.mark.slow
def test_a_file_size_limit_says_cannot_write_and_names_the_limit(tmp_path):
    import resource

    def limited() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (30_000, 30_000))

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "hindsight", "train", *BIT, *TINY, "--total-steps", "40",
           "--out", str(out)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, preexec_fn=limited)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert f"cannot write {out / 'checkpoint.pt'}" in proc.stderr
    assert "file-size limit (ulimit -f: 30.0 KB)" in proc.stderr
    assert (out / "error.log").exists() and not list(out.rglob("*.tmp"))


# --- output paths and rendering ----------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    ("output", "written"),
    [("curve", "curve.png"), ("curve.pdf", "curve.pdf"), ("figs/", "figs/curves.png")],
    ids=["no-suffix", "pdf", "folder-slash"],
)
def test_plot_prints_the_path_it_really_wrote(capsys, run, tmp_path, output, written):
    assert run_cli(["plot", str(run), "-o", f"{tmp_path}/{output}"]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {tmp_path / written}"
    assert (tmp_path / written).stat().st_size > 0


@pytest.mark.slow
def test_plot_into_an_existing_folder_writes_inside_it(capsys, run, tmp_path):
    assert run_cli(["plot", str(run), "-o", str(tmp_path)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {tmp_path / 'curves.png'}"


def test_video_into_a_folder_writes_inside_it(capsys, run, tmp_path, monkeypatch):
    monkeypatch.setattr(
        "hindsight.runio.video._write", lambda path, frames, fps: path.write_bytes(b"v")
    )
    assert run_cli(["video", str(run), "-o", str(tmp_path), "--episodes", "1"]) == 0
    assert str(tmp_path / "policy.mp4") in capsys.readouterr().out
    assert (tmp_path / "policy.mp4").read_bytes() == b"v"


@pytest.mark.parametrize(
    ("gl", "error"),
    [
        ("osmesa", "AttributeError: 'NoneType' object has no attribute 'glGetError'"),
        ("glfw", "mujoco.FatalError: gladLoadGL error"),
        ("bogus", "RuntimeError: invalid value for environment variable MUJOCO_GL: bogus"),
    ],
)
def test_a_mujoco_gl_that_cannot_render_names_egl(capsys, run, tmp_path, monkeypatch, gl, error):
    monkeypatch.setenv("MUJOCO_GL", gl)

    def broken(*args, **kwargs):
        raise RuntimeError(error)

    monkeypatch.setattr("hindsight.runio.video._render_env", broken)
    line = refused(
        capsys, ["video", str(run), "-o", str(tmp_path / "v.gif")], tmp_path, f"MUJOCO_GL={gl}"
    )
    assert "use MUJOCO_GL=egl" in line


@pytest.fixture(scope="module")
def fetch_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fetch") / "reach"
    config = TrainConfig(
        env_id="FetchReach-v4", algo="ddpg", total_steps=50, num_envs=1, progress="none"
    )
    train(replace(config, {"out": str(out), "cycles_per_epoch": 1, "updates_per_cycle": 1,
                           "eval_episodes": 1, "learner.hidden_sizes": [8]}))  # fmt: skip
    return out


@pytest.mark.slow
@pytest.mark.parametrize("gl", ["bogus", "osmesa", "glfw"])
def test_a_real_mujoco_render_under_a_bad_mujoco_gl_is_one_line_naming_egl(fetch_run, tmp_path, gl):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    cmd = [
        sys.executable,
        "-m",
        "hindsight",
        "video",
        str(fetch_run),
        "-o",
        str(tmp_path / "v.gif"),
    ]
    proc = subprocess.run([*cmd, "--episodes", "1"], capture_output=True, text=True, timeout=180,
                          env={**env, "MUJOCO_GL": gl})  # fmt: skip
    if proc.returncode == 0:
        pytest.skip(f"MUJOCO_GL={gl} renders on this machine")
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert f"MUJOCO_GL={gl} cannot render here" in proc.stderr and "MUJOCO_GL=egl" in proc.stderr
    assert not (tmp_path / "v.gif").exists()


# --- seeds and env arguments -------------------------------------------------------------

SEED_CASES = [
    ("video", ["video", "{run}", "--seed", "-5", "-o", "{tmp}/v.gif"]),
    ("eval", ["eval", "{run}", "--seed", "-1"]),
]


@pytest.mark.parametrize("argv", [c[1] for c in SEED_CASES], ids=[c[0] for c in SEED_CASES])
def test_a_negative_seed_is_one_clear_line(capsys, run, tmp_path, argv):
    argv = [a.replace("{run}", str(run)).replace("{tmp}", str(tmp_path)) for a in argv]
    refused(capsys, argv, tmp_path, "--seed must be a whole number >= 0", "e.g. --seed 0")


ENV_KWARGS = [
    ("n-bits-float", "BitFlipping-v0", {"n_bits": 4.5}, "n_bits must be >= 1, a whole number"),
    ("n-bits-string", "BitFlipping-v0", {"n_bits": "4"}, "n_bits must be >= 1, a whole number"),
    ("n-bits-bool", "BitFlipping-v0", {"n_bits": True}, "n_bits must be >= 1, a whole number"),
    ("n-bits-0", "BitFlipping-v0", {"n_bits": 0}, "n_bits must be >= 1, a whole number"),
    ("terminate-string", "BitFlipping-v0", {"terminate_on_success": "no"}, "true or false"),
    ("mc-tolerance-string", "MountainCarGoal-v0", {"tolerance": "0.1"}, "must be a number"),
    ("mc-tolerance-negative", "MountainCarGoal-v0", {"tolerance": -1}, "must be >= 0"),
    ("mc-velocity-int", "MountainCarGoal-v0", {"goal_velocity": 1}, "true or false"),
    ("mc-goal-bool", "MountainCarGoal-v0", {"goal_position": True}, "must be a number"),
]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("env", "kwargs", "problem"), [c[1:] for c in ENV_KWARGS], ids=[c[0] for c in ENV_KWARGS]
)
def test_built_in_envs_check_their_arguments(capsys, tmp_path, env, kwargs, problem):
    out = tmp_path / "run"
    argv = ["train", "--env", env, "--env-kwargs", json.dumps(kwargs), "--algo", "dqn", *TINY]
    refused(capsys, [*argv, "--total-steps", "16", "--out", str(out)], tmp_path, problem)
    assert not out.exists()


# --- slow envs and NaN rewards -----------------------------------------------------------


def test_lines_mode_prints_a_heartbeat_while_an_epoch_runs(capsys, tmp_path, monkeypatch):
    monkeypatch.setattr(ProgressLogger, "heartbeat_s", 0.0)
    argv = train_argv(tmp_path / "run")
    argv[argv.index("none")] = "lines"
    assert run_cli(argv) == 0
    beats = [line for line in capsys.readouterr().out.splitlines() if "epoch still running" in line]
    assert beats and "steps/s" in beats[0]


def test_nan_rewards_from_the_env_step_stop_the_run(capsys, tmp_path):
    out = tmp_path / "run"
    argv = ["train", "--env", "tests.toy_envs:NanStepRewardEnv", "--env-kwargs", "{}", *TINY]
    one_line(
        capsys,
        [*argv, "--total-steps", "40", "--out", str(out)],
        3,
        "non-finite reward from the env's step",
        "finite reward",
    )
    assert not (out / "checkpoint.pt").exists()


# --- exit status 1: a crash, with its traceback in RUN/error.log -------------------------

CRASHES = ["KeyError", "ValueError", "RuntimeError", "AssertionError", "MemoryError", "GymError"]


@pytest.mark.slow
@pytest.mark.parametrize("error", CRASHES)
def test_an_env_that_raises_mid_run_exits_1_with_the_traceback_in_error_log(
    capsys, tmp_path, error
):
    out = tmp_path / "run"
    kwargs = json.dumps({"error": error, "after": 50})
    argv = ["train", "--env", "tests.toy_envs:FailingStepEnv", "--env-kwargs", kwargs, *TINY]
    line = one_line(
        capsys, [*argv, "--total-steps", "400", "--out", str(out)], 1, f"{out / 'error.log'}"
    )
    assert (
        ("out of memory" in line) if error == "MemoryError" else ("crashed while training" in line)
    )
    log = (out / "error.log").read_text()
    assert "Traceback" in log and (
        "MemoryError" in log if error == "MemoryError" else "step" in log
    )
    assert load_checkpoint(out)["counters"]["epoch"] >= 1  # the last good epoch resumes


@pytest.mark.slow
def test_a_crash_is_1_and_bad_input_is_2_as_a_shell_sees_them(tmp_path):
    kwargs = json.dumps({"error": "KeyError", "after": 50})
    crash = [sys.executable, "-m", "hindsight", "train", "--env", "tests.toy_envs:FailingStepEnv",
             "--env-kwargs", kwargs, *TINY, "--total-steps", "400",
             "--out", str(tmp_path / "a")]  # fmt: skip
    proc = subprocess.run(crash, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1, proc.stderr
    assert "KeyError" in proc.stderr and "error.log" in proc.stderr
    bad = subprocess.run(
        [*crash[:-2], "--horizon", "0", "--out", str(tmp_path / "b")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr


def test_an_out_path_too_long_is_refused_before_training(capsys, tmp_path):
    out = tmp_path / ("a" * 300) / "run"
    refused(capsys, train_argv(out), tmp_path, "File name too long", "check the path")


def test_a_crash_outside_a_run_writes_its_traceback_to_the_temp_folder(capsys, run, monkeypatch):
    def broken(*args, **kwargs):
        raise KeyError("observation")

    monkeypatch.setattr("hindsight.policy.evaluate_run", broken)
    line = one_line(capsys, ["eval", str(run)], 1, "error: crashed: KeyError", ".log)")
    log = Path(line.split("full traceback in ")[1].rstrip(")"))
    assert log.parent == Path(tempfile.gettempdir()) and "Traceback" in log.read_text()
    log.unlink()


def test_the_guides_state_the_exit_statuses():
    for doc in ("docs/getting-started.md", "docs/reliability.md"):
        text = Path(doc).read_text()
        for status in ("130", "143", "129", "error.log", "--overwrite"):
            assert status in text, (doc, status)
