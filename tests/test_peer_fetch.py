"""benchmarks.peer_fetch maps a hindsight recipe onto SB3 and says what it could not match."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from benchmarks.peer_fetch import per_update_tau, resolve, sb3_recipe, schedule


def test_ddpg_targets_move_as_far_per_cycle_as_hindsight_s_one_move():
    tau = per_update_tau(0.05, 40)
    assert (1 - tau) ** 40 == pytest.approx(0.95)


def test_checkpoints_fall_on_cycle_ends():
    """fetch-push: 8 envs x 50 steps = 400 per cycle; 250k steps in 5 checkpoints."""
    config = resolve("fetch-push", [])
    assert schedule(config, 50, 250_000, 5) == (125, 50_000)
    assert schedule(config, 50, 1_000, 4) == (1, 400)  # never less than one cycle


def test_fetch_push_maps_its_schedule_and_names_what_sb3_lacks():
    kwargs, settings = sb3_recipe(resolve("fetch-push-3x256", []), 50)
    assert kwargs["batch_size"] == 1024
    assert kwargs["train_freq"] == (50, "step")  # vec steps: 8 envs x 50 = one cycle
    assert kwargs["gradient_steps"] == 40
    assert kwargs["learning_starts"] == 0
    assert kwargs["replay_buffer_kwargs"] == {
        "n_sampled_goal": 4,
        "goal_selection_strategy": "future",
    }
    assert kwargs["policy_kwargs"] == {"net_arch": [256, 256, 256]}
    assert kwargs["gamma"] == pytest.approx(0.98)
    assert "tau" in settings["approximated"]
    assert {"clip_target", "action_l2"} <= set(settings["unmatched"])


def test_the_fetch_push_recipe_s_n_step_draws_random_start_and_bf16_are_unmatched():
    kwargs, settings = sb3_recipe(resolve("fetch-push", []), 50)
    assert kwargs["policy_kwargs"] == {"net_arch": [128, 128, 128]}
    unmatched = {"replay.n_step", "replay.movement_share", "exploration.random_steps"}
    unmatched.add("precision")
    assert unmatched <= set(settings["unmatched"])


def test_the_candidate_s_futureactual_and_layer_norm_are_unmatched():
    _, settings = sb3_recipe(resolve("fetch-push-fa", []), 50)
    assert {"her.actual_share", "learner.layer_norm"} <= set(settings["unmatched"])


def test_td3_and_sac_keep_their_own_target_rates():
    td3, _ = sb3_recipe(resolve("fetch-push-3x256", ["algo=td3"]), 50)
    assert (td3["tau"], td3["policy_delay"], td3["target_policy_noise"]) == (0.005, 2, 0.2)
    sac, settings = sb3_recipe(resolve("fetch-reach", []), 50)
    assert (sac["tau"], sac["ent_coef"], sac["target_entropy"]) == (0.005, "auto_0.1", "auto")
    assert "action_l2" not in settings["unmatched"]  # SAC's is 0 by default


def test_strategies_sb3_lacks_are_refused():
    with pytest.raises(SystemExit, match="no strategy"):
        sb3_recipe(resolve("fetch-push", ["her.strategy=random"]), 50)


def sb3_model(sets: list[str]):
    pytest.importorskip("stable_baselines3")
    from benchmarks.peer_sb3 import build_sb3

    base = ["env_id=FetchReach-v4", "num_envs=1", "buffer_size=1000", "learner.hidden_sizes=[16]"]
    config = resolve("fetch-push", [*base, *sets])
    kwargs, _ = sb3_recipe(config, 50)
    return build_sb3(config, kwargs)


def test_sb3_nets_see_observation_and_desired_goal_as_ours_do():
    model, _ = sb3_model([])
    actor_first = model.actor.mu[0]
    critic_first = model.critic.qf0[0]
    assert actor_first.in_features == 10 + 3  # FetchReach: observation 10, goal 3
    assert critic_first.in_features == 10 + 3 + 4


@pytest.mark.parametrize(("random_eps", "same"), [(0.0, True), (1.0, False)])
def test_random_eps_replaces_actions_by_uniform_ones(random_eps, same):
    model, norm = sb3_model([f"learner.random_eps={random_eps}"])
    model._last_obs = norm.reset()
    first, _ = model._sample_action(0, None, 1)  # no Gaussian noise: only random_eps varies
    second, _ = model._sample_action(0, None, 1)
    assert np.array_equal(first, second) == same
    assert np.all(np.abs(first) <= 1.0)


def test_a_recipe_without_a_fixed_update_count_is_refused_with_the_fix():
    """SB3's gradient_steps is a count per cycle; updates_per_step has no such count."""
    config = replace(resolve("fetch-push", []), updates_per_cycle=None)
    with pytest.raises(SystemExit, match="--set updates_per_cycle=N"):
        sb3_recipe(config, 50)
