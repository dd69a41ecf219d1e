"""The architecture page's walk of one transition is the path the calls really take.

From `EpisodeStorage.add` to the critic loss (`td_loss`), the package files a FetchReach DDPG
transition enters, in order of first entry, must be rows 3-8 of the walk table in
docs/architecture.md (rows 1 and 2, the schedule and the rollout, are the callers); no file
may be entered from two callers, and returning to a file already left would list it twice.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from types import FrameType
from typing import Any, cast

import pytest

import hindsight
from hindsight.algos.kinds import OffPolicyLearner
from hindsight.config import TrainConfig, replace
from hindsight.training.parts import build_parts
from hindsight.training.rollout import collect_episodes

ROOT = Path(hindsight.__file__).resolve().parent
WALK = ROOT.parent / "docs" / "architecture.md"


def walk_table() -> list[str]:
    """The files of the walk table, in its order."""
    rows = re.findall(r"^\| (\d+) \| `(hindsight/[\w/]+\.py)` \|", WALK.read_text(), re.M)
    assert [int(n) for n, _ in rows] == list(range(1, len(rows) + 1)), "numbered 1..n"
    return [path for _, path in rows]


class Trace:
    """Package files entered, in order, with each entry's caller file, until `td_loss`."""

    def __init__(self) -> None:
        self.entries: list[tuple[str | None, str]] = []
        self.done = False

    @staticmethod
    def package_file(frame: FrameType | None) -> str | None:
        while frame is not None:
            name = Path(frame.f_code.co_filename).resolve()
            if name.is_relative_to(ROOT):
                return str(name.relative_to(ROOT.parent))
            frame = frame.f_back
        return None

    def __call__(self, frame: FrameType, event: str, arg: Any) -> None:
        if event != "call" or self.done:
            return
        callee = self.package_file(frame)
        if callee is None or not Path(frame.f_code.co_filename).resolve().is_relative_to(ROOT):
            return
        caller = self.package_file(frame.f_back)
        if caller != callee and (caller, callee) not in self.entries:
            self.entries.append((caller, callee))
        self.done = frame.f_code.co_name == "td_loss"


@pytest.mark.slow
def test_the_documented_walk_is_the_path_a_fetch_transition_takes(tmp_path):
    config = replace(
        TrainConfig(env_id="FetchReach-v4", algo="ddpg"),
        {"num_envs": 2, "eval_episodes": 1, "batch_size": 64, "progress": "none"},
    )
    parts = build_parts(replace(config, {"out": str(tmp_path), "learner.hidden_sizes": [32, 32]}))
    policy = parts.learner.policy()
    for _ in range(2):  # a batch to learn from; the traced episodes come on top
        parts.storage.add(
            collect_episodes(parts.envs, policy, parts.env_info, parts.exploration, parts.rng)[0]
        )
    episodes, _ = collect_episodes(parts.envs, policy, parts.env_info, parts.exploration, parts.rng)
    learner = cast(OffPolicyLearner, parts.learner)  # ddpg
    trace = Trace()
    sys.setprofile(trace)
    try:  # what Trainer.store and Trainer.train_step call, in their order
        rows = parts.storage.add(episodes)
    finally:
        sys.setprofile(None)
    # The reward check on the new episodes is a check on the data, which the walk leaves out.
    parts.sampler.added(parts.storage, rows)
    sys.setprofile(trace)
    try:
        batch = parts.sampler.sample(parts.storage, 64, parts.rng)
        learner.update(batch)
    finally:
        sys.setprofile(None)
    assert trace.done, "the trace reached the critic loss"
    files = [callee for _, callee in trace.entries]
    assert len(files) == len(set(files)), f"a file entered from two callers: {trace.entries}"
    assert files == walk_table()[2:], "walk rows 3.. are the files entered, in order"
