// The apps' typed topics (mrsched_msgs, src/mrsched/msgs) as the pages use them: one place that turns the ROS
// shapes back into the pages' own (cells {x, y} → [x, y]; -1 and empty optional [<=1] arrays → null).
// Plain script, no build step; defines window.Msgs.
"use strict";

(function () {
  const xy = (cells) => (cells || []).map((c) => [c.x, c.y]);
  const idx = (v) => (v === undefined || v === null || v < 0 ? null : v);
  const opt = (a) => (Array.isArray(a) && a.length ? a[0] : null);
  const list = (a) => (Array.isArray(a) && a.length ? a : null);

  function pending(p) {
    const o = opt(p && p.order);
    return { pins: (p && p.pins) || [], order: o && { kappa: o.kappa, remaining: idx(o.remaining) } };
  }

  const Msgs = {
    xy,
    // mrsched_msgs/WarehouseMap
    map: (m) => ({
      ...m,
      pickups: m.pickups.map((p) => ({ ...p, cells: xy(p.cells), shelf: xy(p.shelf) })),
      drops: m.drops.map((d) => ({ ...d, bay: xy(d.bay), base: xy(d.base) })),
      groups: m.groups.map((g) => ({ ...g, parking: xy(g.parking) })),
    }),
    // mrsched_msgs/FleetState
    robots: (m) => ({ ...m, robots: m.robots.map((r) => ({ ...r, task: idx(r.task), drop: idx(r.drop) })) }),
    // mrsched_msgs/DropState
    drops: (m) => ({
      ...m,
      drops: m.drops.map((d) => ({ ...d, bay: xy(d.bay), base: xy(d.base), serving: opt(d.serving),
        kappa: list(d.kappa), pending: pending(d.pending) })),
    }),
    // mrsched_msgs/SchedulerState
    scheduler: (m) => ({
      ...m, kappa: list(m.kappa), estimates: list(m.estimates), true_p: m.hidden ? null : list(m.true_p),
      kappa_by_drop: m.kappa_by_drop.length ? m.kappa_by_drop.map((k) => k.kappa) : null,
    }),
    // mrsched_msgs/RunMetrics (history rows as [t, tasks_done, mean_completion_s, mean_waiting_s, dapi])
    metrics: (m) => {
      const none = m.tasks_done === 0;
      const mean = (v) => (none ? null : v);
      return {
        ...m, error: m.error || null, saved_to: m.saved_to || null,
        mean_completion_s: mean(m.mean_completion_s), mean_waiting_s: mean(m.mean_waiting_s),
        mean_dapi: mean(m.mean_dapi),
        history: { columns: ["t", "tasks_done", "mean_completion_s", "mean_waiting_s", "dapi"],
          rows: m.history.map((p) => [p.t, p.tasks_done, p.mean_completion_s, p.mean_waiting_s, p.dapi]) },
      };
    },
    // mrsched_msgs/OverrideLog
    overrides: (m) => ({
      ...m,
      applied: m.applied.map((e) => ({ ...e, remaining: idx(e.remaining) })),
      assigned: m.assigned.map((e) => ({ ...e, from: e.from_robot })),
    }),
    // mrsched_msgs/FaultState
    faults: (m) => ({
      ...m,
      blocked_cells: xy(m.blocked_cells),
      log: m.log.map((e) => ({ ...e, end_s: e.end_s < 0 ? null : e.end_s, cells: e.kind === "cell" ? xy(e.cells) : null,
        who: e.who || null })),
    }),
    // mrsched_msgs/StudyState
    study: (m) => ({
      ...m,
      case_index: idx(m.case_index),
      robots: m.robots.map((r) => ({ ...r, cell: [r.cell.x, r.cell.y], target: idx(r.target) })),
      shown: m.shown.map((s) => ({ user: opt(s.user), agent: opt(s.agent) })),
      agent_total_reward: opt(m.agent_total_reward),
      last_trial: opt(m.last_trial),
    }),
  };
  window.Msgs = Msgs;
})();
