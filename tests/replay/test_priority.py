"""Prioritised replay: the sum tree's sampling distribution and updates, importance weights,
and the sampler's per-transition priorities."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.config import ReplayConfig
from hindsight.replay import HerSampler
from hindsight.replay.draw import draw_for
from hindsight.replay.priority import SumTree, TransitionPriorities
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import GoalReward
from hindsight.replay.target import OneStepTarget
from tests.helpers import exact_match_reward, tagged_storage

CHI2_999 = {7: 24.32, 9: 27.88}
"""Chi-square 99.9 % quantiles by degrees of freedom: a correct sampler fails 1 run in 1000."""


def chi_square(counts: np.ndarray, expected: np.ndarray) -> float:
    return float(((counts - expected) ** 2 / expected).sum())


def test_sum_tree_draws_leaves_in_proportion_to_their_values(rng):
    tree = SumTree(10)  # not a power of two: 6 padding leaves stay at 0
    values = np.arange(1.0, 11.0)
    tree.set(np.arange(10), values)
    n = 50_000
    draws = np.concatenate([tree.sample(250, rng) for _ in range(n // 250)])
    counts = np.bincount(draws, minlength=16)
    assert counts[10:].sum() == 0
    assert chi_square(counts[:10], n * values / values.sum()) < CHI2_999[9]


def test_sum_tree_updates_keep_every_sum_and_zero_leaves_are_never_drawn(rng):
    tree = SumTree(8)
    tree.set(np.arange(8), np.ones(8))
    tree.set(np.array([2, 2, 5]), np.array([9.0, 4.0, 0.0]))  # repeats: the last one wins
    assert tree.total == pytest.approx(8 - 2 + 4)
    assert tree.get(np.array([2, 5])).tolist() == [4.0, 0.0]
    for node in range(1, tree.offset):
        assert tree.tree[node] == pytest.approx(tree.tree[2 * node] + tree.tree[2 * node + 1])
    draws = np.concatenate([tree.sample(100, rng) for _ in range(400)])
    counts = np.bincount(draws, minlength=8)
    assert counts[5] == 0
    expected = 40_000 * tree.get(np.arange(8)) / tree.total
    keep = expected > 0
    assert chi_square(counts[keep], expected[keep]) < CHI2_999[7 - 1 + 1]


def test_sum_tree_finds_leaves_at_interval_edges():
    tree = SumTree(4)
    tree.set(np.arange(4), np.array([1.0, 0.0, 2.0, 1.0]))
    found = tree.find(np.array([0.0, 0.999, 1.0, 2.999, 3.0, 3.999]))
    assert found.tolist() == [0, 0, 2, 2, 3, 3]


def test_importance_weights_are_n_p_to_the_minus_beta_over_the_batch_maximum(rng):
    prio = TransitionPriorities(capacity=2, horizon=2, alpha=1.0, beta=0.5, eps=1e-6)
    prio.added(np.array([0, 1]), np.array([2, 1]))  # 3 real transitions; leaf 3 is padding
    prio.update(np.array([0, 1, 2]), np.array([1.0, 3.0, 0.0]) - 1e-6)  # p = 1, 3, ~0
    ep, step, weight = prio.sample(64, num_transitions=3, rng=rng)
    leaf = ep * 2 + step
    assert set(leaf) <= {0, 1, 2}
    p = prio.tree.get(leaf)
    raw = (3 * p / prio.tree.total) ** -0.5
    np.testing.assert_allclose(weight, raw / raw.max(), rtol=1e-5)
    assert weight.max() == pytest.approx(1.0)


def test_beta_anneals_linearly_to_its_final_value_then_stays(rng):
    prio = TransitionPriorities(2, 2, alpha=1.0, beta=0.4, eps=1e-6, beta_final=1.0,
                                anneal_updates=4)  # fmt: skip
    prio.added(np.array([0, 1]), np.array([2, 2]))
    betas = []
    for _ in range(6):
        betas.append(prio.current_beta)
        prio.update(np.array([0]), np.array([1.0]))
    np.testing.assert_allclose(betas, [0.4, 0.55, 0.7, 0.85, 1.0, 1.0])
    constant = TransitionPriorities(2, 2, alpha=1.0, beta=0.4, eps=1e-6)
    constant.update(np.array([0]), np.array([1.0]))
    assert constant.current_beta == 0.4


def sampler_for(replay: ReplayConfig, relabel_prob: float = 0.8, fresh_episodes: int = 1):
    draw, prioritised, _ = draw_for(replay, fresh_episodes=fresh_episodes)
    return HerSampler(
        goals=HindsightGoals("future", relabel_prob),
        target=OneStepTarget(GoalReward(exact_match_reward), 0.9),
        draw=draw,
        prioritised=prioritised,
    )


def prioritized_sampler(**replay):
    return sampler_for(ReplayConfig(prioritized=True, **replay))


def table(sampler: HerSampler) -> TransitionPriorities:
    """The sampler's priorities (built on its first `added`)."""
    assert sampler.prioritised is not None and sampler.prioritised.priorities is not None
    return sampler.prioritised.priorities


def test_relabeled_samples_use_and_update_the_priority_of_their_transition(rng):
    storage = tagged_storage([4, 4, 2], horizon=4)
    sampler = prioritized_sampler(priority_alpha=1.0, priority_eps=1e-6)
    sampler.added(storage, np.arange(3))
    # Only transition (episode 1, step 2) keeps a sizeable priority.
    everything = np.arange(storage.capacity * storage.horizon)
    table(sampler).update(everything, np.full(everything.shape, 1e-4))
    table(sampler).update(np.array([1 * 4 + 2]), np.array([10.0]))
    batch = sampler.sample(storage, 512, rng)
    hot = (batch.observation[:, 0] == 1) & (batch.observation[:, 1] == 2)
    assert hot.mean() > 0.95 and batch.relabeled[hot].any() and (~batch.relabeled[hot]).any()
    assert (batch.transition == batch.observation[:, 0] * 4 + batch.observation[:, 1]).all()
    # Learning from it again with a tiny error sets the transition's priority back down.
    sampler.update_priorities(batch, np.full(len(batch), 1e-4))
    assert table(sampler).tree.get(np.array([6]))[0] < 1e-3


def test_new_episodes_enter_at_the_largest_priority_and_padding_at_zero():
    storage = tagged_storage([3, 1], horizon=3)
    sampler = prioritized_sampler(priority_alpha=1.0)
    sampler.added(storage, np.arange(2))
    table(sampler).update(np.array([0]), np.array([5.0]))
    sampler.added(storage, np.array([1]))  # episode row 1 rewritten (length 1)
    leaves = table(sampler).tree.get(np.arange(6))
    assert leaves[3] == pytest.approx(table(sampler).max_priority)
    assert leaves[4:].tolist() == [0.0, 0.0]


def test_fresh_fraction_comes_from_the_newest_episodes(rng):
    storage = tagged_storage([4] * 6, horizon=4, capacity=8)
    sampler = sampler_for(ReplayConfig(fresh_frac=0.5), relabel_prob=0.0, fresh_episodes=2)
    batch = sampler.sample(storage, 1000, rng)
    episode = batch.observation[:, 0]
    assert np.isin(episode[500:], [4, 5]).all()  # rows 4 and 5 were written last
    assert np.isin(episode[:500], np.arange(6)).all() and batch.weight is None


def test_priorities_survive_a_state_round_trip_into_a_fresh_sampler(rng):
    storage = tagged_storage([4, 4, 2], horizon=4)
    sampler = prioritized_sampler(priority_alpha=1.0)
    sampler.added(storage, np.arange(3))
    table(sampler).update(np.array([1, 6, 9]), np.array([3.0, 7.0, 0.5]))
    state = sampler.state_dict()
    fresh = prioritized_sampler(priority_alpha=1.0)
    fresh.load_state_dict(state)
    first = fresh.sample(storage, 256, np.random.default_rng(0))  # rebuilt on first draw
    leaves = np.arange(storage.capacity * storage.horizon)
    np.testing.assert_array_equal(table(fresh).tree.get(leaves), table(sampler).tree.get(leaves))
    assert table(fresh).max_priority == table(sampler).max_priority
    again = sampler.sample(storage, 256, np.random.default_rng(0))
    np.testing.assert_array_equal(first.transition, again.transition)
    np.testing.assert_array_equal(first.weight, again.weight)


def test_priorities_of_another_storage_size_are_refused():
    small = TransitionPriorities(2, 2, alpha=1.0, beta=0.4, eps=1e-6)
    with pytest.raises(ValueError, match="buffer_size"):
        TransitionPriorities(3, 2, alpha=1.0, beta=0.4, eps=1e-6).load_state_dict(
            small.state_dict()
        )
