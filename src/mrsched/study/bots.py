"""Scripted participants: bandit players that take part in the study through the rosbridge protocol.

Each bot joins with its participant key and walks its protocol steps as a person would: consent, the
demographics form, the practice session, each case (start, then one ``/study/press`` per trial, waiting on
the state topic for the trial to end) and the questionnaires after it. Within a session it learns from the
rewards it sees — in case 2 also from the autonomous agent's (yellow) rewards, as the paper's participants
could — and starts afresh in the next session (the stations' rewards are permuted per session).

Strategies: ``greedy`` (try every station once, then always the best mean), ``epsilon`` (ε-greedy, ε=0.2)
and ``thompson`` (the project's ``BetaThompson`` with ε = 0 on rewards rescaled to [0, 1]). Questionnaire
answers are scripted: each bot has a seeded latent level per instrument, and every item is that level plus
noise (reversed items mirrored), so scores are consistent within a bot and differ between bots.
``simulate_study`` runs a whole study: an in-process server on a free port, participants created through the
admin service, bots in parallel threads.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mrsched.bandits import BetaThompson
from mrsched.errors import InputError
from mrsched.rosbridge.client import RosbridgeClient, RosbridgeError
from mrsched.rosbridge.server import ServerThread
from mrsched.study.config import StudyConfig
from mrsched.study.server import build_study_server

STRATEGIES = ("greedy", "epsilon", "thompson")
THINK_STREAM = 7  # generator key of a bot's decision times: [seed, bot, this]


@dataclass
class Estimates:
    """Running per-station reward means from everything the bot has seen."""

    n_arms: int
    sums: np.ndarray = field(init=False)
    counts: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.sums = np.zeros(self.n_arms)
        self.counts = np.zeros(self.n_arms)

    def add(self, arm: int, reward: float) -> None:
        self.sums[arm] += reward
        self.counts[arm] += 1

    def means(self) -> np.ndarray:
        return np.where(self.counts > 0, self.sums / np.maximum(self.counts, 1), 0.0)


class Chooser:
    """A bot's station choice for one session: ``choose()`` the next station, ``see(station, reward)``."""

    def __init__(self, strategy: str, n_arms: int, rng: np.random.Generator, lo: float, hi: float) -> None:
        if strategy not in STRATEGIES:
            raise InputError(f"unknown strategy {strategy!r}; choose from {', '.join(STRATEGIES)}")
        self.strategy, self.rng, self.lo, self.hi = strategy, rng, lo, hi
        self.est = Estimates(n_arms)
        self.ts = BetaThompson(n_arms, epsilon=0.0, rng=rng) if strategy == "thompson" else None

    def choose(self) -> int:
        est, rng = self.est, self.rng
        if self.ts is not None:
            return self.ts.select()
        unseen = np.flatnonzero(est.counts == 0)
        if unseen.size:
            return int(rng.choice(unseen))
        if self.strategy == "epsilon" and rng.random() < 0.2:
            return int(rng.integers(est.n_arms))
        return int(np.argmax(est.means()))

    def see(self, station: int, reward: float) -> None:
        self.est.add(station, reward)
        if self.ts is not None:
            self.ts.update(station, min(1.0, max(0.0, (reward - self.lo) / (self.hi - self.lo))))


def scripted_answers(spec: dict[str, Any], level: float, rng: np.random.Generator) -> dict[str, int]:
    """Answers to one questionnaire: a latent ``level`` in [0, 1] of the scale plus noise, reversed items
    mirrored, snapped to the scale's steps."""
    lo, hi, step = spec["scale"]["min"], spec["scale"]["max"], spec["scale"]["step"]
    reverse = {"trust": {f"t{i}" for i in range(1, 6)}, "sus": {f"s{i}" for i in range(2, 11, 2)}}.get(
        spec["instrument"], set())
    out = {}
    for item in spec["items"]:
        x = float(np.clip(level + rng.normal(0, 0.12), 0, 1))
        if item["id"] in reverse:
            x = 1 - x
        out[item["id"]] = int(lo + step * round(x * (hi - lo) / step))
    return out


class Bot:
    """One scripted participant."""

    def __init__(self, url: str, key: str, strategy: str, rng: np.random.Generator,
                 think: tuple[float, float] = (0.0, 0.0), timeout: float = 60.0,
                 think_rng: np.random.Generator | None = None) -> None:
        if strategy not in STRATEGIES:
            raise InputError(f"unknown strategy {strategy!r}; choose from {', '.join(STRATEGIES)}")
        self.url, self.key, self.strategy, self.rng = url, key, strategy, rng
        self.think, self.timeout = think, timeout
        self.think_rng = think_rng or np.random.default_rng()  # apart from ``rng``: choices do not depend on it

    def run(self) -> dict[str, Any]:
        with RosbridgeClient(self.url) as c:
            info = c.call("/study/join", {"key": self.key})
            levels = {q: float(self.rng.uniform(0.15, 0.85)) for q in ("tlx", "trust", "sus")}
            specs: dict[str, dict[str, Any]] = {}
            for step in info["steps"]:
                if step["done"]:
                    continue
                kind = step["kind"]
                if kind == "consent":
                    c.call("/study/consent", {"key": self.key, "agree": True})
                elif kind == "demographics":
                    form = {f["field"]: str(self.rng.choice(f["options"])) for f in info["demographics_form"]}
                    c.call("/study/demographics", {"key": self.key, **form})
                elif kind == "session":
                    self._play(c, step["session"])
                else:
                    name = step["instrument"]
                    if name not in specs:
                        specs[name] = c.call("/study/questionnaire", {"key": self.key, "instrument": name})
                    c.call("/study/answer", {"key": self.key, "instrument": name, "session": step["session"],
                                             "answers": scripted_answers(specs[name], levels[name], self.rng)})
            return c.call("/study/join", {"key": self.key})

    def _play(self, c: RosbridgeClient, sid: int) -> None:
        start = c.call("/study/start", {"key": self.key, "session": sid})
        lo, hi = start["scene"]["reward_range"]
        chooser = Chooser(self.strategy, len(start["scene"]["stations"]), self.rng, lo, hi)
        cond = threading.Condition()
        latest: dict[str, Any] = {}

        def on_state(msg: dict[str, Any]) -> None:
            with cond:
                latest.clear()
                latest.update(msg)
                cond.notify_all()

        c.subscribe(start["topic"], on_state)
        try:
            for trial in range(start["trials_done"] + 1, start["trials"] + 1):
                if self.think[1] > 0:
                    threading.Event().wait(self.think_rng.uniform(*self.think))
                station = chooser.choose()
                c.call("/study/press", {"key": self.key, "session": sid, "station": station})
                with cond:
                    ok = cond.wait_for(
                        lambda t=trial: latest.get("trials_done", 0) >= t and not latest.get("busy"),
                        self.timeout)
                    state = dict(latest)
                if not ok:
                    raise RosbridgeError(f"session {sid}: trial {trial} did not end in {self.timeout} s")
                last = (state.get("last_trial") or [{}])[0]  # mrsched_msgs/StudyState: none or one trial
                chooser.see(int(last["station"]), float(last["reward"]))
                if last.get("agent_station", -1) >= 0:
                    chooser.see(int(last["agent_station"]), float(last["agent_reward"]))
        finally:
            c.unsubscribe(start["topic"])


def simulate_study(
    db: str | Path,
    participants: int = 8,
    *,
    seed: int = 0,
    pace: float = 400.0,
    config: StudyConfig | None = None,
    order: str = "full",
    strategies: Sequence[str] = STRATEGIES,
    think: tuple[float, float] = (0.0, 0.0),
    timeout: float = 120.0,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Fill ``db`` with ``participants`` bots' complete sessions; returns each bot's final join info.

    ``progress(done, total)`` is called (from the bots' threads) as each bot finishes its sessions.
    """
    if int(participants) != participants or not 1 <= participants <= 500:
        raise InputError(f"participants must be an integer in [1, 500], got {participants!r}")
    for s in strategies:
        if s not in STRATEGIES:
            raise InputError(f"unknown strategy {s!r}; choose from {', '.join(STRATEGIES)}")
    built = build_study_server(db, config or StudyConfig())
    hub, token = built.hub, built.token
    results: list[dict[str, Any] | None] = [None] * participants
    errors: list[BaseException] = []
    with ServerThread(built.app, hub) as srv:
        keys = []
        with RosbridgeClient(srv.url) as admin:
            for i in range(participants):
                p = admin.call("/study/admin/create_participant", {
                    "token": token, "label": f"bot{i + 1}-{strategies[i % len(strategies)]}",
                    "order": order, "pace": pace, "seed": seed * 100_000 + i})
                keys.append(p["key"])

        finished = [0]
        lock = threading.Lock()

        def play(i: int) -> None:
            try:
                rng = np.random.default_rng([seed, i])
                results[i] = Bot(srv.url, keys[i], strategies[i % len(strategies)], rng, think, timeout,
                                 think_rng=np.random.default_rng([seed, i, THINK_STREAM])).run()
            except BaseException as e:  # reported below
                errors.append(e)
                return
            if progress is not None:
                with lock:
                    finished[0] += 1
                    progress(finished[0], participants)

        threads = [threading.Thread(target=play, args=(i,), daemon=True) for i in range(participants)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout)
    built.store.close()
    if errors:
        raise errors[0]
    if any(r is None for r in results):
        raise RosbridgeError("some bots did not finish in time")
    return [r for r in results if r is not None]
