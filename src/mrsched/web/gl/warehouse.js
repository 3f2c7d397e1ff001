// The supervisor's warehouse as 3-D items, from the live console's topics (map, robots, drops, faults): floor
// and walls, pickup shelves and cells in their group's colour, each drop point's fixed-base robot (a dark column
// with its transfer's progress beside it) and waiting bay, the mobile robots eased between messages, and the
// faults: broken robots greyed with a red cap, closed drop points labelled so, blocked cells as red blocks.
// Same units as the study arena: metres in the WebXR "local" space, a table-top model in front of the eyes.
"use strict";
(function () {
  const GROUP_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
  const colour = (g) => GROUP_COLOURS[((g % GROUP_COLOURS.length) + GROUP_COLOURS.length) % GROUP_COLOURS.length];
  const mix = (a, b, k) => [0, 1, 2].map((i) => a[i] * (1 - k) + b[i] * k).concat([1]);
  const C = { floor: "#d9dde3", wall: "#454b54", plate: "#2a2e35", base: "#22252a", bay: "#ffe9a8" };
  const LAYOUT = { centre: [0, -0.7, -1.7], size: 2.0 };

  class WarehouseScene {
    constructor(renderer, labels, map, layout = {}) {
      this.r = renderer; this.labels = labels; this.map = map;
      this.L = { ...LAYOUT, ...layout };
      this.cell = this.L.size / Math.max(map.width, map.height);
      this.cube = renderer.mesh(Geometry.box());
      this.robots = new Map();  // id → {from, to, t0, dur, group, state}
      this.drops = null;
      this.faults = null;
      this._build();
    }

    world(x, y, h = 0) {
      const L = this.L, s = this.cell;
      return [L.centre[0] + (x - (this.map.width - 1) / 2) * s, L.centre[1] + h, L.centre[2] + (y - (this.map.height - 1) / 2) * s];
    }

    _build() {
      const b = new Geometry.Builder(), s = this.cell, rgb = Geometry.rgb, m = this.map, L = this.L;
      const tint = new Map();  // "x,y" → floor colour of pickup cells and parking
      for (const g of m.groups) for (const [x, y] of g.parking) tint.set(`${x},${y}`, mix(rgb(C.floor), rgb(colour(g.id)), 0.18));
      for (const p of m.pickups) for (const [x, y] of p.cells) tint.set(`${x},${y}`, mix(rgb(C.floor), rgb(colour(p.id)), 0.4));
      for (const d of m.drops) for (const [x, y] of d.bay) tint.set(`${x},${y}`, rgb(C.bay));
      const raised = new Map();  // "x,y" → [height, colour] of shelves and drop bases
      for (const p of m.pickups) for (const [x, y] of p.shelf) raised.set(`${x},${y}`, [0.7, rgb(colour(p.id))]);
      for (const d of m.drops) for (const [x, y] of d.base) raised.set(`${x},${y}`, [1.0, rgb(C.base)]);
      // a big map (MovingAI-sized) gets one floor plate instead of a tile per free cell, to stay light
      const tiles = m.width * m.height <= 6000;
      b.box(M3.trs([L.centre[0], L.centre[1] - 0.012, L.centre[2]], 0, 0, [s * (m.width + 0.6), 0.02, s * (m.height + 0.6)]),
        rgb(tiles ? C.plate : C.floor));
      m.rows.forEach((row, y) => [...row].forEach((ch, x) => {
        const k = `${x},${y}`, up = raised.get(k), t = tint.get(k);
        if (up) b.box(M3.trs(this.world(x, y, up[0] * s / 2), 0, 0, [s * 0.96, up[0] * s, s * 0.96]), up[1]);
        else if (ch === "@") b.box(M3.trs(this.world(x, y, 0.4 * s), 0, 0, [s, 0.8 * s, s]), rgb(C.wall));
        else if (tiles || t) b.box(M3.trs(this.world(x, y, -0.002), 0, 0, [s * 0.94, 0.004, s * 0.94]), t || rgb(C.floor));
      }));
      this.floor = this.r.mesh(b.build());
    }

    setRobots(robots, now, dur) {
      const seen = new Set();
      for (const rb of robots) {
        // the kinematic model's robots at their continuous pose and heading; the grid's at their cell
        const old = this.robots.get(rb.id), to = rb.continuous ? [rb.px, rb.py] : [rb.x, rb.y];
        this.robots.set(rb.id, { from: old ? this._at(old, now) : to, to, t0: now, dur, group: rb.group, state: rb.state,
          broken: !!rb.broken, theta: rb.continuous ? rb.theta : null });
        seen.add(rb.id);
      }
      for (const id of [...this.robots.keys()]) if (!seen.has(id)) this.robots.delete(id);
    }

    _at(m, now) {
      const k = m.dur > 0 ? Math.min(1, Math.max(0, (now - m.t0) / m.dur)) : 1;
      return [m.from[0] + (m.to[0] - m.from[0]) * k, m.from[1] + (m.to[1] - m.from[1]) * k];
    }

    robotPos(id, now) {  // world centre of robot `id`'s body as drawn at `now`
      const m = this.robots.get(id);
      if (!m) return null;
      const [x, y] = this._at(m, now);
      return this.world(x, y, 0.25 * this.cell);
    }

    items(now, { names = true } = {}) {
      const s = this.cell, rgb = Geometry.rgb, out = [{ mesh: this.floor, model: M3.ident() }];
      const label = (text, pos, h, style) => {
        const l = this.labels.get(text, style);
        out.push({ billboard: { pos, w: h * l.aspect, h }, tex: l.tex });
      };
      for (const p of this.map.pickups) {
        const [x, y] = p.shelf.length ? p.shelf[0] : p.cells[0];
        label(p.name, this.world(x, y, 1.5 * s), 1.1 * s, { fg: "#ffffff", bg: colour(p.id) });
      }
      const drops = this.drops ? this.drops.drops : this.map.drops;
      const f = this.faults || {}, broken = new Set(f.broken || []), closed = new Set(f.closed_drops || []);
      for (const d of drops) {
        const [x, y] = d.base[0], shut = d.down || closed.has(d.id);
        label(shut ? `${d.name} closed` : d.name, this.world(x, y, 1.8 * s), 1.1 * s,
          { fg: "#ffffff", bg: shut ? "rgba(214,39,40,0.95)" : "rgba(34,37,42,0.9)" });
        const sv = d.serving;
        if (sv) {  // the transfer's progress: a bar rising beside the fixed-base robot, in the served group's colour
          const h = Math.max(0.02, sv.progress) * 2 * s;
          out.push({ mesh: this.cube, model: M3.trs(this.world(x + 0.5, y, h / 2 + 1.0 * s), 0, 0, [0.25 * s, h, 0.25 * s]),
            color: rgb(colour(sv.group)) });
        }
      }
      for (const [x, y] of f.blocked_cells || []) {
        out.push({ mesh: this.cube, model: M3.trs(this.world(x, y, 0.15 * s), 0, 0, [0.9 * s, 0.3 * s, 0.9 * s]), color: rgb("#d62728") });
      }
      for (const [id, m] of this.robots) {
        const p = this.robotPos(id, now), off = broken.has(id) || m.broken;
        const col = off ? mix(rgb(colour(m.group)), rgb("#808080"), 0.75) : rgb(colour(m.group));
        out.push({ mesh: this.cube, model: M3.trs(p, 0, 0, [0.72 * s, 0.5 * s, 0.72 * s]), color: col });
        if (m.theta !== null && m.theta !== undefined) {  // its heading: a dark nose on the side it faces
          const [x, y] = this._at(m, now);
          const nose = this.world(x + 0.3 * Math.cos(m.theta), y + 0.3 * Math.sin(m.theta), 0.3 * s);
          out.push({ mesh: this.cube, model: M3.trs(nose, 0, 0, [0.18 * s, 0.14 * s, 0.18 * s]), color: rgb("#222222") });
        }
        if (off) out.push({ mesh: this.cube, model: M3.trs(M3.add(p, [0, 0.3 * s, 0]), 0, 0, [0.5 * s, 0.1 * s, 0.5 * s]), color: rgb("#d62728") });
        if (m.state === "serving" || m.state === "in_bay") {  // a marker on robots at a drop point
          out.push({ mesh: this.cube, model: M3.trs(M3.add(p, [0, 0.32 * s, 0]), 0, 0, [0.3 * s, 0.14 * s, 0.3 * s]),
            color: rgb(m.state === "serving" ? "#111111" : "#cc9900") });
        }
        if (names) label(String(id + 1), M3.add(p, [0, 0.75 * s, 0]), 0.6 * s, { fg: "#ffffff", bg: "rgba(0,0,0,0.55)", px: 32 });
      }
      return out;
    }
  }

  window.WarehouseScene = WarehouseScene;
  window.warehouseColour = colour;
})();
