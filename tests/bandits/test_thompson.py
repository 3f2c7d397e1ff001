"""BetaThompson: updates, ε mixing, determinism, discount, argument checks."""

from __future__ import annotations

import numpy as np
import pytest

from mrsched.bandits.thompson import BetaThompson
from mrsched.errors import InputError


def test_update_adds_reward_to_alpha_and_complement_to_beta():
    b = BetaThompson(3, rng=np.random.default_rng(0))
    b.update(1, 1.0)
    b.update(1, 0.0)
    b.update(2, 0.25)
    assert b.alpha.tolist() == [1.0, 2.0, 1.25]
    assert b.beta.tolist() == [1.0, 2.0, 1.75]
    assert b.means().tolist() == pytest.approx([0.5, 0.5, 1.25 / 3.0])
    assert b.pulls.tolist() == [0, 2, 1]


def test_prior_sets_initial_means():
    b = BetaThompson(2, prior=(2.0, 6.0), rng=np.random.default_rng(0))
    assert b.means().tolist() == [0.25, 0.25]


def test_greedy_select_follows_a_confident_posterior():
    b = BetaThompson(4, epsilon=0.0, rng=np.random.default_rng(1))
    for _ in range(200):
        b.update(2, 1.0)
        for a in (0, 1, 3):
            b.update(a, 0.0)
    assert {b.select() for _ in range(100)} == {2}


def test_epsilon_one_is_uniform_exploration():
    b = BetaThompson(4, epsilon=1.0, rng=np.random.default_rng(2))
    for _ in range(200):
        b.update(2, 1.0)
    counts = np.bincount([b.select() for _ in range(4000)], minlength=4)
    assert counts.min() > 850  # ≈ 1000 each despite arm 2 being clearly best


def test_same_seed_same_choices():
    def run(seed: int) -> list[int]:
        b = BetaThompson(5, rng=np.random.default_rng(seed))
        out = []
        for t in range(300):
            a = b.select()
            out.append(a)
            b.update(a, float(a == t % 5))
        return out

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_thompson_finds_best_arm():
    rng = np.random.default_rng(3)
    env = np.random.default_rng(4)
    p = np.array([0.2, 0.8, 0.4])
    b = BetaThompson(3, epsilon=0.1, rng=rng)
    picks = []
    for _ in range(2000):
        a = b.select()
        picks.append(a)
        b.update(a, float(env.random() < p[a]))
    assert np.mean(np.array(picks[-500:]) == 1) > 0.85
    assert b.means()[1] == pytest.approx(0.8, abs=0.03)


def test_discount_decays_only_the_pulled_arm_toward_the_prior():
    b = BetaThompson(2, prior=(1.0, 1.0), discount=0.5, rng=np.random.default_rng(0))
    b.update(0, 1.0)  # α0 = 1 + 0.5·0 + 1 = 2
    b.update(0, 1.0)  # α0 = 1 + 0.5·1 + 1 = 2.5
    assert b.alpha.tolist() == [2.5, 1.0]
    assert b.beta.tolist() == [1.0, 1.0]
    b.update(1, 0.0)
    assert b.alpha[0] == 2.5  # untouched by another arm's update


def test_discount_bounds_effective_memory():
    b = BetaThompson(1, discount=0.9, rng=np.random.default_rng(0))
    for _ in range(1000):
        b.update(0, 1.0)
    # α − α₀ converges to 1/(1 − γ) = 10 pulls' worth of evidence
    assert b.alpha[0] - 1.0 == pytest.approx(10.0, rel=1e-3)


def test_reset_forgets():
    b = BetaThompson(2, rng=np.random.default_rng(0))
    b.update(0, 1.0)
    b.reset()
    assert b.alpha.tolist() == [1.0, 1.0] and b.pulls.tolist() == [0, 0]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"n_arms": 0},
        {"n_arms": 2, "epsilon": 1.5},
        {"n_arms": 2, "prior": (0.0, 1.0)},
        {"n_arms": 2, "discount": 0.0},
        {"n_arms": 2, "discount": 1.2},
    ],
)
def test_bad_arguments_raise_input_error(kwargs):
    with pytest.raises(InputError):
        BetaThompson(**kwargs)


def test_bad_update_raises():
    b = BetaThompson(2, rng=np.random.default_rng(0))
    with pytest.raises(InputError):
        b.update(2, 1.0)
    with pytest.raises(InputError):
        b.update(0, 1.5)
