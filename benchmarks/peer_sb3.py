"""The Stable-Baselines3 side of benchmarks.peer_fetch: the model built from the mapped
recipe, its extra exploration, its evaluation and its timed training."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch

from hindsight.config import TrainConfig
from hindsight.config.learners import DDPGConfig, TD3Config, section_of
from hindsight.envs import make_env

FINAL_SEED = 12345
"""Reset seeds FINAL_SEED + i of the final episodes (benchmarks.common.evaluate's default)."""


def goal_inputs_extractor() -> type:
    """An SB3 features extractor that feeds observation || desired_goal, as hindsight's nets
    see them (SB3's MultiInputPolicy would add achieved_goal, which Fetch's observation holds)."""
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class GoalInputs(BaseFeaturesExtractor):
        def __init__(self, observation_space: Any) -> None:
            dim = observation_space["observation"].shape[0]
            super().__init__(observation_space, dim + observation_space["desired_goal"].shape[0])

        def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
            return torch.cat([obs["observation"], obs["desired_goal"]], dim=1)

    return GoalInputs


def with_random_actions(base: type, random_eps: float, seed: int) -> type:
    """`base` (SB3 DDPG or TD3) whose exploration also replaces each env's action by a uniform
    one with probability random_eps, after the Gaussian noise (baselines' and hindsight's)."""
    rng = np.random.default_rng(seed)

    class RandomEps(base):  # type: ignore[misc, valid-type]
        def _sample_action(
            self, learning_starts: int, action_noise: Any = None, n_envs: int = 1
        ) -> tuple[np.ndarray, np.ndarray]:
            action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
            take = rng.random(n_envs) < random_eps
            if take.any():
                uniform = rng.uniform(-1.0, 1.0, (int(take.sum()), action.shape[-1]))
                buffer_action[take] = uniform
                action[take] = self.policy.unscale_action(uniform)
            return action, buffer_action

    RandomEps.__name__ = f"{base.__name__}RandomEps"
    return RandomEps


def build_sb3(config: TrainConfig, kwargs: dict[str, Any]) -> tuple[Any, Any]:
    """(the SB3 model, its VecNormalize) on `num_envs` envs of the recipe's env id."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.noise import NormalActionNoise, VectorizedActionNoise
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    def one() -> Any:
        return make_env(config.env_id, config.env_kwargs)

    vec_cls = SubprocVecEnv if config.vector_mode == "async" else DummyVecEnv
    venv = vec_cls([one for _ in range(config.num_envs)])
    venv.seed(config.seed)
    norm = VecNormalize(venv, norm_obs=True, norm_reward=False, clip_obs=config.normalizer.clip)
    kwargs = {**kwargs, "policy_kwargs": dict(kwargs["policy_kwargs"])}
    kwargs["policy_kwargs"]["features_extractor_class"] = goal_inputs_extractor()
    cls: type = {"ddpg": sb3.DDPG, "td3": sb3.TD3, "sac": sb3.SAC}[config.algo]
    if config.algo != "sac":
        section: DDPGConfig | TD3Config = (
            section_of(config, TD3Config)
            if config.algo == "td3"
            else section_of(config, DDPGConfig)
        )
        a = int(np.prod(venv.action_space.shape or (1,)))
        noise = NormalActionNoise(np.zeros(a), section.noise_eps * np.ones(a))
        kwargs["action_noise"] = VectorizedActionNoise(noise, config.num_envs)
        cls = with_random_actions(cls, section.random_eps, config.seed)
    model = cls(
        "MultiInputPolicy", norm, replay_buffer_class=sb3.HerReplayBuffer, verbose=0, **kwargs
    )
    return model, norm


def sb3_success(model: Any, norm: Any, config: TrainConfig, episodes: int, seed: int) -> float:
    """Success at the last step of `episodes` deterministic episodes, resets seed + i."""
    env = make_env(config.env_id, config.env_kwargs)
    successes = []
    info: dict[str, Any] = {}
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            batch = norm.normalize_obs({k: v[None] for k, v in obs.items()})
            action, _ = model.predict(batch, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action[0])
            done = terminated or truncated
        successes.append(float(info["is_success"]))
    return float(np.mean(successes))


def run_sb3(
    config: TrainConfig, kwargs: dict[str, Any], points: int, every: int, final: int
) -> dict[str, Any]:
    """Train SB3 in `points` chunks of `every` env steps, evaluating after each; the clock
    runs only inside learn()."""
    import stable_baselines3 as sb3

    torch.set_num_threads(config.torch_threads)
    model, norm = build_sb3(config, kwargs)
    seconds, checkpoints = 0.0, []
    for k in range(1, points + 1):
        start = time.perf_counter()
        model.learn(total_timesteps=every, reset_num_timesteps=False)
        seconds += time.perf_counter() - start
        norm.training = False  # evaluation leaves the statistics alone
        success = sb3_success(model, norm, config, config.eval_episodes, 1000 * k)
        norm.training = True
        checkpoints.append({"env_steps": int(model.num_timesteps), "success": success})
        print(f"sb3 {model.num_timesteps} env steps: success {success:.2f}", flush=True)
    norm.training = False
    return {
        "version": sb3.__version__,
        "class": type(model).__name__,
        "env_steps": int(model.num_timesteps),
        "updates": int(model._n_updates),
        "train_seconds": round(seconds, 3),
        "env_steps_per_s": round(model.num_timesteps / seconds, 1),
        "checkpoints": checkpoints,
        "final_success": sb3_success(model, norm, config, final, FINAL_SEED),
    }
