"""Update FLOPs per env step: a cost that needs no stopwatch, so recipes measured on different
machines (or on one loaded machine) compare.

    python -m benchmarks.flops --preset fetch-push [--algo gcsl] [--set batch_size=512 ...]
    python -m benchmarks.flops --env PointMaze_Medium-v3      # the defaults on that env

counts the matrix-multiply FLOPs of one learner update from the net shapes and batch size,
pass by pass as `hindsight/algos/{ddpg,td3,sac,dqn,gcsl}.py` run it (docs/lab-notes.md, "Update
FLOPs"), and multiplies by the updates the trainer makes per env step. Only matmuls count, as
in `torch.utils.flop_counter.FlopCounterMode`: bias adds, ReLU, tanh, LayerNorm, losses and
Adam are a few FLOPs per activation or weight against 2 per weight per row for a matmul.
Acting and evaluation forwards are not update FLOPs and are left out.
"""

from __future__ import annotations

import argparse
import functools
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

from benchmarks.common import known_train_config, train_config
from hindsight.config import TrainConfig, replace
from hindsight.config.learners import (
    DDPGConfig,
    DQNConfig,
    GCSLConfig,
    TD3Config,
    algo_section,
    section_of,
)
from hindsight.types import GoalEnvInfo

FETCH_PUSH = (25, 3, 4, 50)
"""FetchPush-v4's obs, goal and action dims and horizon: the sizes `main` counts by default."""
ALGOS = ("ddpg", "td3", "sac", "dqn", "gcsl")
"""Learners whose update is counted; the rest (ppo, coop) have other schedules."""


@dataclass(frozen=True)
class EnvSizes:
    """What the count needs of the env: the fields of a run's env.json of the same names."""

    obs_dim: int
    goal_dim: int
    action_dim: int
    horizon: int
    discrete_actions: int | None = None

    @classmethod
    def from_report(cls, report: dict[str, Any]) -> EnvSizes:
        """From a run's env.json (or a GoalEnvInfo's fields)."""
        return cls(
            int(report["obs_dim"]),
            int(report["goal_dim"]),
            int(report["action_dim"]),
            int(report["horizon"]),
            report.get("discrete_actions"),
        )


@dataclass(frozen=True)
class Net:
    """An MLP's multiply-accumulates per input row: all layers, and the first alone."""

    macs: int
    first: int

    @classmethod
    def mlp(cls, in_dim: int, hidden: Sequence[int], out_dim: int) -> Net:
        widths = [in_dim, *hidden, out_dim]
        layers = [a * b for a, b in zip(widths, widths[1:], strict=False)]
        return cls(sum(layers), layers[0])

    def forward(self) -> int:
        return self.macs

    def backward(self, weights: bool = True, input_grad: bool = False) -> int:
        """Backward MACs per row: each layer's weight gradient (when trained) and the gradient
        to its input; the first layer's only when the net's input needs one (autograd.grad
        computes nothing that does not lead to the requested parameters)."""
        return (self.macs if weights else 0) + self.macs - (0 if input_grad else self.first)


@dataclass(frozen=True)
class UpdateCost:
    gflop_per_update: float
    updates_per_env_step: float

    @property
    def gflop_per_env_step(self) -> float:
        return self.gflop_per_update * self.updates_per_env_step

    def figures(self) -> dict[str, float]:
        return {
            "gflop_per_update": round(self.gflop_per_update, 6),
            "updates_per_env_step": round(self.updates_per_env_step, 6),
            "gflop_per_env_step": round(self.gflop_per_env_step, 6),
        }


def input_dim(config: TrainConfig, env: EnvSizes) -> int:
    """Width of the encoded (observation || goal) input; a GRU encoder is not counted."""
    if config.encoder.kind != "mlp":
        raise ValueError("FLOPs of a GRU encoder's update are not counted (encoder.kind=gru)")
    return config.encoder.stack * env.obs_dim + env.goal_dim


def bootstrap_points(config: TrainConfig) -> int:
    """K: next-state rows per sample the target networks run on (lambda-returns: n_step)."""
    return config.replay.n_step if config.replay.n_step_mode == "lambda" else 1


def update_macs(config: TrainConfig, env: EnvSizes, reward_dim: int = 1) -> float:
    """Multiply-accumulates of one update per minibatch row (TD3's delayed actor step is
    averaged over `policy_delay` updates)."""
    if config.algo not in ALGOS:
        raise ValueError(f"update FLOPs are counted for {', '.join(ALGOS)}, not {config.algo}")
    if config.algo == "ddpg" and config.exploration.kind == "noisy":
        raise ValueError("FLOPs of a noisy actor's update are not counted (exploration.kind)")
    d, k, a = input_dim(config, env), bootstrap_points(config), env.action_dim
    if config.algo == "gcsl":
        return gcsl_macs(config, env, d)
    if config.algo == "dqn":
        dqn = section_of(config, DQNConfig)
        q = Net.mlp(d, dqn.hidden_sizes, (env.discrete_actions or 1) * reward_dim)
        targets = q.forward() * (2 if dqn.double else 1)
        return k * targets + q.forward() + q.backward()
    hidden = algo_section(config).hidden_sizes
    critic = Net.mlp(d + a, hidden, reward_dim)
    actor = Net.mlp(d, hidden, 2 * a if config.algo == "sac" else a)
    # The actor's loss runs through the critic(s): their input gradient (to reach the action),
    # no weight gradient; then the actor's own backward.
    actor_step = actor.forward() + actor.backward()
    through_critic = critic.forward() + critic.backward(weights=False, input_grad=True)
    critic_step = critic.forward() + critic.backward()
    if config.algo == "ddpg":
        # An ensemble of N critics: the target runs the M drawn members only, the critic step
        # trains all N, and the actor's loss runs through all N (their mean).
        ddpg = section_of(config, DDPGConfig)
        n, m = ddpg.critics, 1 if ddpg.critics == 1 else ddpg.critic_subset
        critics = n * (critic_step + through_critic)
        return k * (actor.forward() + m * critic.forward()) + critics + actor_step
    if config.algo == "td3":
        actor_share = (actor_step + through_critic) / section_of(config, TD3Config).policy_delay
        return k * (actor.forward() + 2 * critic.forward()) + 2 * critic_step + actor_share
    # sac: the next action is sampled from the online actor; min over both critics.
    return (
        k * (actor.forward() + 2 * critic.forward())
        + 2 * critic_step
        + actor_step
        + (2 * through_critic)
    )


def gcsl_macs(config: TrainConfig, env: EnvSizes, in_dim: int) -> float:
    """GCSL fits its one net to the relabeled rows only (`gcsl.relabeled_targets`): a forward
    and a weight backward on the expected share of them, the relabel probability the sampler
    itself uses (`HindsightGoals.from_config`). No target, no input gradient."""
    from hindsight.replay.relabel import HindsightGoals

    share = HindsightGoals.from_config(config.her).relabel_prob
    hidden = section_of(config, GCSLConfig).hidden_sizes
    net = Net.mlp(in_dim, hidden, env.discrete_actions or env.action_dim)
    return share * (net.forward() + net.backward())


def updates_per_env_step(config: TrainConfig, horizon: int) -> float:
    """Updates per env step when every episode lasts the horizon: each of `workers` ranks
    makes updates_per_cycle updates (of batch_size rows) per cycle while the ranks together
    collect workers * num_envs * episodes_per_cycle * horizon env steps, so the workers cancel.
    Runs whose episodes end early make more. Without updates_per_cycle the schedule is the
    replay ratio itself, updates_per_step per env step collected, whatever the episodes."""
    if config.updates_per_cycle is None:
        return config.updates_per_step
    per_cycle = config.workers * config.updates_per_cycle
    steps = config.workers * config.num_envs * config.episodes_per_cycle * horizon
    return per_cycle / steps


def update_cost(config: TrainConfig, env: EnvSizes, reward_dim: int = 1) -> UpdateCost:
    """GFLOP per update (2 FLOPs per multiply-accumulate, batch_size rows) and updates per env
    step of a resolved config; `env.horizon` is the resolved horizon (env.json's)."""
    flops = 2 * config.batch_size * update_macs(config, env, reward_dim)
    return UpdateCost(flops / 1e9, updates_per_env_step(config, env.horizon))


def run_cost(config: dict[str, Any], env_report: dict[str, Any]) -> UpdateCost | None:
    """The cost of a finished run from its config.json and env.json; None when its learner
    or encoder is not counted."""
    from hindsight.replay.vector_reward import build_vector_reward

    env = EnvSizes.from_report(env_report)
    try:  # ConfigError, a config.json this version cannot read, is a ValueError too
        train = TrainConfig.from_dict(config)
        reward_dim = build_vector_reward(train.replay, env.goal_dim)[1]
        return update_cost(train, env, reward_dim)
    except ValueError:
        return None


@functools.cache
def _env_info(env_id: str, kwargs: str, horizon: int | None) -> GoalEnvInfo:
    """What start-up finds of one env at one horizon (opened once per process)."""
    from hindsight.envs.setup import open_goal_env

    fields = {"env_id": env_id, "env_kwargs": json.loads(kwargs), "horizon": horizon}
    info, env = open_goal_env(replace(TrainConfig(), fields))
    env.close()
    return info


@functools.cache
def args_cost(train_args: tuple[str, ...]) -> UpdateCost | None:
    """The update cost of the run `hindsight train` makes with these arguments (a finished
    run's marker keeps them), its env opened to read its sizes; None when the arguments, the
    env or the learner is beyond this version."""
    import gymnasium

    from hindsight.replay.vector_reward import build_vector_reward
    from hindsight.training.defaults import resolve_defaults

    # a marker without arguments: its run is unknown, not the default config's
    config = known_train_config(train_args) if train_args else None
    if config is None:
        return None
    try:
        kwargs = json.dumps(config.env_kwargs, sort_keys=True)
        info = _env_info(config.env_id, kwargs, config.horizon)
        config = resolve_defaults(config, info)[0]  # algo auto: the learner train picks
        env = EnvSizes.from_report(asdict(info))
        return update_cost(config, env, build_vector_reward(config.replay, info.goal_dim)[1])
    # an env that is not registered or will not open, a learner with no formula
    except (ValueError, ImportError, gymnasium.error.Error):
        return None


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="Every other argument is read as `hindsight train` reads it (--preset, --env, "
        "--algo, --set KEY=VALUE, ...). With neither --preset nor --env, the fetch-push preset "
        "and FetchPush's sizes; with --env, the sizes the env reports at start-up, unless "
        "the size flags give them.",
    )
    parser.add_argument("--obs-dim", type=int, help="FetchPush: 25")
    parser.add_argument("--goal-dim", type=int, help="FetchPush: 3")
    parser.add_argument("--action-dim", type=int, help="FetchPush: 4")
    parser.add_argument("--horizon", type=int, help="FetchPush: 50")
    args, train_args = parser.parse_known_args(argv)
    if args.horizon is not None:  # train's own flag too: the env is opened at it
        train_args = [*train_args, "--horizon", str(args.horizon)]
    if "--preset" not in train_args and "--env" not in train_args:
        train_args = ["--preset", "fetch-push", *train_args]
    config = train_config(train_args)
    flags = (args.obs_dim, args.goal_dim, args.action_dim)
    if "--env" in train_args and None in flags:
        cost = args_cost(tuple(train_args))
        if cost is None:
            raise SystemExit(
                f"could not open {config.env_id} or count its learner: give its sizes with "
                "--obs-dim, --goal-dim, --action-dim and --horizon"
            )
    elif config.algo == "auto":
        raise SystemExit("algo auto is chosen by the env at start-up: give --algo, or --env alone")
    else:
        obs, goal, action = (FETCH_PUSH[i] if v is None else v for i, v in enumerate(flags))
        horizon = config.horizon or FETCH_PUSH[3]
        cost = update_cost(config, EnvSizes(obs, goal, action, horizon))
    print(json.dumps(cost.figures()))


if __name__ == "__main__":
    main()
