"""PPO+DDPG cooperation (seed 004's "cross algo cooperation", `--algo coop`).

PPO explores: its sampled episodes are its own on-policy rollout and also go into DDPG+HER's
replay (DDPG does not care which policy acted; PPO would, so experience flows PPO -> DDPG
only). The two also exchange actors, which works because PPO's policy mean has a DDPG actor's
shape and both read one input normaliser:

- v1 (seed: coop_v1): before every `ppo_from_ddpg_every`-th round PPO's mean takes a copy of
  DDPG's actor, so PPO explores around what DDPG learnt; after every `ddpg_from_ppo_every`-th
  round DDPG's online actor takes a copy of PPO's mean, so DDPG inherits PPO's steadier
  steps. Target actors are left to their soft updates.
- v2 (seed: coop_v2): after every `swap_every`-th round the actors trade places: DDPG's online
  and target actor become PPO's mean, PPO's mean becomes DDPG's online actor, and each
  optimiser's Adam moments move with their weights.

PPO's log std, value function and DDPG's critic never move. Copies between rounds keep PPO
on-policy: its rollout is collected, and its old log-probabilities computed, with the
weights of that round. To the trainer this is a pair of learners, one of each kind
(`algos.kinds`): the off-policy schedule's replay updates train `ddpg`, the on-policy rounds
train `ppo`, and the pair is what is evaluated (DDPG's policy) and saved (both).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar, Literal

import numpy as np
import torch
from torch import nn

from hindsight.algos.actors import TanhActor
from hindsight.algos.ddpg import DDPG
from hindsight.algos.encoder import InputEncoder
from hindsight.algos.kinds import CAPABILITIES, Capability
from hindsight.algos.ppo import PPO
from hindsight.config import CoopConfig


def copy_weights(target: nn.Module, source: nn.Module) -> None:
    with torch.no_grad():
        for t, s in zip(target.parameters(), source.parameters(), strict=True):
            t.copy_(s)


def swap_weights(
    a: nn.Module, a_optim: torch.optim.Optimizer, b: nn.Module, b_optim: torch.optim.Optimizer
) -> None:
    """Exchange two same-shaped modules' weights, and their Adam moments with them."""
    with torch.no_grad():
        for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
            held = pa.detach().clone()
            pa.copy_(pb)
            pb.copy_(held)
            a_state, b_state = a_optim.state.pop(pa, None), b_optim.state.pop(pb, None)
            if b_state is not None:
                a_optim.state[pa] = b_state
            if a_state is not None:
                b_optim.state[pb] = a_state


class Coop:
    kind: ClassVar[Literal["coop"]] = "coop"
    capabilities: ClassVar[frozenset[Capability]] = CAPABILITIES["coop"]
    """None: PPO, which collects, reads plain observations and explores by sampling its own
    policy; prioritised replay for DDPG's half is not offered (it was never tried)."""

    def __init__(self, config: CoopConfig, ddpg: DDPG, ppo: PPO) -> None:
        if ddpg.encoder is not ppo.encoder:
            raise ValueError("coop: DDPG and PPO must share one input encoder (normaliser)")
        shapes = [p.shape for p in ddpg.actor.parameters()]
        if shapes != [p.shape for p in ppo.net.mean.parameters()]:
            raise ValueError(
                "coop copies actors between DDPG and PPO, so their shapes must match: set "
                "learner.ppo.hidden_sizes equal to learner.ddpg.hidden_sizes and drop "
                "learner.ddpg.layer_norm"
            )
        self.config = config
        self.ddpg = ddpg
        self.ppo = ppo
        self.rounds = 0
        """PPO rounds completed: the clock of the sync schedule (saved in checkpoints)."""
        self.syncs = {"ppo_from_ddpg": 0, "ddpg_from_ppo": 0, "swaps": 0}

    @property
    def encoder(self) -> InputEncoder:
        return self.ddpg.encoder

    @property
    def precision(self) -> str:
        """DDPG's: PPO's updates run in fp32."""
        return self.ddpg.precision

    def observe_inputs(
        self, observation: np.ndarray, goal: np.ndarray, total: Callable[[np.ndarray], np.ndarray]
    ) -> None:
        """The one normaliser DDPG and PPO share."""
        self.ddpg.observe_inputs(observation, goal, total)

    def policy(self) -> TanhActor:
        """DDPG's: the policy that is evaluated and that `hindsight.policy` loads."""
        return self.ddpg.policy()

    def before_round(self) -> None:
        """v1: PPO's mean <- DDPG's actor on every `ppo_from_ddpg_every`-th round."""
        every = self.config.ppo_from_ddpg_every
        if self.config.mode == "v1" and every and self.rounds % every == 0:
            copy_weights(self.ppo.net.mean, self.ddpg.actor)
            self.syncs["ppo_from_ddpg"] += 1

    def after_round(self) -> None:
        """Count the round; v1: DDPG's actor <- PPO's mean, v2: swap, when their turn."""
        self.rounds += 1
        cfg = self.config
        if (
            cfg.mode == "v1"
            and cfg.ddpg_from_ppo_every
            and self.rounds % cfg.ddpg_from_ppo_every == 0
        ):
            copy_weights(self.ddpg.actor, self.ppo.net.mean)
            self.syncs["ddpg_from_ppo"] += 1
        elif cfg.mode == "v2" and self.rounds % cfg.swap_every == 0:
            swap_weights(self.ddpg.actor, self.ddpg.actor_optim, self.ppo.net.mean, self.ppo.optim)
            copy_weights(self.ddpg.actor_target, self.ddpg.actor)
            self.syncs["swaps"] += 1

    def metrics(self) -> dict[str, float]:
        return {"coop_rounds": self.rounds, **{f"coop_{k}": v for k, v in self.syncs.items()}}

    def state_dict(self) -> dict[str, Any]:
        return {
            "ddpg": self.ddpg.state_dict(),
            "ppo": self.ppo.state_dict(),
            "rounds": self.rounds,
            "syncs": dict(self.syncs),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.ddpg.load_state_dict(state["ddpg"])
        self.ppo.load_state_dict(state["ppo"])
        self.rounds = int(state["rounds"])
        self.syncs = {k: int(v) for k, v in state["syncs"].items()}
