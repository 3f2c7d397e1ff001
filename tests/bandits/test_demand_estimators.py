"""The DARTS demand estimators on synthetic allocation streams with fixed seeds (paper §III-A; docs/design.md §6)."""

from __future__ import annotations

import numpy as np
import pytest

from mrsched.bandits import CooperativeThompson, FullInformation, KnownDemand
from mrsched.errors import InputError

P = np.array([0.30, 0.10, 0.05, 0.05, 0.50])  # the paper's pickup probabilities
P_SHIFTED = np.array([0.05, 0.10, 0.05, 0.50, 0.30])


def stream(est, phases, seed: int):
    """Feed ``est`` the groups of (n, p) phases, drawn from a generator separate from the estimator's."""
    env = np.random.default_rng(seed + 1000)
    est.reset(len(phases[0][1]), np.random.default_rng(seed))
    for n, p in phases:
        for g in env.choice(len(p), size=n, p=p):
            est.observe(int(g))
    return est


def test_shared_bandit_converges_to_the_true_probabilities():
    est = stream(CooperativeThompson(3), [(20000, P)], seed=0)
    assert np.abs(est.estimates() - P).max() < 0.03
    assert est.priority()[:2] == [4, 0]
    assert est.rounds == 20000 and sum(est.state()["pulls"]) == 60000


def test_shared_posterior_learns_faster_than_a_single_agent():
    # Mean absolute error of the estimates after a short stream, averaged over seeds.
    n, seeds = 100, range(30)
    shared = [np.abs(stream(CooperativeThompson(3), [(n, P)], s).estimates() - P).mean() for s in seeds]
    alone = [np.abs(stream(CooperativeThompson(1), [(n, P)], s).estimates() - P).mean() for s in seeds]
    unshared = [
        np.abs(stream(CooperativeThompson(3, shared=False), [(n, P)], s).estimates(agent=0) - P).mean()
        for s in seeds
    ]
    assert np.mean(shared) < 0.85 * np.mean(alone)
    assert np.mean(shared) < 0.85 * np.mean(unshared)


def test_rewards_are_shared_by_every_agent():
    est = CooperativeThompson(3)
    est.reset(5, np.random.default_rng(1))
    est.observe(2)
    post = est.posterior(0)
    assert post is est.posterior(2)
    assert post.pulls.sum() == 3  # one posterior got all three broadcast pulls
    assert post.alpha.sum() - 5 == sum(est.last_rewards)
    assert est.last_rewards == [float(c == 2) for c in est.last_choices]


def test_unshared_agents_learn_only_from_their_own_pulls():
    est = CooperativeThompson(3, shared=False)
    est.reset(5, np.random.default_rng(1))
    for g in (0, 4, 4):
        est.observe(g)
    assert [int(est.posterior(a).pulls.sum()) for a in range(3)] == [3, 3, 3]
    assert len(est.state()["estimates_by_agent"]) == 3


def test_same_seed_same_estimates():
    a = stream(CooperativeThompson(3, discount=0.99), [(500, P)], seed=5).estimates()
    b = stream(CooperativeThompson(3, discount=0.99), [(500, P)], seed=5).estimates()
    c = stream(CooperativeThompson(3, discount=0.99), [(500, P)], seed=6).estimates()
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_discounted_bandit_tracks_a_half_way_switch(seed):
    phases = [(3000, P), (3000, P_SHIFTED)]
    disc = stream(CooperativeThompson(3, discount=0.99), phases, seed)
    flat = stream(CooperativeThompson(3), phases, seed)
    err_disc = np.abs(disc.estimates() - P_SHIFTED).max()
    err_flat = np.abs(flat.estimates() - P_SHIFTED).max()
    assert err_disc < 0.12
    assert err_disc < err_flat - 0.05
    assert disc.priority()[0] == 3  # the new busiest group Ψ4 leads κ
    assert flat.priority()[0] == 4  # the undiscounted posterior still trusts the old leader


def test_full_information_is_the_smoothed_share():
    est = FullInformation()
    est.reset(3, np.random.default_rng(0))
    for g in (0, 0, 2):
        est.observe(g)
    assert est.estimates() == pytest.approx([3 / 5, 1 / 5, 2 / 5])
    assert est.priority() == [0, 2, 1]


def test_full_information_converges_and_its_discount_tracks_a_switch():
    assert np.abs(stream(FullInformation(), [(20000, P)], 0).estimates() - P).max() < 0.015
    phases = [(3000, P), (3000, P_SHIFTED)]
    disc = stream(FullInformation(discount=0.99), phases, 0).estimates()
    flat = stream(FullInformation(), phases, 0).estimates()
    assert np.abs(disc - P_SHIFTED).max() < 0.1 < np.abs(flat - P_SHIFTED).max()


def test_known_demand_checks_the_group_count():
    est = KnownDemand([0.2, 0.8])
    est.reset(2, np.random.default_rng(0))
    assert est.priority() == [1, 0]
    with pytest.raises(InputError):
        est.reset(3, np.random.default_rng(0))


@pytest.mark.parametrize(
    "make",
    [
        lambda: CooperativeThompson(0),
        lambda: CooperativeThompson(3, epsilon=-0.1),
        lambda: CooperativeThompson(3, discount=1.5),
        lambda: FullInformation(prior=(1.0, 0.0)),
        lambda: KnownDemand([]),
    ],
)
def test_bad_estimator_arguments(make):
    with pytest.raises(InputError):
        make()
