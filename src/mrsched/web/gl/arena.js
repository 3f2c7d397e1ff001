// The study arena as 3-D items: floor and walls (one merged mesh), the base, the five stations, the robots
// (eased between state messages), the rewards above the stations (green: the participant's, yellow: the
// autonomous agent's), the five station panels the participant presses, and a status board.
// Units are metres in the WebXR "local" space: the origin is the head where the session starts, −z ahead,
// so the arena lies like a table top in front of and below the eyes; the desktop camera looks at the same.
"use strict";
(function () {
  const C = {
    floor: "#2a313b", wall: "#6b7280", plate: "#101317", base: "#3d6fb6", station: "#8a5cc7",
    user: "#46e06a", agent: "#ffd33d", panel: "#8a5cc7", panelOff: "#4a4f58", panelHover: "#b48cf0", next: "#3d6fb6",
  };
  const LAYOUT = { centre: [0, -0.45, -1.35], width: 1.4, panelY: -0.4, panelZ: -0.7, panelTilt: 0.9,
    panelW: 0.15, panelH: 0.085, panelGap: 0.03 };

  // A cell on the wire: [x, y], {x, y}, {cell: [x, y]} or {row, col} (the protocol's older form).
  function cellXY(c) {
    if (Array.isArray(c)) return [c[0], c[1]];
    if (c.cell !== undefined) return cellXY(c.cell);
    if (c.x !== undefined) return [c.x, c.y];
    return [c.col, c.row];
  }

  class StudyArena {
    constructor(renderer, labels, scene, layout = {}) {
      this.r = renderer; this.labels = labels; this.scene = scene;
      this.L = { ...LAYOUT, ...layout };
      this.rows = scene.map.length; this.cols = scene.map[0].length;
      this.cell = this.L.width / this.cols;
      this.cube = renderer.mesh(Geometry.box());
      this.robots = new Map();  // id → {from, to, t0, dur}
      this._buildStatic();
      this._buildPanels();
    }

    // world position of the centre of grid cell (x, y) at height h above the floor
    world(x, y, h = 0) {
      const L = this.L, s = this.cell;
      return [L.centre[0] + (x - (this.cols - 1) / 2) * s, L.centre[1] + h, L.centre[2] + (y - (this.rows - 1) / 2) * s];
    }

    _buildStatic() {
      const b = new Geometry.Builder(), s = this.cell, rgb = Geometry.rgb, L = this.L;
      b.box(M3.trs([L.centre[0], L.centre[1] - 0.012, L.centre[2]], 0, 0, [s * (this.cols + 0.6), 0.02, s * (this.rows + 0.6)]), rgb(C.plate));
      this.scene.map.forEach((line, y) => [...line].forEach((ch, x) => {
        if (ch === "@") b.box(M3.trs(this.world(x, y, 0.3 * s), 0, 0, [s, 0.6 * s, s]), rgb(C.wall));
        else b.box(M3.trs(this.world(x, y, -0.002), 0, 0, [s * 0.94, 0.004, s * 0.94]), rgb(C.floor));
      }));
      const [bx, by] = cellXY(this.scene.base);
      b.box(M3.trs(this.world(bx, by, 0.01), 0, 0, [s * 0.94, 0.02, s * 0.94]), rgb(C.base));
      this.stations = this.scene.stations.map((st) => {
        const [x, y] = cellXY(st);
        // a pedestal at the back of the station's cell; robots stop in front of it
        const model = M3.trs(this.world(x, y - 0.12, 0.22 * s), 0, 0, [s * 0.7, 0.44 * s, s * 0.7]);
        b.box(model, rgb(C.station));
        return { index: st.index, name: st.name, x, y, model, top: this.world(x, y - 0.12, 0.44 * s) };
      });
      this.floor = this.r.mesh(b.build());
      this.basePos = this.world(bx, by, 0.02);
    }

    _buildPanels() {
      const L = this.L, n = this.stations.length, step = L.panelW + L.panelGap;
      this.panels = this.stations.map((st, i) => this._panel(st.index, `Station ${st.name}`,
        [(i - (n - 1) / 2) * step, L.panelY, L.panelZ], L.panelW));
      this.nextPanel = this._panel("next", "Next session", [0, L.panelY - 0.11, L.panelZ + 0.06], L.panelW * 2);
    }

    _panel(id, text, centre, w) {
      const model = M3.trs(centre, 0, -this.L.panelTilt, [w, this.L.panelH, 0.015]);
      const normal = M3.norm(M3.dir(model, [0, 0, 1]));
      return { id, text, model, centre, normal, label: M3.mul(model, M3.trs([0, 0, 0.51], 0, 0, [0.94, 0.86, 1])) };
    }

    // A new state message: every robot eases from where it is drawn now to its new cell over `dur` seconds.
    setRobots(robots, now, dur) {
      const seen = new Set();
      for (const rb of robots) {
        const to = cellXY(rb), old = this.robots.get(rb.id);
        const from = old ? this._at(old, now) : to;
        this.robots.set(rb.id, { from, to, t0: now, dur });
        seen.add(rb.id);
      }
      for (const id of [...this.robots.keys()]) if (!seen.has(id)) this.robots.delete(id);
    }

    _at(m, now) {
      const k = m.dur > 0 ? Math.min(1, Math.max(0, (now - m.t0) / m.dur)) : 1;
      return [m.from[0] + (m.to[0] - m.from[0]) * k, m.from[1] + (m.to[1] - m.from[1]) * k];
    }

    robotPos(id, now) {  // world centre of a robot as drawn at `now`
      const m = this.robots.get(id), s = this.cell;
      if (!m) return null;
      const [x, y] = this._at(m, now);
      return this.world(x + (id === "user" ? -0.2 : 0.2), y + 0.28, 0.17 * s);
    }

    // The panel a ray hits first (or null): {panel, t}
    pick(ray, { next = false } = {}) {
      let best = null;
      for (const p of next ? [...this.panels, this.nextPanel] : this.panels) {
        const t = M3.rayBox(ray, p.model);
        if (t !== null && (!best || t < best.t)) best = { panel: p, t };
      }
      return best;
    }

    // Everything to draw. ui: {state, enabled, showNext, hover (panel id), status (text), rays, additive}
    items(now, ui) {
      // an additive display (HoloLens) shows dark as see-through: the floor is brightened there
      const s = this.cell, rgb = Geometry.rgb, floor = ui.additive ? [2.4, 2.4, 2.4, 1] : [1, 1, 1, 1];
      const out = [{ mesh: this.floor, model: M3.ident(), color: floor }];
      const label = (text, pos, h, style) => {
        const l = this.labels.get(text, style);
        out.push({ billboard: { pos, w: h * l.aspect, h }, tex: l.tex });
      };
      label("base", M3.add(this.basePos, [0, 0.5 * s, 0]), 0.5 * s, { fg: "#ffffff", bg: "rgba(61,111,182,0.85)" });
      const shown = ui.state ? ui.state.shown : [];
      for (const st of this.stations) {
        label(st.name, M3.add(st.top, [0, 0.45 * s, 0]), 0.8 * s, { fg: "#ffffff", bg: "rgba(138,92,199,0.9)" });
        const sh = shown[st.index] || {};
        if (sh.user !== null && sh.user !== undefined) {
          label(sh.user.toFixed(1), M3.add(st.top, [-0.6 * s, 1.55 * s, 0]), 0.9 * s, { fg: C.user, bg: "rgba(0,0,0,0.6)" });
        }
        if (sh.agent !== null && sh.agent !== undefined) {
          label(sh.agent.toFixed(1), M3.add(st.top, [0.6 * s, 1.55 * s, 0]), 0.9 * s, { fg: C.agent, bg: "rgba(0,0,0,0.6)" });
        }
      }
      for (const id of this.robots.keys()) {
        const p = this.robotPos(id, now), col = rgb(id === "user" ? C.user : C.agent);
        out.push({ mesh: this.cube, model: M3.trs(p, 0, 0, [0.42 * s, 0.34 * s, 0.42 * s]), color: col });
        out.push({ mesh: this.cube, model: M3.trs(M3.add(p, [0, 0.27 * s, 0]), 0, 0, [0.14 * s, 0.2 * s, 0.14 * s]), color: col });
      }
      const panels = ui.showNext ? [...this.panels, this.nextPanel] : this.panels;
      for (const p of panels) {
        const on = p.id === "next" || ui.enabled;
        const col = !on ? C.panelOff : p.id === ui.hover ? C.panelHover : p.id === "next" ? C.next : C.panel;
        out.push({ mesh: this.cube, model: p.model, color: rgb(col) });
        const L = this.L, w = p.id === "next" ? 2 * L.panelW : L.panelW;
        const l = this.labels.get(p.text, { fg: on ? "#ffffff" : "#9aa0a8", px: 40, aspect: (0.94 * w) / (0.86 * L.panelH) });
        out.push({ mesh: this.r.unitQuad, model: p.label, tex: l.tex });
      }
      if (ui.status) { const b = this.board(ui.status); out.push({ billboard: b, tex: b.tex }); }
      for (const ray of ui.rays || []) out.push(...this.pointer(ray));
      return out;
    }

    // The status board: a billboard behind the arena, 0.08 m a line times boardScale (a page may shrink it to keep
    // it in view): {pos, w, h, tex}
    board(status) {
      const l = this.labels.get(status, { fg: "#ffffff", bg: "rgba(20,24,30,0.85)", px: 36, bold: false });
      const h = 0.08 * (this.boardScale || 1) * status.split("\n").length, L = this.L;
      return { pos: [L.centre[0], L.centre[1] + 0.22, L.centre[2] - (this.rows / 2 + 1) * this.cell], w: h * l.aspect, h, tex: l.tex };
    }

    // The board's four corners (world) as the renderer turns it to face `eye`
    boardCorners(status, eye) {
      const b = this.board(status), d = M3.norm(M3.sub(eye, b.pos));
      const model = M3.trs(b.pos, Math.atan2(d[0], d[2]), Math.asin(-d[1]), [b.w, b.h, 1]);
      return [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]].map(([x, y]) => M3.point(model, [x, y, 0]));
    }

    // A thin beam along an XR input source's target ray, up to the panel it hits (or 1.5 m).
    pointer(ray) {
      const hit = this.pick(ray, { next: true }), len = hit ? hit.t : 1.5, d = ray.dir;
      const mid = M3.add(ray.origin, M3.scale3(d, len / 2));
      const model = M3.trs(mid, Math.atan2(d[0], d[2]), Math.asin(-d[1]), [0.004, 0.004, len]);
      return [{ mesh: this.cube, model, color: [1, 1, 1, 0.6], unlit: true }];
    }
  }

  window.StudyArena = StudyArena;
  window.cellXY = cellXY;
})();
