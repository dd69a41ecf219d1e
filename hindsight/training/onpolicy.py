"""The on-policy schedule of `--algo ppo` and `--algo coop` (PPO+DDPG cooperation).

Epochs, evaluation, logging and checkpoints are the off-policy `Trainer`'s; only a cycle
differs. One cycle is one PPO round:

    ppo:   collect -> PPO.learn -> normaliser update
    coop:  before_round sync -> collect -> PPO.learn -> store into DDPG+HER's replay (and
           the normaliser) -> [DDPG collects, every ddpg_act_every-th round] ->
           updates_per_cycle DDPG updates, target update -> after_round sync

"collect" is episodes_per_cycle batches of num_envs episodes with PPO's sampled actions;
together they are the round's rollout. PPO learns before anything else moves (normaliser,
actors), so its old log-probabilities are those of the policy that acted: exactly on-policy.
PPO's reward is the env's compute_reward for each episode's own goal: there is no HER for
PPO, whose data must come from the policy being improved.
"""

from __future__ import annotations

import time

import numpy as np

from hindsight.algos.coop import Coop
from hindsight.algos.exploration import GaussianExploration
from hindsight.algos.factory import rollout_learner
from hindsight.config import TrainConfig
from hindsight.config.learners import CoopConfig, DDPGConfig, ppo_section, section_of
from hindsight.runio import guards
from hindsight.runio.checkpoint import Counters
from hindsight.runio.logger import ProgressLogger
from hindsight.training.parts import Parts
from hindsight.training.rollout import collect_episodes, evaluate
from hindsight.training.train import Trainer
from hindsight.types import Actor, EpisodeBatch, Exploration, RolloutStats


def concat_episodes(parts: list[EpisodeBatch]) -> EpisodeBatch:
    """Batches of the same horizon, stacked along the episode axis."""
    if len(parts) == 1:
        return parts[0]
    fields = ("observation", "achieved_goal", "desired_goal", "action", "success")
    arrays = {k: np.concatenate([getattr(p, k) for p in parts]) for k in fields}
    rewards = [p.reward for p in parts if p.reward is not None]
    return EpisodeBatch(
        **arrays,
        terminated=np.concatenate([p.terminated for p in parts]),
        length=np.concatenate([p.length for p in parts]),
        reward=np.concatenate(rewards) if len(rewards) == len(parts) else None,
    )


class OnPolicyTrainer(Trainer):
    def __init__(self, config: TrainConfig, parts: Parts, counters: Counters | None = None):
        super().__init__(config, parts, counters)
        learner = parts.learner
        self.coop = learner if learner.kind == "coop" else None
        self.ppo = rollout_learner(learner)
        section = self.config.learner
        ddpg = section.ddpg if isinstance(section, CoopConfig) else DDPGConfig()
        self.ddpg_exploration = GaussianExploration(ddpg.noise_eps, ddpg.random_eps)
        """How coop's DDPG explores in the rounds it collects (learner.ddpg_act_every)."""

    def rollout(self, actor: Actor, exploration: Exploration) -> tuple[EpisodeBatch, RolloutStats]:
        p, c = self.parts, self.counters
        seed = None if c.seeded else self._seed("envs")
        c.seeded = True
        episodes, stats = collect_episodes(p.envs, actor, p.env_info, exploration, p.rng, seed)
        guards.check_episodes(episodes, c.env_steps)
        return episodes, stats

    def rewards(self, episodes: EpisodeBatch) -> np.ndarray:
        """[E, T] rewards of each step for the episode's own goal, from the next state's
        achieved goal (padding rows past an episode's end are computed and never read)."""
        E, T, G = episodes.desired_goal.shape
        next_achieved = episodes.achieved_goal[:, 1:].reshape(E * T, G)
        reward = self.parts.goal_env.compute_reward(
            next_achieved, episodes.desired_goal.reshape(E * T, G), {}
        )
        return np.asarray(reward, np.float32).reshape(E, T)

    def observe(self, episodes: EpisodeBatch) -> None:
        """PPO alone: count the steps; normaliser statistics from the real steps' inputs."""
        p, c = self.parts, self.counters
        c.env_steps += episodes.num_steps * p.reducer.world_size
        T = episodes.action.shape[1]
        valid = np.arange(T)[None, :] < episodes.length[:, None]
        inputs = episodes.observation[:, :-1][valid], episodes.desired_goal[valid]
        p.learner.observe_inputs(*inputs, p.reducer.sum_stats)

    def cycle(self) -> tuple[list[float], dict[str, float]]:
        cfg, c = self.config, self.counters
        coop = self.coop
        t0 = time.perf_counter()
        if coop is not None:
            coop.before_round()
        batches = [
            self.rollout(self.ppo.policy(), self.parts.exploration)
            for _ in range(cfg.episodes_per_cycle)
        ]
        rollout = concat_episodes([episodes for episodes, _ in batches])
        t1 = time.perf_counter()
        self.timings["collect"] += t1 - t0
        metrics = self.ppo.learn(rollout, self.rewards(rollout), self.parts.rng)
        ppo = ppo_section(cfg)
        c.updates += ppo.epochs * -(-rollout.num_steps // ppo.minibatch_size)
        self.timings["update"] += time.perf_counter() - t1
        if coop is None:
            self.observe(rollout)
        else:  # DDPG's sampling and updates time themselves (train_step)
            metrics = {**metrics, **self.coop_updates(coop, [e for e, _ in batches])}
        return [stats.success_rate for _, stats in batches], metrics

    def coop_updates(self, coop: Coop, batches: list[EpisodeBatch]) -> dict[str, float]:
        """PPO's episodes (and DDPG's own, in its rounds) -> replay; DDPG updates; sync."""
        every = section_of(self.config, CoopConfig).ddpg_act_every
        if every and coop.rounds % every == every - 1:
            batches.append(self.rollout(coop.ddpg.policy(), self.ddpg_exploration)[0])
        start, self.cycle_steps = self.counters.env_steps, 0
        for episodes in batches:
            self.store(episodes)
        metrics = self.update_round(self.steps_over_ranks(start))
        coop.after_round()
        return {**metrics, **coop.metrics()}

    def run_epoch(self, logger: ProgressLogger) -> dict[str, float]:
        """The Trainer's epoch; coop also evaluates PPO's own deterministic policy."""
        row = super().run_epoch(logger)
        if self.coop is not None:
            p = self.parts
            n = self.config.eval_episodes
            stats = evaluate(p.eval_envs, self.ppo.policy(), p.env_info, n, p.rng)
            row["eval_success_rate_ppo"] = p.reducer.mean(stats.success_rate)
        return row
