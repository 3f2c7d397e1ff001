"""The kinematic executor (``executor = "kinematic"``): differential-drive robots that turn, accelerate and stop.

Each robot keeps a continuous pose (x, y, θ) and follows its planned cells stop-and-go: at every waypoint it
turns in place towards the next cell (constant turn rate), then drives there with a trapezoidal velocity profile
from rest to rest (:mod:`mrsched.sim.kinematic_profile`). A planned wait is one second standing still. Within a
1 s kernel step the executor works through the robots' arrivals in time order, so a robot that arrives mid-step
starts its next move at once; everything is closed form, no wall clock.

Cells are the safety layer. A robot reserves the cell it drives into (``fleet.occ``) before it starts and holds
both cells until the step in which it has arrived (its old cell is released at the end of that step);
``fleet.pos`` is the cell it last arrived in. Since every robot's centre lies on the segment between the centres
of the cells it holds, and held cells are disjoint, two centres are never closer than one cell side, which is at
least two radii. That distance is the invariant checked every step. Plan order between robots is kept through
the action dependency graph of the last joint plan (:mod:`mrsched.sim.adg`, Hönig et al. 2019): a robot enters a
cell only after every robot planned there before it has arrived in its next cell. A robot whose plan changes
while it drives into a cell the new plan does not continue to brakes and backs into the cell it came from.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable

import numpy as np

from mrsched.sim.adg import DependencyGraph
from mrsched.sim.errors import SimulationError
from mrsched.sim.executor import ExecutorContext, ExecutorFactory, register_executor
from mrsched.sim.kinematic_profile import KinematicParams, Segment, brake, drive, heading_change, turn, wait

DEADLOCK_STEPS = 3  # steps in a row refused by a robot standing in the wanted cell: reported stuck
REST, MOVE, BACK, WAIT = 0, 1, 2, 3  # what a robot is doing: standing, driving into ``dest``, backing out, a wait
_EPS = 1e-9


class KinematicExecutor:
    """Differential-drive robots with continuous poses, following plans stop-and-go under the dependency graph."""

    name = "kinematic"

    def __init__(self, ctx: ExecutorContext, params: KinematicParams | None = None) -> None:
        self.ctx = ctx
        self.params = p = params or ctx.execution.kinematics  # the scenario's [kinematics] table
        p.check()
        fl, g = ctx.fleet, ctx.grid
        n = fl.n
        self.centre = [(float(c % g.width) * p.cell_m, float(c // g.width) * p.cell_m) for c in range(g.size)]
        self.x = [self.centre[c][0] for c in fl.pos]
        self.y = [self.centre[c][1] for c in fl.pos]
        self.th = [0.0] * n
        self.mode = [REST] * n
        self.dest = [-1] * n
        self.segs: list[list[Segment]] = [[] for _ in range(n)]
        self.free_at = [0.0] * n  # when a standing robot came to rest
        self._ref_path: list[list[int] | None] = [None] * n  # the plan a moving robot follows (change detection)
        self._ref_idx = [0] * n
        self.hold_until = [0.0] * n  # blocking planning: a re-planned robot starts nothing before this time
        self.adg: DependencyGraph | None = None
        self.plan_t = 0
        self.plan_hold = 0.0  # the modelled planning time of the last joint plan
        self.cell_time = p.drive_time(p.cell_m)  # one straight cell from rest to rest
        self.min_distance = math.inf  # smallest centre distance seen at a step's end
        self.arrivals: list[tuple[float, int, int]] = []  # (time, robot, cell) of every arrival, when recording
        self._changed_on_arrival: set[int] = set()  # robots asked to re-plan while driving into a cell …
        self._stuck_on_arrival: set[int] = set()  # … or to re-route (fleet.changed, fleet.stuck), deferred
        self.record_arrivals = False

    # --- the Executor interface ---------------------------------------------------------------------------
    def planned(self, robots: Iterable[int], t: int, coordinated: bool) -> None:
        if coordinated:
            path = self.ctx.fleet.path
            self.adg = DependencyGraph({r: path[r] for r in robots})
            self.plan_t = t
            self.plan_hold = 0.0

    def hold_planned(self, robots: Iterable[int], t: int, seconds: float) -> None:
        """Blocking planning: the re-planned ``robots`` stand still for the planner's modelled ``seconds``
        from ``t`` (a robot driving finishes its cell, or backs out of it, and stands for the rest)."""
        until = float(t) + seconds
        for r in robots:
            self.hold_until[r] = until
        if self.adg is not None and self.plan_t == t:
            self.plan_hold = seconds

    def behind(self, t: int) -> bool:
        """Whether a robot of the last joint plan is ``replan_delay_s`` or more behind it, the plan's cells
        taken at the nominal time of one straight cell (``cell_time``) each."""
        limit = self.ctx.execution.replan_delay_s
        if not limit or self.adg is None:
            return False
        fl = self.ctx.fleet
        late = t - self.plan_t - self.plan_hold
        return any(late - fl.pidx[r] * self.cell_time >= limit
                   for r in self.adg.robots if fl.pidx[r] < len(fl.path[r]) - 1)

    def execute(self, t: int) -> None:
        ctx = self.ctx
        fl, count = ctx.fleet, ctx.count
        n = fl.n
        t1 = float(t + 1)
        release: list[tuple[int, int]] = []
        for r in range(n):  # plans replaced since the last step
            if self.mode[r] in (MOVE, WAIT) and (fl.path[r] is not self._ref_path[r]
                                                 or fl.pidx[r] != self._ref_idx[r]):
                self._replanned(r, float(t), release)
        # Who may start a move this second: faults hold some (the gate), delays stop some of those standing.
        want = [-1] * n
        for r in range(n):
            if self.mode[r] == MOVE:
                want[r] = self.dest[r]
            elif self.mode[r] == REST and self.hold_until[r] < t1:  # held all second: no start to gate or delay
                i, p = fl.pidx[r], fl.path[r]
                if i + 1 < len(p) and p[i + 1] != fl.pos[r]:
                    want[r] = p[i + 1]
        wanted = [c >= 0 for c in want]
        if ctx.gate.active:
            ctx.gate.hold(want, t)
        q = ctx.execution.delay_prob
        if q > 0:
            rng = ctx.rng
            for r in range(n):
                if want[r] >= 0 and self.mode[r] == REST and rng.random() < q:
                    want[r] = -1
                    count.delayed_moves += 1
        may = [not wanted[r] or want[r] >= 0 for r in range(n)]
        # The second, event by event: arrivals in time order, each followed by the robot's next start.
        heap: list[tuple[float, int]] = []
        for r in range(n):
            if self.mode[r] == REST:
                heap.append((float(t), r))
            elif (end := self.segs[r][-1].t1) < t1:
                heap.append((end, r))
        heapq.heapify(heap)
        refused: dict[int, bool] = {}  # robot -> whether the robot in its way stands there (not leaving)
        adg_waited: set[int] = set()
        while heap:
            tau, r = heapq.heappop(heap)
            if self.mode[r] != REST:
                self._arrive(r, tau, t, release)
            end = self._start(r, tau, may[r], refused, adg_waited)
            if end is not None and end < t1:
                heapq.heappush(heap, (end, r))
        occ = fl.occ
        for r, c in release:
            if occ[c] == r and c != fl.pos[r] and c != self.dest[r]:
                occ[c] = -1
        count.adg_waits += len(adg_waited)
        for r, standing in refused.items():
            count.blocked_moves += 1
            if standing:
                fl.blocked[r] += 1
                if fl.blocked[r] >= DEADLOCK_STEPS:
                    fl.blocked[r] = 0
                    fl.stuck.add(r)
        for r in range(n):
            if self.segs[r]:
                self.x[r], self.y[r], self.th[r] = self._pose_at(r, t1)
        self._defer_replans()
        self._check(t)

    def _defer_replans(self) -> None:
        """A robot asked to re-plan or re-route (``fleet.changed``, ``fleet.stuck``) while it drives into a cell
        does so once it has arrived there.

        A plan starts from ``fleet.pos``, the cell the robot left; planned before it arrives, the new plan would
        have it back out of the cell it is entering. That undid every deadlock sidestep (a cell takes more
        than a step at 0.22 m/s): two robots facing each other in a bay sidestepped and backed in turn forever.
        """
        fl = self.ctx.fleet
        for asked, deferred in ((fl.changed, self._changed_on_arrival), (fl.stuck, self._stuck_on_arrival)):
            driving = {r for r in asked if self.mode[r] == MOVE}
            if driving:
                asked -= driving
                deferred |= driving

    def moving_into(self, robots: Iterable[int]) -> dict[int, int]:
        """Of ``robots``, those driving into their next cell, with that cell (``PlanRequest.moving_into``)."""
        return {r: self.dest[r] for r in robots if self.mode[r] == MOVE}

    # --- reading the poses --------------------------------------------------------------------------------
    def poses(self) -> list[tuple[float, float, float]]:
        """Every robot's (x, y, θ) at the end of the last step (metres, radians in (-π, π]; y grows with the row)."""
        return [(x, y, _wrap(th)) for x, y, th in zip(self.x, self.y, self.th, strict=True)]

    # --- one robot ----------------------------------------------------------------------------------------
    def _pose_at(self, r: int, tt: float) -> tuple[float, float, float]:
        p = self.params
        for s in self.segs[r]:
            if tt <= s.t1:
                return s.pose(tt, p)
        return self.segs[r][-1].end(p)

    def _replanned(self, r: int, tau: float, release: list[tuple[int, int]]) -> None:
        """Robot ``r``'s plan changed while it moved or waited: keep driving if the new plan continues into
        the same cell, otherwise brake and back into the cell it came from (a wait just ends)."""
        fl, p = self.ctx.fleet, self.params
        if self.mode[r] == WAIT:
            self._rest(r, tau)
            return
        path, i = fl.path[r], fl.pidx[r]
        if i + 1 < len(path) and path[i] == fl.pos[r] and path[i + 1] == self.dest[r]:
            self._ref_path[r], self._ref_idx[r] = path, i
            return
        x, y, th = self._pose_at(r, tau)
        seg = next((s for s in self.segs[r] if tau <= s.t1), self.segs[r][-1])
        if seg.kind != "drive" or tau <= seg.t0:  # still turning on its cell: it stops there
            release.append((r, self.dest[r]))
            self.x[r], self.y[r], self.th[r] = x, y, th
            self.dest[r] = -1
            self._rest(r, tau)
            return
        s, v = seg.progress(tau, p)
        b = brake(tau, x, y, th, seg.ux, seg.uy, v, p)
        bx, by, _ = b.end(p)
        back = s + v * v / (2.0 * p.a_max)
        self.segs[r] = [b, drive(b.t1, bx, by, th, -seg.ux, -seg.uy, back, p)]
        self.mode[r] = BACK

    def _rest(self, r: int, tau: float) -> None:
        self.mode[r] = REST
        self.segs[r] = []
        self.free_at[r] = tau
        self._ref_path[r] = None

    def _arrive(self, r: int, tau: float, t: int, release: list[tuple[int, int]]) -> None:
        """Robot ``r``'s motion ends at ``tau``: it is in its next cell (or back in its own, or done waiting)."""
        fl = self.ctx.fleet
        mode = self.mode[r]
        self.th[r] = self.segs[r][-1].end(self.params)[2]
        if mode == MOVE:
            c = self.dest[r]
            for deferred, asked in ((self._changed_on_arrival, fl.changed), (self._stuck_on_arrival, fl.stuck)):
                if r in deferred:
                    deferred.discard(r)
                    asked.add(r)
            release.append((r, fl.pos[r]))
            fl.pos[r] = c
            fl.pidx[r] += 1
            fl.blocked[r] = 0
            self.ctx.count.moves += 1
            if fl.slow_every[r] > 1:
                fl.next_move_t[r] = t + fl.slow_every[r]
            if self.record_arrivals:
                self.arrivals.append((tau, r, c))
        elif mode == BACK:
            release.append((r, self.dest[r]))
        elif mode == WAIT:
            fl.pidx[r] += 1
        self.x[r], self.y[r] = self.centre[fl.pos[r]]
        self.dest[r] = -1
        self._rest(r, tau)

    def _start(self, r: int, tau: float, may: bool, refused: dict[int, bool], adg_waited: set[int]) -> float | None:
        """Robot ``r``, standing at ``tau``, starts the next action of its plan if it may; its end time."""
        fl, p = self.ctx.fleet, self.params
        path, i = fl.path[r], fl.pidx[r]
        if i + 1 >= len(path):
            return None
        pos, c = fl.pos[r], path[i + 1]
        x, y, th = self.x[r], self.y[r], self.th[r]
        if self.hold_until[r] > tau + _EPS:  # the planner is still computing this robot's plan
            return self.hold_until[r]
        if c == pos:  # a planned wait: one second standing still
            self.segs[r] = [wait(tau, x, y, th, 1.0)]
            self.mode[r] = WAIT
            self._ref_path[r], self._ref_idx[r] = path, i
            return tau + 1.0
        if not may:
            return None
        adg = self.adg
        if adg is not None and r in adg.robots and adg.blockers(r, i + 1, c, fl.pidx):
            adg_waited.add(r)
            return None
        grid = self.ctx.grid
        if c not in grid.neighbors[pos]:
            raise SimulationError(f"t={int(tau)}: robot {r} would jump from {grid.xy(pos)} to {grid.xy(c)}")
        occ = fl.occ
        o = occ[c]
        if o >= 0:
            refused[r] = (fl.pos[o] == c and self.mode[o] in (REST, WAIT)) or (self.mode[o] == BACK
                                                                              and fl.pos[o] == c)
            return None
        occ[c] = r
        self.dest[r] = c
        cx, cy = self.centre[c]
        dx, dy = cx - x, cy - y
        d = math.hypot(dx, dy)
        ux, uy = dx / d, dy / d
        heading = math.atan2(uy, ux)
        segs: list[Segment] = []
        t0 = tau
        if abs(heading_change(th, heading)) > _EPS:
            segs.append(turn(t0, x, y, th, heading, p))
            t0 = segs[-1].t1
        segs.append(drive(t0, x, y, heading, ux, uy, d, p))
        self.segs[r] = segs
        self.mode[r] = MOVE
        self._ref_path[r], self._ref_idx[r] = path, i
        return segs[-1].t1

    # --- the invariants -----------------------------------------------------------------------------------
    def _check(self, t: int) -> None:
        """Centres at least two radii apart; every robot holds its cell (and the one it drives into); no walls."""
        fl, grid = self.ctx.fleet, self.ctx.grid
        occ = fl.occ
        for r in range(fl.n):
            c = fl.pos[r]
            if not grid.free[c]:
                raise SimulationError(f"t={t}: robot {r} stands on a wall (cell {c})")
            if occ[c] != r or (self.mode[r] in (MOVE, BACK) and occ[self.dest[r]] != r):
                raise SimulationError(f"t={t}: robot {r} at cell {c} disagrees with the occupancy table")
        if fl.n < 2:
            return
        xy = np.column_stack((self.x, self.y))
        diff = xy[:, None, :] - xy[None, :, :]
        d2 = np.einsum("ijk,ijk->ij", diff, diff)
        np.fill_diagonal(d2, np.inf)
        k = int(np.argmin(d2))
        dmin = math.sqrt(float(d2.flat[k]))
        self.min_distance = min(self.min_distance, dmin)
        if dmin < 2.0 * self.params.radius_m - _EPS:
            self.ctx.count.collisions += 1
            a, b = divmod(k, fl.n)
            raise SimulationError(f"t={t}: robots {a} and {b} are {dmin:.3f} m apart, closer than two radii "
                                  f"({2.0 * self.params.radius_m:.3f} m)")


def _wrap(th: float) -> float:
    """A heading in (-π, π] (the executor keeps turning angles unwrapped)."""
    w = math.remainder(th, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def kinematic(params: KinematicParams) -> ExecutorFactory:
    """A factory of kinematic executors with ``params`` (``register_executor("my-base", kinematic(p))``)."""
    params.check()
    return lambda ctx: KinematicExecutor(ctx, params)


register_executor("kinematic", KinematicExecutor)
