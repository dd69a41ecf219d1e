"""What every learner here is made of: the `LearnerSetup` the run hands it, the state and
policy that `NetworkLearner` keeps for it, the targets it moves (`SoftTargets`) and the TD
errors it keeps for prioritised replay (`RecordsTDErrors`).

A learner's own module then holds only its networks, its update and what it declares
(`kind`, `capabilities`: `algos.kinds`).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, TypeVar

import numpy as np
import torch
from torch import nn

from hindsight.algos.common import (
    GradientHook,
    adam,
    autocast,
    gather_state,
    no_gradient_sync,
    scatter_state,
    soft_update,
)
from hindsight.algos.encoder import ActionScale, GoalInputNormalizer, InputEncoder
from hindsight.types import GoalEnvInfo

ConfigT = TypeVar("ConfigT")
ActorT = TypeVar("ActorT")
ModuleT = TypeVar("ModuleT", bound=nn.Module)


@dataclass(frozen=True)
class LearnerSetup:
    """What the run hands every learner besides its config section (`algos.factory`)."""

    env_info: GoalEnvInfo
    encoder: InputEncoder
    """(observation, goal) -> network input; owns the normaliser (`algos.encoder`)."""
    target_bounds: tuple[float, float] | None = None
    """Where TD targets (PPO: value targets) are clipped; None: nowhere."""
    grad_hook: GradientHook = no_gradient_sync
    reward_dim: int = 1
    """Critic outputs per action: one per reward dimension (replay.reward_mode)."""
    precision: str = "fp32"
    """fp32 or bf16 (autocast forwards); `resolve_precision` checks the hardware first."""

    @property
    def device(self) -> torch.device:
        return self.encoder.device

    @property
    def in_dim(self) -> int:
        """Width of the networks' input (o || g, encoded)."""
        return self.encoder.out_dim

    def box_action_dim(self, algo: str) -> int:
        """The action dimension of a Box action space; `algo`, a learner of tanh actions in
        [-1, 1], refuses a Discrete one."""
        if self.env_info.discrete_actions is not None:
            raise ValueError(f"{algo} needs a continuous (Box) action space; use --algo dqn")
        return self.env_info.action_dim


class NetworkLearner(Generic[ConfigT, ActorT]):
    """Keeps a learner's config section, encoder, TD-target clip, gradient hook, precision
    (`autocast`), action scale and the actor it acts with (`policy()`; the learner sets
    `_policy`). `state_dict` saves the attributes named in `STATE`, then the encoder's
    state (normaliser, a GRU's weights) under `ENCODER_KEY`."""

    STATE: ClassVar[tuple[str, ...]]
    ENCODER_KEY: ClassVar[str] = "normalizer"
    _policy: ActorT

    def __init__(self, config: ConfigT, setup: LearnerSetup) -> None:
        self.config = config
        self.encoder = setup.encoder
        self.target_bounds = setup.target_bounds
        self.grad_hook = setup.grad_hook
        self.precision = setup.precision
        self.autocast = autocast(setup.precision, setup.device)
        info = setup.env_info
        self.actions = ActionScale(info.action_low, info.action_high, setup.device)
        """Env actions -> the [-1, 1] units of tanh policies (not for action indices)."""

    @property
    def normalizer(self) -> GoalInputNormalizer:
        return self.encoder.normalizer

    def observe_inputs(
        self, observation: np.ndarray, goal: np.ndarray, total: Callable[[np.ndarray], np.ndarray]
    ) -> None:
        """Feed the normaliser with these inputs' statistics, summed over ranks by `total`."""
        self.encoder.merge(total(self.encoder.local_stats(observation, goal)))

    def policy(self) -> ActorT:
        return self._policy

    def state_dict(self) -> dict[str, Any]:
        return {**gather_state(self, self.STATE), self.ENCODER_KEY: self.encoder.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        scatter_state(self, state, self.STATE)
        self.encoder.load_state_dict(state[self.ENCODER_KEY])


class SoftTargets:
    """Target copies that trail their online modules: each `update` moves every target
    <- (1 - tau) target + tau online (DDPG's and DQN's on the trainer's schedule, TD3's after
    each delayed actor step, SAC's after every step)."""

    def __init__(self, tau: float, pairs: Sequence[tuple[nn.Module, nn.Module]] = ()) -> None:
        self.tau = tau
        self.pairs = list(pairs)
        """(target, online), each moving on its own: the order changes no number."""

    def follow(self, online: ModuleT) -> ModuleT:
        """A copy of `online` that from now on trails it."""
        target = copy.deepcopy(online)
        self.pairs.append((target, online))
        return target

    def update(self) -> None:
        for target, online in self.pairs:
            soft_update(target, online, self.tau)


def critic_training(
    critic: nn.Module, encoder: InputEncoder, lr: float
) -> tuple[list[nn.Parameter], torch.optim.Adam]:
    """What a critic's loss trains: the critic and the encoder's own weights (a GRU learns
    from the critic's loss, `algos.recurrent`), and their Adam."""
    params = [*critic.parameters(), *encoder.parameters()]
    return params, adam(params, lr=lr)


class RecordsTDErrors:
    """Keeps the |TD errors| of the last weighted update for `td_errors()` (TDErrorSource)."""

    td_error: torch.Tensor | None = None

    def keep_td_errors(self, td_error: torch.Tensor | None) -> None:
        """Keep an update's |TD errors| [B]; None (an unweighted batch) keeps the last."""
        if td_error is not None:
            self.td_error = td_error

    def td_errors(self) -> np.ndarray:
        if self.td_error is None:
            raise RuntimeError("no TD errors yet: they come with batches that carry `weight`")
        return self.td_error.float().cpu().numpy()
