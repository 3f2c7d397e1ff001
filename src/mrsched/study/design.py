"""The study's design controls: case orders, per-session reward distributions, reward draws, protocol steps.

* Case order: an explicit permutation, ``latin`` (the cyclic 3 × 3 Latin square 1-2-3, 2-3-1, 3-1-2) or
  ``full`` (all six orders in turn: for three conditions the Williams design, a Latin square balanced for
  first-order carry-over).
* Each session draws a seeded permutation of the reward distributions over the five stations (stored with the
  session), so each case needs fresh learning; a case may also have distributions of its own.
* A participant meets the protocol as a list of steps (consent, demographics, practice, then per case: the
  session and its questionnaires, SUS at the end); the server refuses a step while an earlier one is open.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from mrsched.errors import InputError
from mrsched.study.config import Reward, StudyConfig

ORDERS_FULL = list(itertools.permutations((1, 2, 3)))
ORDERS_LATIN = [(1, 2, 3), (2, 3, 1), (3, 1, 2)]
PERMUTATION_STREAM = 2_000_003  # generator key of a session's station permutation: [session seed, this]


def parse_order(order: Any, index: int) -> tuple[int, ...]:
    """A case order: an explicit permutation of 1, 2, 3 (list or "2,1,3"), or ``"latin"``/``"full"``:
    counterbalanced by participant ``index`` (a 3×3 Latin square, or all six permutations in turn)."""
    if order is None or order == "":
        order = "full"
    if isinstance(order, str):
        o = order.strip().lower()
        if o in ("latin", "latin-square"):
            return ORDERS_LATIN[index % 3]
        if o in ("full", "counterbalanced", "all", "williams"):
            return ORDERS_FULL[index % 6]
        try:
            order = [int(x) for x in o.replace(" ", "").split(",")]
        except ValueError:
            raise InputError(f"case order {order!r}: use 'latin', 'full' or a permutation like 2,1,3") from None
    if not isinstance(order, list | tuple) or sorted(order) != [1, 2, 3] or any(
        isinstance(x, bool) for x in order
    ):
        raise InputError(f"case order {order!r} must be a permutation of 1, 2, 3")
    return tuple(int(x) for x in order)


def session_rewards(cfg: StudyConfig, case: int, seed: int) -> tuple[list[int], list[Reward]]:
    """The session's permutation (station i gets distribution ``perm[i]`` of the case) and its distributions."""
    base = cfg.rewards_of(case)
    if cfg.permute_stations:
        perm = [int(x) for x in np.random.default_rng([seed, PERMUTATION_STREAM]).permutation(len(base))]
    else:
        perm = list(range(len(base)))
    return perm, [base[p] for p in perm]


def draw_reward(rewards: list[Reward], lo: float, hi: float, seed: int, trial: int, station: int,
                who: int = 0) -> float:
    """The reward of ``station`` in ``trial``: Normal(mean, sd) clipped to [lo, hi], 1 decimal.

    Drawn from a generator keyed by (session seed, trial, who, station), so a resumed session repeats nothing and
    the stations' noise is independent within a trial; ``who`` is 0 for the participant, 1 for the agent.
    """
    rng = np.random.default_rng([seed, trial, who, station])
    r = rng.normal(rewards[station].mean, rewards[station].sd)
    return round(float(np.clip(r, lo, hi)), 1)


def session_label(s: dict[str, Any], cases: int = 3) -> str:
    if s["case"] == 0:
        return "Practice"
    return f"Case {s['case_index']} of {cases}"


def steps(cfg: StudyConfig, p: dict[str, Any], answered: set[tuple[str, int]]) -> list[dict[str, Any]]:
    """The participant's protocol, in order, each step marked done or not.

    ``p`` is the stored participant (with sessions in play order); ``answered`` holds (instrument, session id)
    of the questionnaires already answered.
    """
    out: list[dict[str, Any]] = [
        {"kind": "consent", "title": "Consent", "done": p["consent_time"] is not None},
        {"kind": "demographics", "title": "About you", "done": p["demographics"] is not None},
    ]
    sessions = p["sessions"]
    last_case = max((s for s in sessions if s["case"] != 0), key=lambda s: s["position"], default=None)
    for s in sessions:
        out.append({"kind": "session", "title": session_label(s), "session": s["session"], "case": s["case"],
                    "practice": s["case"] == 0, "trials": s["trials"], "instructions": cfg.instruction(s["case"]),
                    "done": s["trials_done"] >= s["trials"]})
        if s["case"] == 0:
            continue
        follow = [q for q in ("tlx", "trust") if q in cfg.questionnaires and (q == "tlx" or s["case"] == 2)]
        if s is last_case and "sus" in cfg.questionnaires:
            follow.append("sus")
        for q in follow:
            out.append({"kind": "questionnaire", "title": _TITLES[q], "instrument": q, "session": s["session"],
                        "case": s["case"], "done": (q, s["session"]) in answered})
    for i, st in enumerate(out):
        st["index"] = i
    return out


_TITLES = {"tlx": "Workload (NASA-TLX)", "trust": "Trust in the agent", "sus": "Usability (SUS)"}


def open_before(all_steps: list[dict[str, Any]], pred: Any) -> dict[str, Any] | None:
    """The first step not done before the step matching ``pred`` (None if all earlier steps are done)."""
    for st in all_steps:
        if pred(st):
            return None
        if not st["done"]:
            return st
    return None
