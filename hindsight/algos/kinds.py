"""The two kinds of learner and the capabilities a config can ask of them.

An `OffPolicyLearner` learns from the replay's minibatches (`update`); an `OnPolicyLearner`
learns from the episodes its own policy just collected (`learn`). Beyond that, what each
algo's learner can be asked for is declared once, in its registry entry
(`hindsight.config.learners.LEARNERS`), and each learner class carries it as
`capabilities`: a config that asks for a capability its learner lacks is refused in one line
when it is built, or, for algo auto, when the run is built and the env has decided the
learner, before any network exists. The trainer reads declarations, never probes for
methods: a learner offers nothing it cannot do.

These protocols live with the learners that implement them (this module imports no torch),
and the trainer and the builders name one contract. The two
kinds are runtime_checkable for the tests' conformance checks; the run itself reads `kind`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar, Literal, Protocol, TypeGuard, runtime_checkable

import numpy as np

from hindsight.config.learners import CAPABILITIES, Capability
from hindsight.types import Actor, EpisodeBatch, InputStatistics, TransitionBatch

__all__ = [
    "CAPABILITIES",
    "Capability",
    "Learner",
    "OffPolicyLearner",
    "OnPolicyLearner",
    "TDErrorSource",
    "TargetNetworks",
    "reports_td_errors",
]


class Learner(Protocol):
    """What every learner offers the run: the statistics of its inputs (the normaliser), a
    policy that acts, and its state (weights, optimisers, normaliser) for checkpoints."""

    capabilities: ClassVar[frozenset[Capability]]

    @property
    def precision(self) -> str:
        """fp32 or bf16: the arithmetic its updates were granted (`resolve_precision`)."""
        ...

    @property
    def encoder(self) -> InputStatistics: ...

    def observe_inputs(
        self, observation: np.ndarray, goal: np.ndarray, total: Callable[[np.ndarray], np.ndarray]
    ) -> None:
        """Feed the normaliser with these inputs' statistics, summed over ranks by `total`."""
        ...

    def policy(self) -> Actor: ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


class TargetNetworks(Protocol):
    """Target copies that trail a learner's networks; `update` moves them toward the online
    ones."""

    def update(self) -> None: ...


@runtime_checkable
class OffPolicyLearner(Learner, Protocol):
    """A minibatch in, metrics out; it never sees HER, storage or processes (ddpg, td3, sac,
    dqn, gcsl)."""

    kind: ClassVar[Literal["off_policy"]]

    def update(self, batch: TransitionBatch) -> dict[str, float]: ...

    @property
    def targets(self) -> TargetNetworks | None:
        """The targets the trainer moves on its schedule (target_update_interval; once per
        cycle in the paper); None where the learner moves its own inside `update` (TD3,
        SAC) or has none (GCSL)."""
        ...


@runtime_checkable
class OnPolicyLearner(Learner, Protocol):
    """Whole episodes of its own policy in, metrics out, once per round (ppo)."""

    kind: ClassVar[Literal["on_policy"]]

    def learn(
        self, episodes: EpisodeBatch, reward: np.ndarray, rng: np.random.Generator
    ) -> dict[str, float]:
        """`reward` [E, T]: each step's reward for its episode's own goal."""
        ...


class TDErrorSource(Protocol):
    """The per-sample |TD error| [B] of the last weighted update (a batch with `weight`)."""

    def td_errors(self) -> np.ndarray: ...


def reports_td_errors(learner: Learner) -> TypeGuard[TDErrorSource]:
    """Whether `learner` declares `Capability.TD_ERRORS`, and so reports them."""
    return Capability.TD_ERRORS in learner.capabilities
