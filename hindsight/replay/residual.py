"""What of the env's step reward `compute_reward` leaves out: found, reported, and kept if asked.

Replay recomputes the reward of every sampled transition, relabeled or not, with
`compute_reward(ag_t+1, goal)`. An env whose `step()` adds a term that `compute_reward` does not
know (a crash penalty, a control cost) then trains on rewards without it, and a crash that ends
the episode early can look like the best return. The residual of a stored transition,
`r_env - compute_reward(ag_t+1, g_stored)`, is that term. The reward check
(`goal_functions.RewardGap`) counts the steps where it is not zero: on random steps at
start-up (`envs.probes`) and on every collected episode (`StepResidual.added`).
`StepResidual` puts it back by `reward.residual`:

- none: every reward recomputed (the paper's HER);
- real: samples that keep their real goal take the stored reward (Stable-Baselines3's
  HerReplayBuffer), relabeled ones the recomputed one;
- all: as real, and relabeled samples get the residual of their transition added to the
  reward of their new goal. Right when the residual does not depend on the goal (a crash
  penalty does not); a residual that does is reported by the check all the same;
- detect (the default): none while collected step rewards agree with compute_reward, so
  such envs train exactly as with none; all from the add in which they are first seen to
  differ. Measured on `benchmarks.crash_env` (docs/own-env.md): real and all both stopped
  the crashes that none learnt with a large penalty; with a small one, which the relabeled
  share dilutes in real, all crashed less on average.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np

from hindsight.goal_functions import DETECT_STEPS, EnvReward, RewardGap
from hindsight.replay.rewards import StepRewards
from hindsight.replay.storage import EpisodeStorage


class StepResidual:
    """The reward check on collected episodes, and `reward.residual`'s way of putting back
    what compute_reward leaves out (module docstring). A `LearnsFromAdds` of the sampler."""

    def __init__(self, mode: str, compute_reward: EnvReward, detected: bool = False) -> None:
        if mode not in ("none", "real", "all", "detect"):
            raise ValueError(f"reward.residual must be none, real, all or detect, got {mode!r}")
        self.mode = mode
        self.compute_reward = compute_reward
        self.gap = RewardGap()
        self.detected = detected
        """Detect mode: the step rewards were seen to differ (at start-up or since)."""
        self.in_force = mode in ("real", "all") or (mode == "detect" and detected)
        """Whether replay's rewards change at all (`active` is not none); read by the target
        on every sample, so a run whose rewards agree skips `apply`."""
        self.reported = False
        """Whether the check's epoch note was given (once per run)."""

    @property
    def active(self) -> str:
        """The mode in force now (detect resolves to none or all)."""
        if self.mode != "detect":
            return self.mode
        return "all" if self.detected else "none"

    def added(self, storage: EpisodeStorage, rows: np.ndarray) -> str | None:
        """Compare the real steps of the episodes just stored in `rows`. Detect mode switches
        on here; the epoch's note says so (no message of its own)."""
        length = storage.length[rows]
        real = np.arange(storage.horizon)[None, :] < length[:, None]  # [n, T]
        stored = storage.reward[rows][real]
        recomputed = self.compute_reward(
            storage.achieved_goal[rows, 1:][real], storage.desired_goal[rows][real], {}
        )
        recomputed = np.asarray(recomputed, np.float32).reshape(stored.shape)
        self.gap.add(stored, recomputed, storage.terminated[rows][real])
        if self.mode == "detect" and self.gap.differ >= DETECT_STEPS:
            self.detected = self.in_force = True
        return None

    def epoch_note(self) -> str | None:
        """The check's line for the log, once: at the end of the first epoch in which the
        step rewards differed (agreeing envs get none; their start-up line says so)."""
        if self.reported or not self.gap.differ:
            return None
        self.reported = True
        return f"reward check: {self.gap.describe('collected steps')}; {self.advice()}"

    def advice(self) -> str:
        """What replay does with the difference now, and the option that changes it."""
        active = self.active
        if active == "none":
            return (
                "replay recomputes every reward with compute_reward, so the learner never sees "
                "the difference: set reward.residual detect, real or all to keep it, or add the "
                "term to compute_reward"
            )
        if active == "real":
            return (
                "samples that keep their real goal take the env's reward (reward.residual "
                "real; all also adds the difference to relabeled samples)"
            )
        return (
            f"samples that keep their real goal take the env's reward, relabeled ones get the "
            f"difference added (reward.residual {self.mode})"
        )

    def apply(self, reward: np.ndarray, storage: EpisodeStorage, at: StepRewards) -> np.ndarray:
        """`reward` [N], computed by replay for each sample's goal, with the residual put back
        by the mode in force. Steps whose env reward was not recorded keep `reward`."""
        mode = self.active
        if mode == "none":
            return reward
        stored = storage.reward[at.episode, at.step]
        known = np.isfinite(stored)
        out = np.where(~at.relabeled & known, stored, reward).astype(np.float32)
        moved = np.flatnonzero(at.relabeled & known)
        if mode == "all" and moved.size:
            under_stored = self.compute_reward(at.next_achieved[moved], at.stored_goal[moved], {})
            difference = stored[moved] - np.asarray(under_stored, np.float32).reshape(-1)
            moved, difference = moved[difference != 0], difference[difference != 0]
            out[moved] += difference  # only where it differs: agreeing rewards keep every bit
        return out

    def state_dict(self) -> dict[str, Any]:
        return {**asdict(self.gap), "detected": self.detected, "reported": self.reported}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        state = dict(state)
        self.detected = bool(state.pop("detected", self.detected))
        self.reported = bool(state.pop("reported", False))
        self.in_force = self.in_force or (self.mode == "detect" and self.detected)
        for key, value in state.items():
            setattr(self.gap, key, type(getattr(self.gap, key))(value))
