"""The user study of docs/design.md §8 (the paper's §III-C) as an app on the rosbridge hub.

Cases: 1 — one tele-operated robot driven by five buttons; 2 — the same plus an autonomous DARTS agent
(``mrsched.bandits.BetaThompson`` over the five stations, rewards rescaled to [0, 1]) whose robot and rewards
the participant sees; 3 — no robots, rewards shown instantly. A practice session (case 0, case 1's mechanics)
comes first. Each press is one trial: the robot drives from where it stands to the base and on to the chosen
station at ``pace`` cells/s along ``Grid.path``, and the reward (drawn from the session's distribution of that
station) is revealed on arrival. In case 2 the agent picks its station on the same press; the trial ends when
both robots have arrived, and the participant's own arrival and the agent's are stored apart. A trial is
stored the moment it ends.

Around the sessions the participant gives consent, fills in a demographics form and answers the
questionnaires (docs/study.md lists every service, topic and field). Cells on the wire are ``[x, y]``.
"""

from __future__ import annotations

import asyncio
import logging
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mrsched.bandits import BetaThompson
from mrsched.errors import InputError
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import CallContext, Hub, JsonDict, ServiceError
from mrsched.study import questionnaires as qn
from mrsched.study.config import Reward, StudyConfig
from mrsched.study.design import draw_reward, open_before, session_label, steps
from mrsched.study.storage import StudyStore, Trial

log = logging.getLogger(__name__)

STATE_TYPE = "mrsched_msgs/msg/StudyState"  # definition in mrsched/msgs/mrsched_msgs/msg
AGENT_SEED_OFFSET = 1_000_003
MAX_TICKS_PER_S = 50  # state messages per second while robots move


@dataclass
class _Robot:
    id: str  # "user" | "agent"
    cell: int
    path: list[int] = field(default_factory=list)
    station: int | None = None
    arrived: float | None = None  # wall time of arrival in the current trial


@dataclass
class _Run:
    """A session being played (in memory; the database holds what is committed)."""

    session: dict[str, Any]
    participant: int
    topic: str
    pace: float
    rewards: list[Reward]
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

    @property
    def trials(self) -> int:
        return int(self.session["trials"])


class StudyApp:
    """Registers the study's services on a hub and runs sessions on the hub's event loop."""

    def __init__(self, hub: Hub, store: StudyStore, config: StudyConfig, guard: TokenGuard) -> None:
        self.hub = hub
        self.store = store
        self.cfg = config
        self.guard = guard
        self.grid = config.grid()
        self.base = config.base_cell()
        self.station_cells = config.station_cells()
        self.runs: dict[int, _Run] = {}

    def install(self) -> StudyApp:
        h, g = self.hub, self.guard
        h.advertise_service("/study/join", "mrsched_msgs/StudyJoin", self.join)
        h.advertise_service("/study/consent", "mrsched_msgs/StudyConsent", self.consent)
        h.advertise_service("/study/demographics", "mrsched_msgs/StudyDemographics", self.demographics)
        h.advertise_service("/study/questionnaire", "mrsched_msgs/StudyQuestionnaire", self.questionnaire)
        h.advertise_service("/study/answer", "mrsched_msgs/StudyAnswer", self.answer)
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
        keys = ("session", "case", "practice", "position", "case_index", "status", "trials_done", "trials")
        return {k: s[k] for k in keys} | {"label": session_label(s), "topic": self._topic(s)}

    def _topic(self, s: dict[str, Any]) -> str:
        return f"/study/s/{s['token']}/state"

    def _steps(self, p: dict[str, Any]) -> list[dict[str, Any]]:
        return steps(self.cfg, p, self.store.answered(p["participant"]))

    def join(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        """The participant's protocol: consent text, the form, their sessions in order, every step and the next."""
        p = self._participant(args)
        sessions = [self._public_session(s) for s in p["sessions"]]
        nxt = next((s["session"] for s in sessions if s["trials_done"] < s["trials"]), None)
        st = self._steps(p)
        nxt_step = next((x["index"] for x in st if not x["done"]), None)
        return {"participant": p["participant"], "label": p["label"], "case_order": p["case_order"],
                "consent_text": self.cfg.consent_text, "consented": p["consent_time"] is not None,
                "demographics_form": qn.demographics_form(), "demographics_done": p["demographics"] is not None,
                "sessions": sessions, "next_session": nxt, "cases": len(self.cfg.cases),
                "steps": st, "next_step": nxt_step}

    def consent(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        """``agree: true`` records the consent time; anything else is refused (nothing is stored)."""
        p = self._participant(args)
        if args.get("agree") is not True:
            raise ServiceError("consent needs agree: true; without consent the study cannot start")
        self.store.set_consent(p["participant"], time.time())
        return {"consented": True}

    def demographics(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        p = self._participant(args)
        if p["consent_time"] is None:
            raise ServiceError("give consent first (/study/consent)")
        if p["demographics"] is not None:
            raise ServiceError("the demographics form is already filled in")
        try:
            answers = qn.check_demographics(args)
        except InputError as e:
            raise ServiceError(str(e)) from None
        self.store.set_demographics(p["participant"], answers, time.time())
        return {"stored": True}

    def questionnaire(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        """The items and scale of one instrument (``tlx``, ``trust``, ``sus``)."""
        self._participant(args)
        try:
            return qn.instrument(args.get("instrument")).public()
        except InputError as e:
            raise ServiceError(str(e)) from None

    def answer(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        """Store one questionnaire's answers (all items) for the session it follows; returns its scores."""
        p = self._participant(args)
        name, sid = args.get("instrument"), args.get("session")
        st = self._steps(p)
        mine = [x for x in st if x["kind"] == "questionnaire" and x["instrument"] == name and x["session"] == sid]
        if not mine:
            raise ServiceError(f"no questionnaire {name!r} is due after session {sid!r}")
        if mine[0]["done"]:
            raise ServiceError(f"questionnaire {name!r} after session {sid} is already answered")
        before = open_before(st, lambda x: x is mine[0])
        if before is not None:
            raise ServiceError(f"finish '{before['title']}' first")
        try:
            q = qn.instrument(name)
            answers = qn.check_answers(q, args.get("answers"))
        except InputError as e:
            raise ServiceError(str(e)) from None
        self.store.add_answers(p["participant"], sid, name, answers, time.time())
        return {"stored": True, "scores": qn.score(q, answers)}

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
            earlier = [x for x in p["sessions"] if x["position"] < s["position"] and x["trials_done"] < x["trials"]]
            if earlier:
                raise ServiceError(f"sessions are played in the participant's case order: finish "
                                   f"{session_label(earlier[0]).lower()} (case {earlier[0]['case']}) first")
            before = open_before(self._steps(p), lambda x: x.get("session") == s["session"]
                                 and x["kind"] == "session")
            if before is not None:
                raise ServiceError(f"finish '{before['title']}' first")
            run = self._open(p, s)
        self._publish(run)
        return {"session": s["session"], "case": s["case"], "practice": s["practice"],
                "case_index": s["case_index"], "cases": len(self.cfg.cases), "label": session_label(s),
                "instructions": self.cfg.instruction(s["case"]), "trials": run.trials, "trials_done": run.done,
                "pace": run.pace, "topic": run.topic, "scene": self.cfg.scene(),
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
                   pace=float(s["pace"] or self.cfg.pace), rewards=[Reward(**r) for r in s["rewards"]],
                   done=len(trials), last_end=now, robots=robots, agent=agent,  # a resumed trial's clock starts now
                   shown=[{"user": None, "agent": None} for _ in self.cfg.stations])
        for t in trials:  # resume: totals, what was shown, the agent's posterior, robots at their stations
            run.total += t.reward
            run.shown[t.station]["user"] = t.reward
            if robots:
                robots[0].cell = self.station_cells[t.station]
            if agent is not None and t.agent_station is not None and t.agent_reward is not None:
                agent.select()  # keep the agent's generator in step with an uninterrupted session
                agent.update(t.agent_station, self._unit(t.agent_reward))
                run.agent_total += t.agent_reward
                run.shown[t.agent_station]["agent"] = t.agent_reward
                robots[1].cell = self.station_cells[t.agent_station]
        self.hub.advertise(run.topic, STATE_TYPE, latch=True, hidden=True, exclusive=True, typed=True)
        self.runs[sid] = run
        return run

    def _unit(self, reward: float) -> float:
        lo, hi = self.cfg.reward_min, self.cfg.reward_max
        return float(min(1.0, max(0.0, (reward - lo) / (hi - lo))))

    def _draw(self, run: _Run, trial: int, station: int, who: int) -> float:
        return draw_reward(run.rewards, self.cfg.reward_min, self.cfg.reward_max, run.session["seed"], trial,
                           station, who)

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
        if run.done >= run.trials:
            raise ServiceError("session complete")
        if run.busy:
            raise ServiceError("robot is busy: wait for the current trial to end")
        trial = run.done + 1
        press_time = time.time()
        reward = self._draw(run, trial, st, 0)
        base = Trial(s["session"], run.participant, s["case"], trial, st, reward, run.last_end, press_time,
                     press_time, press_time, 0)
        if s["case"] == 3:
            run.shown[st]["user"] = reward
            self._commit(run, base)
            return {"trial": trial, "accepted": True}
        run.busy = True
        user = run.robots[0]
        user.path, user.station, user.arrived = self._route(user.cell, st), st, None
        base = replace(base, distance=len(user.path))
        if run.agent is not None:
            choice = run.agent.select()
            a = run.robots[1]
            a.path, a.station, a.arrived = self._route(a.cell, choice), choice, None
            base = replace(base, agent_station=choice, agent_reward=self._draw(run, trial, choice, 1),
                           agent_distance=len(a.path))
        for r in run.robots:
            if not r.path:
                r.arrived = press_time
        self._publish(run)
        run.task = asyncio.get_running_loop().create_task(self._drive(run, base))
        return {"trial": trial, "accepted": True}

    def _route(self, cell: int, station: int) -> list[int]:
        """Cells still to visit (excluding the current one): to the base, then to the station (§III-C 3)."""
        to_base = self.grid.path(cell, self.base)
        return (to_base + self.grid.path(self.base, self.station_cells[station])[1:])[1:]

    async def _drive(self, run: _Run, trial: Trial) -> None:
        try:
            # one state message per tick: a cell per tick up to 50 cells/s, several cells per tick beyond
            tick = max(1.0 / run.pace, 1.0 / MAX_TICKS_PER_S)
            budget = 0.0
            rewards = {"user": trial.reward, "agent": trial.agent_reward}
            while any(r.path for r in run.robots):
                await asyncio.sleep(tick)
                budget += run.pace * tick
                steps_now = int(budget + 1e-9)
                budget -= steps_now
                now = time.time()
                for r in run.robots:
                    for _ in range(steps_now):
                        if not r.path:
                            break
                        r.cell = r.path.pop(0)
                        if not r.path and r.station is not None:
                            run.shown[r.station][r.id] = rewards[r.id]
                            r.arrived = now
                self._publish(run)
            arrivals = {r.id: r.arrived for r in run.robots}
            user_t = float(arrivals["user"] or time.time())
            agent_t = arrivals.get("agent")
            t = replace(trial, user_arrival_time=user_t, agent_arrival_time=agent_t,
                        completion_time=max(user_t, agent_t or user_t))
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
        if run.done >= run.trials:
            self.store.mark_finished(t.session_id, t.completion_time)
        self._publish(run, last=t)

    def _publish(self, run: _Run, last: Trial | None = None) -> None:
        """The session's state as a mrsched_msgs/StudyState (a typed topic: "none" is -1 or an empty array)."""
        run.seq += 1
        s = run.session
        ci = s["case_index"]
        msg: JsonDict = {
            "session": s["session"], "case": s["case"], "practice": s["practice"],
            "case_index": -1 if ci is None else ci,
            "cases": len(self.cfg.cases), "label": session_label(s), "seq": run.seq,
            "trials": run.trials, "trials_done": run.done, "busy": run.busy,
            "done": run.done >= run.trials, "total_reward": round(run.total, 3),
            "robots": [{"id": r.id, "cell": dict(zip("xy", self.grid.xy(r.cell), strict=True)), "moving": bool(r.path),
                        "target": -1 if r.station is None else r.station} for r in run.robots],
            "shown": [{k: [] if v is None else [v] for k, v in sh.items()} for sh in run.shown],
            "agent_total_reward": [] if run.agent is None else [round(run.agent_total, 3)],
            "last_trial": [] if last is None else [{
                "trial": last.trial, "station": last.station, "reward": last.reward,
                "agent_station": -1 if last.agent_station is None else last.agent_station,
                "agent_reward": last.agent_reward or 0.0}],
        }
        self.hub.publish(run.topic, msg)

    # ================================================================ admin services (token)
    def admin_create(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        try:
            seed = args.get("seed")
            if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
                raise InputError(f"seed must be an integer, got {seed!r}")
            p = self.store.create_participant(args.get("label") or None, args.get("order", "full"),
                                              args.get("pace"), seed if seed is not None else self._seed(),
                                              config=self.cfg)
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
             "case_order": p["case_order"], "consented": p["consent_time"] is not None,
             "sessions": [self._public_session(s) for s in p["sessions"]]}
            for p in self.store.participants()]}

    def admin_export(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        """The trials as CSV (``csv``) and, with ``all: true``, every file of ``mrsched study export``."""
        out: JsonDict = {"csv": self.store.export_csv()}
        if args.get("all") is True:
            from mrsched.study.export import export_texts

            out["files"] = export_texts(self.store.path)
        return out

    def admin_config(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        return {"config": self.cfg.to_dict()}
