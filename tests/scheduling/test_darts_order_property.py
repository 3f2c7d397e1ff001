"""Algorithm 1's λ on arbitrary queues: a permutation, group by group in κ order, FCFS inside each group."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from mrsched.scheduling import darts_order
from mrsched.scheduling.base import WaitingRobot, fcfs_key

queues = st.lists(st.tuples(st.integers(0, 4), st.integers(0, 20)), min_size=1, max_size=12, unique_by=lambda x: x).map(
    lambda rows: [WaitingRobot(robot=i, group=g, arrival_s=float(a), task=i) for i, (g, a) in enumerate(rows)]
)
kappas = st.permutations(range(5)).flatmap(lambda p: st.integers(1, 5).map(lambda k: list(p[:k])))


@given(queues, kappas)
def test_lambda_is_group_by_group_then_fcfs(waiting, kappa):
    lam = darts_order(waiting, kappa)
    assert sorted(lam, key=fcfs_key) == sorted(waiting, key=fcfs_key)
    rank = {g: i for i, g in enumerate(kappa)}
    keys = [(rank.get(w.group, len(kappa)), *fcfs_key(w)) for w in lam]
    assert keys == sorted(keys)
