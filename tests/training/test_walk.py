"""The architecture page's walk of one transition is the path the calls really take.

A trainer's cycle on FetchReach DDPG is traced from the rollout's `envs.step` call to the
critic loss (`td_loss`). Every package file in which code runs on the way is listed, in the
order it is first entered, except what the rollout does between two steps (choosing the
next action belongs to the next transition). The walk table in docs/architecture.md must
list exactly those files, in that order, each row's functions must be among those the path
runs in its file, and the page and the README must give the table's count.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from types import FrameType
from typing import Any

import pytest

import hindsight
from hindsight.config import TrainConfig, replace
from hindsight.training.parts import build_parts
from hindsight.training.train import Trainer

ROOT = Path(hindsight.__file__).resolve().parent
WALK = ROOT.parent / "docs" / "architecture.md"
README = ROOT.parent / "README.md"
ROW = re.compile(r"^\| (\d+) \| `(hindsight/[\w/]+\.py)` \| ([^|]+) \|", re.M)


def walk_table() -> list[tuple[str, list[str]]]:
    """(file, the functions named for it) for each row of the walk table, in its order."""
    rows = ROW.findall(WALK.read_text())
    assert [int(n) for n, _, _ in rows] == list(range(1, len(rows) + 1)), "numbered 1..n"
    return [(path, re.findall(r"`([\w.]+)`", names)) for _, path, names in rows]


def package_file(frame: FrameType | None) -> str | None:
    """The package file of `frame` or of the nearest caller in the package."""
    while frame is not None:
        name = Path(frame.f_code.co_filename).resolve()
        if name.is_relative_to(ROOT):
            return str(name.relative_to(ROOT.parent))
        frame = frame.f_back
    return None


class Walk:
    """Package files entered (called into, or returned to from the rollout), each with the
    functions run there, from the first `envs.step` of the rollout until `td_loss`."""

    def __init__(self) -> None:
        self.files: dict[str, list[str]] = {}
        self.rollout: FrameType | None = None
        self.step: FrameType | None = None
        """The rollout's `envs.step` call while it runs."""
        self.started = self.done = False

    def enter(self, frame: FrameType | None) -> None:
        file = package_file(frame)
        if frame is not None and file is not None:
            names = self.files.setdefault(file, [])
            if frame.f_code.co_qualname not in names:
                names.append(frame.f_code.co_qualname)

    def __call__(self, frame: FrameType, event: str, arg: Any) -> None:
        if self.done:
            return
        if event == "return" and frame is self.step:
            self.step = None
        elif event == "return" and frame is self.rollout:
            self.rollout = None
            if self.started:
                self.enter(frame.f_back)  # the schedule that called the rollout
        elif event == "call":
            code = frame.f_code
            if code.co_name == "collect_episodes":
                self.rollout = frame
            elif code.co_name == "step" and frame.f_back is self.rollout:
                self.step, self.started = frame, True
                self.enter(self.rollout)
            in_walk = self.step is not None or (self.started and self.rollout is None)
            if in_walk and Path(code.co_filename).resolve().is_relative_to(ROOT):
                self.enter(frame)
            self.done = code.co_name == "td_loss"


@pytest.fixture(scope="module")
def walk(tmp_path_factory: pytest.TempPathFactory) -> Walk:
    config = replace(
        TrainConfig(env_id="FetchReach-v4", algo="ddpg"),
        {"num_envs": 2, "eval_episodes": 1, "batch_size": 64, "progress": "none"},
    )
    out = str(tmp_path_factory.mktemp("walk"))
    config = replace(config, {"out": out, "learner.hidden_sizes": [32, 32]})
    trainer = Trainer(config, build_parts(config))
    for _ in range(2):  # a batch to learn from; the traced cycle's episodes come on top
        trainer.collect()
    traced = Walk()
    sys.setprofile(traced)
    try:
        trainer.cycle()
    finally:
        sys.setprofile(None)
    assert traced.done, "the trace reached the critic loss"
    return traced


@pytest.mark.slow
def test_the_walk_table_lists_the_files_a_fetch_transition_enters_in_order(walk):
    assert [path for path, _ in walk_table()] == list(walk.files)


@pytest.mark.slow
def test_each_row_names_functions_the_path_runs_in_its_file(walk):
    for path, names in walk_table():
        assert names, f"row {path} names its functions"
        assert set(names) <= set(walk.files[path]), (path, walk.files[path])


def test_the_page_and_the_readme_give_the_tables_count():
    count = len(walk_table())
    assert f"It is {count} files." in WALK.read_text()
    assert f"enters {count} package files" in README.read_text()
