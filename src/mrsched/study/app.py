"""The user study of docs/design.md §8 (the paper's §III-C) as an app on the rosbridge hub.

Cases: 1 — one tele-operated robot driven by five buttons; 2 — the same plus an autonomous DARTS agent
(``BetaThompson`` over the five stations, rewards rescaled to [0, 1]) whose robot and rewards the
participant sees; 3 — no robots, rewards shown instantly. Each press is one trial: the robot drives from
where it stands to the base and on to the chosen station at ``pace`` cells/s, and the reward (drawn from the
station's hidden distribution) is revealed on arrival. In case 2 the agent picks its station on the same
press and the trial ends when both robots have arrived. A trial is stored the moment it ends.

Services (all take the participant ``key``; admin ones the operator ``token``) and the per-session state
topic are listed in docs/rosbridge.md.
"""

from __future__ import annotations

import asyncio
import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mrsched.bandits.thompson import BetaThompson
from mrsched.errors import InputError
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import CallContext, Hub, JsonDict, ServiceError
from mrsched.study.config import StudyConfig
from mrsched.study.storage import StudyStore, Trial
from mrsched.world.grid import Grid

log = logging.getLogger(__name__)

STATE_TYPE = "mrsched_msgs/StudyState"
AGENT_SEED_OFFSET = 1_000_003
MAX_TICKS_PER_S = 50  # state messages per second while robots move


def shortest_path(grid: Grid, a: int, b: int) -> list[int]:
    """Cells from ``a`` to ``b`` inclusive along a shortest 4-connected path (lowest-index tie-break)."""
    table = grid.dist(b)
    path = [a]
    c = a
    while c != b:
        c = min(grid.neighbors[c], key=lambda n: (table[n], n))
        path.append(c)
    return path


def draw_reward(cfg: StudyConfig, seed: int, trial: int, station: int, who: int = 0) -> float:
    """The reward of ``station`` in ``trial``: Normal(mean, sd) clipped to the reward range, 1 decimal.

    Drawn from a generator keyed by (session seed, trial, who, station), so a resumed session repeats nothing and
    the stations' noise is independent within a trial.
    """
    rng = np.random.default_rng([seed, trial, who, station])
    s = cfg.stations[station]
    r = rng.normal(s.mean, s.sd)
    return round(float(np.clip(r, cfg.reward_min, cfg.reward_max)), 1)


@dataclass
class _Robot:
    id: str  # "user" | "agent"
    cell: int
    path: list[int] = field(default_factory=list)
    station: int | None = None


@dataclass
class _Run:
    """A session being played (in memory; the database holds what is committed)."""

    session: dict[str, Any]
    participant: int
    topic: str
    pace: float
    done: int  # trials committed
    last_end: float
    robots: list[_Robot]
    agent: BetaThompson | None = None
    busy: bool = False
    total: float = 0.0
    agent_total: float = 0.0
    shown: list[dict[str, float | None]] = field(default_factory=list)
    seq: int = 0
    task: asyncio.Task | None = None


class StudyApp:
    """Registers the study's services on a hub and runs sessions on the hub's event loop."""

    def __init__(self, hub: Hub, store: StudyStore, config: StudyConfig, guard: TokenGuard) -> None:
        self.hub = hub
        self.store = store
        self.cfg = config
        self.guard = guard
        self.grid = config.grid()
        self.base = self.grid.cell(*config.base)
        self.station_cells = [self.grid.cell(s.row, s.col) for s in config.stations]
        self.runs: dict[int, _Run] = {}

    def install(self) -> StudyApp:
        h, g = self.hub, self.guard
        h.advertise_service("/study/join", "mrsched_msgs/StudyJoin", self.join)
        h.advertise_service("/study/start", "mrsched_msgs/StudyStart", self.start)
        h.advertise_service("/study/press", "mrsched_msgs/StudyPress", self.press)
        h.advertise_service("/study/admin/create_participant", "mrsched_msgs/StudyCreate",
                            g.require(self.admin_create))
        h.advertise_service("/study/admin/list", "mrsched_msgs/StudyList", g.require(self.admin_list))
        h.advertise_service("/study/admin/export", "mrsched_msgs/StudyExport", g.require(self.admin_export))
        h.advertise_service("/study/admin/config", "mrsched_msgs/StudyConfig", g.require(self.admin_config))
        self.store.set_meta("config", self.cfg.to_dict())
        return self

    # ================================================================ participant services
    def _participant(self, args: JsonDict) -> dict[str, Any]:
        key = args.get("key")
        p = self.store.participant_by_key(key) if isinstance(key, str) and key else None
        if p is None:
            raise ServiceError("unknown participant key")
        return p

    def _public_session(self, s: dict[str, Any]) -> dict[str, Any]:
        return {k: s[k] for k in ("session", "case", "position", "status", "trials_done")} | {
            "trials": self.cfg.trials, "topic": self._topic(s)}

    def _topic(self, s: dict[str, Any]) -> str:
        return f"/study/s/{s['token']}/state"

    def join(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        """The participant's own sessions, in their case order, and which one is next."""
        p = self._participant(args)
        sessions = [self._public_session(s) for s in p["sessions"]]
        nxt = next((s["session"] for s in sessions if s["trials_done"] < self.cfg.trials), None)
        return {"participant": p["participant"], "label": p["label"], "case_order": p["case_order"],
                "sessions": sessions, "next_session": nxt}

    def _session_of(self, p: dict[str, Any], args: JsonDict) -> dict[str, Any]:
        sid = args.get("session")
        for s in p["sessions"]:
            if s["session"] == sid:
                return s
        raise ServiceError(f"session {sid!r} is not one of this participant's sessions")

    def start(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        """Open (or resume) a session: the scene, the state topic; the state is latched on it."""
        p = self._participant(args)
        s = self._session_of(p, args)
        run = self.runs.get(s["session"])
        if run is None:
            earlier = [x for x in p["sessions"] if x["position"] < s["position"]
                       and x["trials_done"] < self.cfg.trials]
            if earlier:
                raise ServiceError(f"sessions are played in the participant's case order: finish case "
                                   f"{earlier[0]['case']} first")
            run = self._open(p, s)
        self._publish(run)
        return {"session": s["session"], "case": s["case"], "trials": self.cfg.trials,
                "trials_done": run.done, "pace": run.pace, "topic": run.topic, "scene": self.cfg.scene(),
                "robots": [r.id for r in run.robots]}

    def _open(self, p: dict[str, Any], s: dict[str, Any]) -> _Run:
        sid = s["session"]
        now = time.time()
        self.store.mark_started(sid, now)
        trials = self.store.session_trials(sid)
        robots = [] if s["case"] == 3 else [_Robot("user", self.base)]
        agent = None
        if s["case"] == 2:
            robots.append(_Robot("agent", self.base))
            agent = BetaThompson(5, epsilon=self.cfg.epsilon,
                                 rng=np.random.default_rng([s["seed"], AGENT_SEED_OFFSET]))
        run = _Run(session=s, participant=p["participant"], topic=self._topic(s),
                   pace=float(s["pace"] or self.cfg.pace), done=len(trials),
                   last_end=now, robots=robots, agent=agent,  # a resumed trial's clock starts now
                   shown=[{"user": None, "agent": None} for _ in self.cfg.stations])
        for t in trials:  # resume: totals, what was shown, the agent's posterior, robots at their stations
            run.total += t.reward
            run.shown[t.station]["user"] = t.reward
            if robots:
                robots[0].cell = self.station_cells[t.station]
            if agent is not None and t.agent_station is not None and t.agent_reward is not None:
                agent.update(t.agent_station, self._unit(t.agent_reward))
                run.agent_total += t.agent_reward
                run.shown[t.agent_station]["agent"] = t.agent_reward
                robots[1].cell = self.station_cells[t.agent_station]
        self.hub.advertise(run.topic, STATE_TYPE, latch=True, hidden=True, exclusive=True)
        self.runs[sid] = run
        return run

    def _unit(self, reward: float) -> float:
        lo, hi = self.cfg.reward_min, self.cfg.reward_max
        return float(min(1.0, max(0.0, (reward - lo) / (hi - lo))))

    def press(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        """One button press = one trial. Answers at once; the state topic shows the trial unfold."""
        p = self._participant(args)
        s = self._session_of(p, args)
        run = self.runs.get(s["session"])
        if run is None:
            raise ServiceError("session not started: call /study/start first")
        st = args.get("station")
        if isinstance(st, bool) or not isinstance(st, int) or not 0 <= st < len(self.cfg.stations):
            raise ServiceError(f"station must be an integer 0..{len(self.cfg.stations) - 1}, got {st!r}")
        if run.done >= self.cfg.trials:
            raise ServiceError("session complete")
        if run.busy:
            raise ServiceError("robot is busy: wait for the current trial to end")
        trial = run.done + 1
        press_time = time.time()
        reward = draw_reward(self.cfg, s["seed"], trial, st)
        if s["case"] == 3:
            run.shown[st]["user"] = reward
            self._commit(run, Trial(s["session"], run.participant, 3, trial, st, reward, run.last_end,
                                    press_time, press_time, 0))
            return {"trial": trial, "accepted": True}
        run.busy = True
        user = run.robots[0]
        user.path = self._route(user.cell, st)
        user.station = st
        agent_choice = None
        if run.agent is not None:
            agent_choice = run.agent.select()
            a = run.robots[1]
            a.path = self._route(a.cell, agent_choice)
            a.station = agent_choice
        dist_user = len(user.path)
        dist_agent = len(run.robots[1].path) if run.agent is not None else None
        agent_reward = (draw_reward(self.cfg, s["seed"], trial, agent_choice, 1)
                        if agent_choice is not None else None)
        self._publish(run)
        run.task = asyncio.get_running_loop().create_task(
            self._drive(run, Trial(s["session"], run.participant, s["case"], trial, st, reward, run.last_end,
                                   press_time, press_time, dist_user, agent_choice, agent_reward, dist_agent)))
        return {"trial": trial, "accepted": True}

    def _route(self, cell: int, station: int) -> list[int]:
        """Cells still to visit (excluding the current one): to the base, then to the station (§III-C 3)."""
        to_base = shortest_path(self.grid, cell, self.base)
        return (to_base + shortest_path(self.grid, self.base, self.station_cells[station])[1:])[1:]

    async def _drive(self, run: _Run, trial: Trial) -> None:
        try:
            # one state message per tick: a cell per tick up to 50 cells/s, several cells per tick beyond
            tick = max(1.0 / run.pace, 1.0 / MAX_TICKS_PER_S)
            budget = 0.0
            rewards = {"user": trial.reward, "agent": trial.agent_reward}
            while any(r.path for r in run.robots):
                await asyncio.sleep(tick)
                budget += run.pace * tick
                steps = int(budget + 1e-9)
                budget -= steps
                for r in run.robots:
                    for _ in range(steps):
                        if not r.path:
                            break
                        r.cell = r.path.pop(0)
                        if not r.path and r.station is not None:
                            run.shown[r.station][r.id] = rewards[r.id]
                self._publish(run)
            end = time.time()
            t = Trial(**{**trial.__dict__, "completion_time": end})
            if run.agent is not None and t.agent_station is not None and t.agent_reward is not None:
                run.agent.update(t.agent_station, self._unit(t.agent_reward))
            run.busy = False
            self._commit(run, t)
        except asyncio.CancelledError:
            raise
        except Exception:
            log.exception("session %s: trial %s failed", run.session["session"], trial.trial)
            run.busy = False
            self._publish(run)

    def _commit(self, run: _Run, t: Trial) -> None:
        self.store.add_trial(t)
        run.done = t.trial
        run.last_end = t.completion_time
        run.total += t.reward
        if t.agent_reward is not None:
            run.agent_total += t.agent_reward
        for r in run.robots:
            r.station = None
        if run.done >= self.cfg.trials:
            self.store.mark_finished(t.session_id, t.completion_time)
        self._publish(run, last=t)

    def _publish(self, run: _Run, last: Trial | None = None) -> None:
        run.seq += 1
        w = self.grid.width
        msg: JsonDict = {
            "session": run.session["session"], "case": run.session["case"], "seq": run.seq,
            "trials": self.cfg.trials, "trials_done": run.done, "busy": run.busy,
            "done": run.done >= self.cfg.trials, "total_reward": round(run.total, 3),
            "robots": [{"id": r.id, "row": r.cell // w, "col": r.cell % w,
                        "moving": bool(r.path), "target": r.station} for r in run.robots],
            "shown": run.shown,
        }
        if run.agent is not None:
            msg["agent_total_reward"] = round(run.agent_total, 3)
        if last is not None:
            msg["last_trial"] = {"trial": last.trial, "station": last.station, "reward": last.reward,
                                 "agent_station": last.agent_station, "agent_reward": last.agent_reward}
        self.hub.publish(run.topic, msg)

    # ================================================================ admin services (token)
    def admin_create(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        try:
            seed = args.get("seed")
            if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
                raise InputError(f"seed must be an integer, got {seed!r}")
            p = self.store.create_participant(args.get("label") or None, args.get("order", "full"),
                                              args.get("pace"), seed if seed is not None else self._seed())
        except InputError as e:
            raise ServiceError(str(e)) from None
        return {"participant": p["participant"], "label": p["label"], "key": p["key"],
                "case_order": p["case_order"], "sessions": [self._public_session(s) for s in p["sessions"]]}

    def _seed(self) -> int | None:
        """The reward seed root of a new participant: derived from the config's seed, if it has one."""
        if self.cfg.seed is None:
            return None
        return self.cfg.seed * 100_000 + len(self.store.participants())

    def admin_list(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        return {"participants": [
            {"participant": p["participant"], "label": p["label"], "key": p["key"],
             "case_order": p["case_order"], "sessions": [self._public_session(s) for s in p["sessions"]]}
            for p in self.store.participants()]}

    def admin_export(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        return {"csv": self.store.export_csv()}

    def admin_config(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        return {"config": self.cfg.to_dict()}
