"""Sequences of stored steps for a recurrent encoder (encoder.kind = gru), R2D2-style.

A draw picks S windows by index arithmetic alone. Window i starts its L trained rows at step
s_i, uniform over -(L-1) .. length-1 of its episode, with episodes weighted by length + L - 1:
every real step then lies in exactly L of the equally likely windows, so each is trained on
as often as in uniform transition sampling, first and last steps included. The window's
observations reach back `burn_in` steps before s_i to warm the hidden state. Positions before
the episode start are marked not `started` (the encoder keeps a zero hidden state there,
as a rollout does before its first step); rows outside the episode are marked not `valid`.

Nothing about the goal enters a window, so relabeling (per row, by the HER sampler) never
touches it.
"""

from __future__ import annotations

import numpy as np

from hindsight.replay.relabel import sample_steps
from hindsight.replay.storage import EpisodeStorage
from hindsight.types import SequenceWindow


def sequence_starts(
    lengths: np.ndarray, count: int, length: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """(episode rows [count], first trained step [count] in -(length-1) .. lengths-1)."""
    episodes, offset = sample_steps(lengths + length - 1, count, rng)
    return episodes, offset - (length - 1)


def window_steps(start: np.ndarray, burn_in: int, length: int) -> np.ndarray:
    """[S, burn_in + length + 1] the episode step at each window position (may be < 0)."""
    return start[:, None] + np.arange(-burn_in, length + 1)


def draw_sequences(
    storage: EpisodeStorage,
    batch_size: int,
    length: int,
    burn_in: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, SequenceWindow]:
    """ceil(batch_size / length) windows: the (episode, step) of each of their S * length
    rows, steps clamped into the episode for padding rows, and the windows themselves."""
    count = -(-batch_size // length)
    ep, start = sequence_starts(storage.length[: storage.size], count, length, rng)
    ep_length = storage.length[ep][:, None]
    positions = window_steps(start, burn_in, length)  # [S, W]
    # Observations exist for steps 0 .. length of an episode; clamping repeats the nearest.
    states = np.clip(positions, 0, ep_length)
    observation = storage.rows_at(ep[:, None], states)[..., storage.columns["observation"]]
    rows = positions[:, burn_in : burn_in + length]  # [S, L] trained steps
    window = SequenceWindow(
        observation=observation.reshape(count, positions.shape[1], -1),
        started=positions >= 0,
        valid=((rows >= 0) & (rows < ep_length)).reshape(-1),
        burn_in=burn_in,
    )
    steps = np.clip(rows, 0, ep_length - 1).reshape(-1)
    return np.repeat(ep, length), steps, window
