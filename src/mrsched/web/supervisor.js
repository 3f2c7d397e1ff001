// The supervisor console: the live warehouse over the rosbridge protocol (topics and services in docs/supervisor.md).
// Plain script, no build step; uses the shared Rosbridge client (rosbridge.js).
"use strict";

const P = "/mrsched";
const GROUP_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
const colour = (g) => GROUP_COLOURS[g % GROUP_COLOURS.length];
const $ = (id) => document.getElementById(id);

// Everything the page knows; exposed for tests and the browser console.
const S = (window.supervisor = {
  ros: null, map: null, robots: [], drops: null, scheduler: null, metrics: null, overrides: null, faults: null,
  drag: null,
  frames: 0, messages: 0, anim: { prev: new Map(), cur: new Map(), at: 0, dur: 100 },
});

function el(tag, attrs = {}, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const k of kids) e.append(k instanceof Node ? k : document.createTextNode(String(k)));
  return e;
}
const fmt = (x, d = 1) => (x === null || x === undefined ? "–" : Number(x).toFixed(d));
const gname = (g) => (S.map && S.map.groups[g] ? S.map.groups[g].name : `Ψ${g + 1}`);

// ---------------------------------------------------------------- updating the page in place
// The state topics arrive ~10 times a second. The page never rebuilds what it shows: it keeps one element per
// thing (a drop point, a waiting robot, a log entry), keyed by what it stands for, and changes only the text or
// attribute that changed, so a click in progress, the keyboard focus, a hover or an open menu survive the updates.
function setText(e, text) { const s = String(text); if (e.textContent !== s) e.textContent = s; }
function setAttr(e, k, v) { const s = String(v); if (e.getAttribute(k) !== s) e.setAttribute(k, s); }
function setClass(e, c) { if (e.className !== c) e.className = c; }
// The children of `box` become one element per item, in order: kept by key(item), made by make(item) when new,
// brought up to date by update(el, item); the rest are removed. An element already in its place is never moved.
function keyed(box, items, key, make, update) {
  const old = new Map();
  for (const c of box.children) old.set(c.dataset.key, c);
  const want = items.map((it) => {
    const k = String(key(it));
    let e = old.get(k);
    if (e) old.delete(k);
    else { e = make(it); e.dataset.key = k; }
    update(e, it);
    return e;
  });
  for (const e of old.values()) e.remove();
  want.forEach((e, i) => { if (box.children[i] !== e) box.insertBefore(e, box.children[i] || null); });
}
const onSubmit = (form, fn) => form.addEventListener("submit", (ev) => { ev.preventDefault(); fn(); });

// ---------------------------------------------------------------- commands
function say(text, ok = true) {  // ok: true (done), false (refused) or "same" (accepted, nothing changed)
  const m = $("cmd-msg");
  m.textContent = text;
  m.className = ok === "same" ? "msg same" : ok ? "msg ok" : "msg err";
}

// A reply that says nothing changed (`changed: false`, with its `note`) is shown as such, not as "ok".
async function command(name, args = {}) {
  const token = $("token").value;
  try {
    const res = await S.ros.call(`${P}/${name}`, { ...args, token, who: $("who").value || "operator" });
    if (res && res.changed === false) say(`${name}: no change${res.note ? ` (${res.note})` : ""}`, "same");
    else say(`${name}: ok`);
    return res;
  } catch (e) {
    say(`${name}: ${e.message}`, false);
    return null;
  }
}

function speedFromSlider() { return Math.round(Math.pow(10, Number($("speed").value)) * 10) / 10; }
function sliderFromSpeed(s) { return Math.log10(Math.max(1, Math.min(100, s))); }

$("pause").addEventListener("click", () => command("pause"));
$("resume").addEventListener("click", () => command("resume"));
$("speed").addEventListener("input", () => { $("speed-val").textContent = `${speedFromSlider()}×`; });
$("speed").addEventListener("change", () => command("set_speed", { speed: speedFromSlider() }));

// ---------------------------------------------------------------- map
let cell = 24;
function drawMap() {
  const cv = $("map"), ctx = cv.getContext("2d"), m = S.map;
  if (!m) return;
  ctx.clearRect(0, 0, cv.width, cv.height);
  for (let y = 0; y < m.height; y++) {
    const row = m.rows[y];
    for (let x = 0; x < m.width; x++) {
      ctx.fillStyle = row[x] === "@" ? "#444" : "#f4f4f4";
      ctx.fillRect(x * cell, y * cell, cell - 1, cell - 1);
    }
  }
  const fillCells = (cells, style, alpha = 1) => {
    ctx.globalAlpha = alpha;
    ctx.fillStyle = style;
    for (const [x, y] of cells) ctx.fillRect(x * cell, y * cell, cell - 1, cell - 1);
    ctx.globalAlpha = 1;
  };
  const label = (txt, x, y, style = "#000") => {
    ctx.fillStyle = style;
    ctx.font = `bold ${Math.max(9, cell * 0.45)}px sans-serif`;
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    ctx.fillText(txt, x * cell + cell / 2, y * cell + cell / 2);
  };
  for (const g of m.groups) fillCells(g.parking, colour(g.id), 0.15);
  for (const p of m.pickups) {
    fillCells(p.shelf, colour(p.id), 0.8);
    fillCells(p.cells, colour(p.id), 0.35);
    const [x, y] = p.shelf.length ? p.shelf[0] : p.cells[0];
    label(p.name, x, y, "#fff");
  }
  const drops = S.drops ? S.drops.drops : m.drops;
  for (const d of drops) {
    fillCells(d.base, d.down ? "#c62828" : "#222");
    fillCells(d.bay, d.down ? "#ddd" : "#ffe9a8");
    const [bx, by] = d.base[0];
    label(d.name, bx, by, "#fff");
    const sv = d.serving;
    if (sv) {  // the fixed-base robot's transfer: a progress bar clear of the cell that carries the name
      const b = transferBar(d);
      ctx.fillStyle = colour(sv.group);
      if (b.vertical) ctx.fillRect(b.x, b.y + b.h * (1 - sv.progress), b.w, b.h * sv.progress);
      else ctx.fillRect(b.x, b.y, b.w * sv.progress, b.h);
    }
  }
  // Blocked cells (a spill) and the cells being dragged over: hatched red.
  const hatch = (cells, style) => {
    ctx.strokeStyle = style;
    ctx.lineWidth = 2;
    for (const [x, y] of cells) {
      ctx.strokeRect(x * cell + 1, y * cell + 1, cell - 3, cell - 3);
      ctx.beginPath();
      ctx.moveTo(x * cell + 2, y * cell + cell - 2);
      ctx.lineTo(x * cell + cell - 2, y * cell + 2);
      ctx.stroke();
    }
  };
  if (S.faults) hatch(S.faults.blocked_cells, "#c62828");
  if (S.drag) hatch(S.drag.cells, S.drag.mode === "block" ? "#ef6c00" : "#2e7d32");
  // Robots, interpolated between the last two states.
  const a = S.anim, k = Math.min(1, (performance.now() - a.at) / a.dur);
  for (const r of S.robots) {
    const cur = a.cur.get(r.id), prev = a.prev.get(r.id) || cur;
    if (!cur) continue;
    const x = prev[0] + (cur[0] - prev[0]) * k, y = prev[1] + (cur[1] - prev[1]) * k;
    ctx.beginPath();
    ctx.arc(x * cell + cell / 2, y * cell + cell / 2, cell * 0.42, 0, 2 * Math.PI);
    ctx.fillStyle = colour(r.group);
    ctx.fill();
    if (r.continuous) {  // its heading: a tick from the centre to the rim
      const cx = x * cell + cell / 2, cy = y * cell + cell / 2;
      ctx.beginPath();
      ctx.moveTo(cx, cy);
      ctx.lineTo(cx + Math.cos(r.theta) * cell * 0.42, cy + Math.sin(r.theta) * cell * 0.42);
      ctx.lineWidth = 2;
      ctx.strokeStyle = "#fff";
      ctx.stroke();
      ctx.beginPath();
      ctx.arc(x * cell + cell / 2, y * cell + cell / 2, cell * 0.42, 0, 2 * Math.PI);
    }
    if (r.broken) {  // a broken robot: a red ring and a cross
      ctx.lineWidth = 3;
      ctx.strokeStyle = "#c62828";
      ctx.stroke();
      const cx = x * cell + cell / 2, cy = y * cell + cell / 2, d = cell * 0.3;
      ctx.beginPath();
      ctx.moveTo(cx - d, cy - d); ctx.lineTo(cx + d, cy + d); ctx.moveTo(cx + d, cy - d); ctx.lineTo(cx - d, cy + d);
      ctx.stroke();
    } else if (r.state === "serving" || r.state === "in_bay") {
      ctx.lineWidth = 2;
      ctx.strokeStyle = r.state === "serving" ? "#000" : "#c90";
      ctx.stroke();
    }
    ctx.fillStyle = "#fff";
    ctx.font = `${Math.max(8, cell * 0.38)}px sans-serif`;
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    ctx.fillText(String(r.id + 1), x * cell + cell / 2, y * cell + cell / 2);
  }
  S.frames++;
}

// Where a drop point's transfer bar goes (canvas pixels): down the base cells below the first one, which carries
// the name; for a one-cell (or not vertical) base, a thin strip along the bottom of that cell, under the name.
function transferBar(d) {
  const [bx, by] = d.base[0];
  const column = d.base.length > 1 && d.base.every(([x, y], i) => x === bx && y === by + i);
  if (column) return { vertical: true, x: bx * cell + cell * 0.3, y: (by + 1) * cell, w: cell * 0.4, h: (d.base.length - 1) * cell - 1 };
  return { vertical: false, x: bx * cell + 1, y: by * cell + cell * 0.84, w: cell - 3, h: cell * 0.12 };
}

function loop() { drawMap(); requestAnimationFrame(loop); }

// What the map's colours and rings mean (cells as squares, robots as discs), after the groups.
const LEGEND = [
  ["sq", "#444", "wall or shelf"], ["sq", "#f4f4f4", "floor"], ["sq", "rgba(31,119,180,0.35)", "loading cells (group colour)"],
  ["sq", "rgba(31,119,180,0.15)", "parking"], ["sq", "#ffe9a8", "waiting bay"], ["sq", "#222", "fixed-base robot"],
  ["sq", "#c62828", "drop point down"], ["hatch", "#c62828", "blocked cell"],
  ["ring", "#c90", "waiting in a bay"], ["ring", "#000", "being served"], ["ring", "#c62828", "broken (with a cross)"],
];
function legendItems() {
  return LEGEND.map(([kind, c, text]) => el("span", { class: "chip key" },
    el("i", { class: kind, style: kind === "ring" ? `border-color:${c}` : kind === "hatch" ? `color:${c}` : `background:${c}` }),
    text));
}

// The map's cell size: as large as fits beside the tools and the right column (wide screens, where the page does
// not scroll), or the window's width (narrow ones); 8–32 px a cell.
function fitMap() {
  const m = S.map;
  if (!m) return;
  const wide = innerWidth >= 1000;
  const top = $("left").getBoundingClientRect().top + (wide ? 0 : scrollY);
  const availW = wide ? innerWidth - $("tools").offsetWidth - 330 - 56 : innerWidth - 24;
  const availH = wide ? innerHeight - top - 12 : Math.max(300, innerHeight * 0.8);
  const c = Math.max(8, Math.min(32, Math.floor(Math.min(availW / m.width, availH / m.height))));
  if (c === cell && $("map").width === m.width * c) return;
  cell = c;
  $("map").width = m.width * cell;
  $("map").height = m.height * cell;
}
window.addEventListener("resize", fitMap);

function onMap(m) {
  S.map = m;
  fitMap();
  const lg = $("legend");
  lg.replaceChildren(...m.groups.map((g) => el("span", { class: "chip" },
    el("i", { style: `background:${colour(g.id)}` }), `${g.name}: ${g.robots.map((r) => "M" + (r + 1)).join(" ")}`)),
    ...legendItems());
  $("run-info").textContent = `${m.scenario} · ${m.tasks} tasks`;
  keyed($("fault-robot"), m.robots, (r) => r.id, (r) => el("option", { value: r.id }),
    (o, r) => setText(o, `${r.name} (${gname(r.group)})`));
  keyed($("fault-drop"), m.drops, (d) => d.id, (d) => el("option", { value: d.id }), (o, d) => setText(o, d.name));
}

function onRobots(msg) {
  const a = S.anim, now = performance.now();
  if (a.at) a.dur = Math.max(30, Math.min(1000, 0.8 * a.dur + 0.2 * (now - a.at)));
  a.prev = new Map();
  for (const [id, p] of a.cur) a.prev.set(id, p);
  // the kinematic model's robots are drawn at their continuous pose (px, py), the grid's at their cell
  a.cur = new Map(msg.robots.map((r) => [r.id, r.continuous ? [r.px, r.py] : [r.x, r.y]]));
  a.at = now;
  S.robots = msg.robots;
  S.messages++;
  refreshMoveTask();
}

// ---------------------------------------------------------------- faults (operator)
// The queued tasks and, for the chosen one, the other robots of its group; the options are kept, so an open menu
// and the choice survive the updates.
function refreshMoveTask() {
  const sel = $("move-task");
  const queued = [];
  for (const r of S.robots) for (const k of r.queue || []) queued.push([k, r.id]);
  keyed(sel, queued, ([k]) => k, ([k]) => el("option", { value: k }), (o, [k, r]) => setText(o, `task ${k} (M${r + 1})`));
  const k = Number(sel.value), owner = S.robots.find((r) => (r.queue || []).includes(k));
  const others = owner ? S.robots.filter((r) => r.group === owner.group && r.id !== owner.id) : [];
  keyed($("move-robot"), others, (r) => r.id, (r) => el("option", { value: r.id }), (o, r) => setText(o, `M${r.id + 1}`));
}

function faultText(e) {
  return `t=${e.t_s}${e.end_s === null ? "–" : `–${e.end_s}`} ${e.kind} ${e.target}` +
    (e.cells ? ` (${e.cells.length} cell${e.cells.length === 1 ? "" : "s"})` : "") + ` · ${e.source}${e.who ? " " + e.who : ""}`;
}

function onFaults(f) {
  S.faults = f;
  setText($("fault-summary"), `${f.broken.length} broken · ${f.closed_drops.length} drop points closed · ` +
    `${f.blocked_cells.length} cell${f.blocked_cells.length === 1 ? "" : "s"} blocked · ${f.log_total} in the log`);
  const first = f.log_total - f.log.length;  // the entries' places in the whole log: their keys
  const items = f.log.map((e, i) => [first + i, e]).slice(-15).reverse();
  keyed($("fault-log"), items, ([i]) => i, () => el("li"), (li, [, e]) => {
    setClass(li, e.end_s === null ? "open" : "");
    setText(li, faultText(e));
  });
}

const robotArg = () => ({ robot: Number($("fault-robot").value) });
const dropArg = () => ({ drop: Number($("fault-drop").value) });
$("break-robot").addEventListener("click", () => command("fault/break_robot", robotArg()));
$("repair-robot").addEventListener("click", () => command("fault/repair_robot", robotArg()));
$("close-drop").addEventListener("click", () => command("fault/close_drop", dropArg()));
$("open-drop").addEventListener("click", () => command("fault/open_drop", dropArg()));
$("move-task").addEventListener("change", refreshMoveTask);
$("move-task-btn").addEventListener("click", () => command("fault/move_task",
  { task: Number($("move-task").value), robot: Number($("move-robot").value) }));

// Cells typed as "x,y x,y" (the keyboard's way to block or unblock them); null with a message if malformed.
function typedCells() {
  const text = $("cells-text").value.trim(), cells = [];
  for (const part of text.split(/[\s;]+/).filter(Boolean)) {
    const m = /^\(?(\d+)\s*,\s*(\d+)\)?$/.exec(part);
    if (!m) { say(`cells: "${part}" is not x,y (e.g. 12,8 12,9)`, false); return null; }
    cells.push([Number(m[1]), Number(m[2])]);
  }
  if (!cells.length) { say("cells: type cells as x,y pairs (e.g. 12,8 12,9)", false); return null; }
  return cells;
}
for (const [id, name] of [["block-cells", "fault/block_cells"], ["unblock-cells", "fault/unblock_cells"]]) {
  $(id).addEventListener("click", () => { const cells = typedCells(); if (cells) command(name, { cells }); });
}

function cellAt(ev) {
  const r = $("map").getBoundingClientRect();
  return [Math.floor((ev.clientX - r.left) / cell), Math.floor((ev.clientY - r.top) / cell)];
}
function freeCell([x, y]) { return S.map && y >= 0 && y < S.map.height && x >= 0 && x < S.map.width && S.map.rows[y][x] === "."; }
$("map").addEventListener("mousedown", (ev) => {
  const mode = document.querySelector("input[name=drag]:checked").value;
  const c = cellAt(ev);
  if (mode === "none") {  // a click on a robot selects it for break/repair
    const hit = S.robots.find((r) => r.x === c[0] && r.y === c[1]);
    if (hit) $("fault-robot").value = String(hit.id);
    return;
  }
  ev.preventDefault();  // a drag paints cells, it does not select text
  S.drag = { mode, cells: freeCell(c) ? [c] : [] };
});
$("map").addEventListener("mousemove", (ev) => {
  if (!S.drag) return;
  const c = cellAt(ev);
  if (freeCell(c) && !S.drag.cells.some(([x, y]) => x === c[0] && y === c[1])) S.drag.cells.push(c);
});
window.addEventListener("mouseup", () => {
  const d = S.drag;
  S.drag = null;
  if (d && d.cells.length) command(d.mode === "block" ? "fault/block_cells" : "fault/unblock_cells", { cells: d.cells });
});

// ---------------------------------------------------------------- drop points
// One panel per drop point, made once; each update changes its texts and its queue's rows (one per waiting robot,
// kept while the robot waits), so a focused "serve next" button or a half-typed order survives. The panel has a
// fixed height (the queue scrolls inside it): nothing below it moves as queues grow and shrink.
function makeDropPanel(d) {
  const id = (s) => `drop-${d.id}-${s}`;
  const pinIn = el("input", { id: id("pin-robot"), size: "4", placeholder: "M#", "data-testid": id("pin-robot") });
  const orderIn = el("input", { id: id("order"), size: "7", placeholder: "e.g. 5,1,2", "data-testid": id("order") });
  const nIn = el("input", { id: id("order-k"), size: "2", placeholder: "K", "data-testid": id("order-k"),
    inputmode: "numeric" });
  const pinForm = el("form", { class: "row" }, el("label", { for: id("pin-robot") }, "serve robot "), pinIn, " ",
    el("button", { type: "submit" }, "next"));
  onSubmit(pinForm, () => {
    const r = parseInt(String(pinIn.value).trim().replace(/^M/i, ""), 10) - 1, n = S.map ? S.map.robots.length : 0;
    if (!Number.isInteger(r)) say("robot: a number like 7 or M7", false);
    else if (n && (r < 0 || r >= n)) say(`no robot M${r + 1} (M1–M${n})`, false);
    else command("override/pin", { drop: d.id, robot: r });
  });
  const orderForm = el("form", { class: "row" }, el("label", { for: id("order") }, "order "), orderIn,
    el("label", { for: id("order-k") }, " for "), nIn, " services ", el("button", { type: "submit" }, "set"), " ",
    el("button", { type: "button", onclick: () => command("override/clear", { drop: d.id }) }, "clear"));
  onSubmit(orderForm, () => {
    const kappa = String(orderIn.value).split(/[ ,≻>]+/).filter(Boolean).map((g) => parseInt(g.replace(/^\D+/, ""), 10) - 1);
    const k = parseInt(nIn.value, 10);
    command("override/set_order", { drop: d.id, kappa, services: Number.isInteger(k) ? k : 0 });
  });
  const kappa = el("small"), serving = el("div", { class: "serving idle" }), pending = el("span", { "data-testid": id("pending") });
  const rows = el("tbody");
  const panel = el("section", { class: "panel drop", id: `drop-${d.id}`, "aria-label": `drop point ${d.name}` },
    el("h2", {}, `${d.name} `, kappa), serving, el("div", { class: "pending" }, "pending: ", pending),
    el("div", { class: "queue-box" }, el("table", { class: "queue", "data-testid": id("queue") },
      el("thead", {}, el("tr", {}, el("th", {}, "waiting"), el("th", {}, "group"), el("th", {}, "waited"),
        el("th", {}, el("span", { class: "sr" }, "serve")))), rows)),
    pinForm, orderForm);
  panel.parts = { kappa, serving, pending, rows };
  return panel;
}

function makeQueueRow(d, w) {
  const dot = el("i", { class: "dot" }), name = el("span"), group = el("td"), waited = el("td");
  const tr = el("tr", {}, el("td", {}, dot, name), group, waited,
    el("td", {}, el("button", { class: "pin", "data-drop": d.id, "data-robot": w.robot,
      "aria-label": `serve next: M${w.robot + 1} at ${d.name}`,
      onclick: () => command("override/pin", { drop: d.id, robot: w.robot }) }, "serve next")));
  tr.parts = { dot, name, group, waited };
  return tr;
}

function updateDropPanel(panel, d) {
  const p = panel.parts;
  setText(p.kappa, `κ: ${d.kappa ? d.kappa.map(gname).join(" ≻ ") : "–"}`);
  const pend = d.pending || { pins: [], order: null };
  setText(p.pending, [
    ...pend.pins.map((r) => `pin M${r + 1}`),
    ...(pend.order ? [`order ${pend.order.kappa.map(gname).join(" ≻ ")} (${pend.order.remaining ?? "until cleared"})`] : []),
  ].join(", ") || "none");
  const sv = d.serving;
  if (sv) {
    if (!p.bar) {
      p.bar = el("progress", { max: "1", "data-testid": `drop-${d.id}-progress`, "aria-label": `${d.name} transfer` });
      p.svText = document.createTextNode("");
      p.pct = document.createTextNode("");
    }
    if (p.serving.firstChild !== p.svText) p.serving.replaceChildren(p.svText, p.bar, p.pct);
    setClass(p.serving, "serving");
    p.svText.data = `${d.down ? "down · " : ""}transfer: M${sv.robot + 1} (${gname(sv.group)}) task ${sv.task} `;
    if (p.bar.value !== sv.progress) p.bar.value = sv.progress;
    p.pct.data = ` ${Math.round(sv.progress * 100)}%`;
  } else {
    setClass(p.serving, "serving idle");
    setText(p.serving, d.down ? "drop point down" : "fixed-base robot idle");
  }
  keyed(p.rows, d.queue, (w) => w.robot, (w) => makeQueueRow(d, w), (tr, w) => {
    setAttr(tr.parts.dot, "style", `background:${colour(w.group)}`);
    setText(tr.parts.name, `M${w.robot + 1}`);
    setText(tr.parts.group, gname(w.group));
    setText(tr.parts.waited, fmt(w.waited_s, 0) + " s");
  });
}

function onDrops(msg) {
  S.drops = msg;
  keyed($("drops"), msg.drops, (d) => d.id, makeDropPanel, updateDropPanel);
}

// ---------------------------------------------------------------- scheduler, metrics, overrides
function onScheduler(s) {
  S.scheduler = s;
  setText($("sched-name"), s.name);
  const tab = $("estimates");
  if (!tab.tHead) {
    tab.append(el("thead", {}, el("tr", {}, el("th", {}, "group"),
      el("th", { title: "the bandit's per-group posterior mean α/(α+β); not normalised, need not sum to 1" },
        "posterior mean (not normalised)"), el("th", { id: "true-p-head" }), el("th", {}, "rank in κ"))), el("tbody"));
  }
  setText($("true-p-head"), s.hidden ? "true p (hidden)" : "true p");
  const n = (S.map ? S.map.groups.length : (s.estimates || s.true_p || []).length);
  const groups = Array.from({ length: n }, (_, g) => g);
  keyed(tab.tBodies[0], groups, (g) => g, (g) => {
    const est = el("td"), tru = el("td"), rank = el("td");
    const tr = el("tr", {}, el("td", {}, el("i", { class: "dot", style: `background:${colour(g)}` }), gname(g)), est, tru, rank);
    tr.parts = { est, tru, rank, estBar: bar(), truBar: bar(), estTxt: document.createTextNode(""), truTxt: document.createTextNode("") };
    est.append(tr.parts.estBar, tr.parts.estTxt);
    return tr;
  }, (tr, g) => {
    const p = tr.parts, est = s.estimates ? s.estimates[g] : null, tru = s.true_p ? s.true_p[g] : null;
    setBar(p.estBar, est, "#555");
    p.estTxt.data = fmt(est, 3);
    if (s.hidden) { setClass(p.tru, "hidden-truth"); setText(p.tru, "hidden"); }
    else {
      setClass(p.tru, "");
      if (p.tru.firstChild !== p.truBar) p.tru.replaceChildren(p.truBar, p.truTxt);
      setBar(p.truBar, tru, "#2a2");
      p.truTxt.data = fmt(tru, 2);
    }
    const rank = s.kappa ? s.kappa.indexOf(g) + 1 : null;
    setText(p.rank, rank || "–");
  });
}
function bar() { return el("span", { class: "bar" }); }
function setBar(e, v, c) {
  const w = v === null || v === undefined ? 0 : Math.round(Math.max(0, Math.min(1, v)) * 60);
  setAttr(e, "style", `width:${w}px;background:${c}`);
}

const METRIC_ROWS = ["tasks done", "mean completion", "mean waiting", "Σ DAPI", "waiting now", "throughput",
  "collisions", "lag", "saved"];
function onMetrics(m) {
  S.metrics = m;
  setText($("simtime"), Math.floor(m.t));
  setText($("status"), m.status + (m.error ? `: ${m.error}` : ""));
  setClass($("status"), m.status);
  if (document.activeElement !== $("speed")) {
    const v = String(sliderFromSpeed(m.speed));
    if ($("speed").value !== v) $("speed").value = v;
    setText($("speed-val"), `${m.speed}×`);
  }
  const vals = [`${m.tasks_done} / ${m.tasks} (released ${m.released})`, `${fmt(m.mean_completion_s)} s`,
    `${fmt(m.mean_waiting_s)} s`, `${fmt(m.dapi)} s`, m.waiting_now, `${fmt(m.throughput_per_h)} /h`, m.collisions,
    `${fmt(m.lag_s)} s`, m.saved_to || "–"];
  keyed($("metrics"), METRIC_ROWS.map((k, i) => [k, vals[i]]), ([k]) => k,
    ([k]) => el("tr", {}, el("th", { scope: "row" }, k), el("td")), (tr, [, v]) => setText(tr.cells[1], v));
  const h = m.history ? m.history.rows : [];
  chart("chart-done", h, 1); chart("chart-comp", h, 2); chart("chart-wait", h, 3); chart("chart-dapi", h, 4);
}

function chart(id, rows, col) {
  const cv = $(id), ctx = cv.getContext("2d"), W = cv.width, H = cv.height;
  ctx.clearRect(0, 0, W, H);
  ctx.strokeStyle = "#ccc";
  ctx.strokeRect(0.5, 0.5, W - 1, H - 1);
  if (rows.length < 2) return;
  const t0 = rows[0][0], t1 = rows[rows.length - 1][0] || 1;
  let lo = Infinity, hi = -Infinity;
  for (const r of rows) { lo = Math.min(lo, r[col]); hi = Math.max(hi, r[col]); }
  if (hi === lo) hi = lo + 1;
  ctx.beginPath();
  rows.forEach((r, i) => {
    const x = 2 + ((r[0] - t0) / Math.max(1e-9, t1 - t0)) * (W - 4), y = H - 2 - ((r[col] - lo) / (hi - lo)) * (H - 14);
    if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
  });
  ctx.strokeStyle = "#1f77b4";
  ctx.lineWidth = 1.5;
  ctx.stroke();
  ctx.fillStyle = "#333";
  ctx.font = "10px sans-serif";
  ctx.textAlign = "right";
  ctx.fillText(fmt(rows[rows.length - 1][col], col === 1 ? 0 : 1), W - 3, 10);
}

function onOverrides(o) {
  S.overrides = o;
  // the message carries the latest entries only: an entry's key is its place in the whole log
  const a0 = o.applied_total - o.applied.length, s0 = o.assigned_total - (o.assigned || []).length;
  const applied = o.applied.map((e, i) => ["a" + (a0 + i), e]).slice(-12).reverse();
  const assigned = (o.assigned || []).map((e, i) => ["s" + (s0 + i), e]).slice(-6).reverse();  // hand assignments
  keyed($("override-log"), [...assigned, ...applied], ([k]) => k, () => el("li"), (li, [k, e]) => {
    setClass(li, e.overrode ? "overrode" : "");
    setText(li, k[0] === "s"
      ? `t=${e.t} ${e.who}: task ${e.task} → M${e.robot + 1}` +
        (e.overrode ? ` (allocator chose M${e.base_robot + 1})` : " (same as the allocator)")
      : `t=${e.t} ${e.who}: ${e.what} at D${e.drop + 1} → served M${e.robot + 1}` +
        (e.overrode ? ` (scheduler would have served M${e.base_robot + 1})` : " (same as the scheduler)"));
  });
  // the totals count them all (the saved run lists every one)
  setText($("override-summary"), `${o.applied_total} applied · ${o.assigned_total} assigned · ` +
    `${o.commands_total} commands`);
  // tasks held for the operator: choose one to fill the task field (links kept while the task is held)
  keyed($("held-tasks"), o.held || [], (k) => k, (k) => el("a", { href: "#", "data-task": k,
    "aria-label": `task ${k}: put in the assign field` }), (a, k) => setText(a, String(k)));
}

$("held-tasks").addEventListener("click", (ev) => {
  const a = ev.target.closest("a[data-task]");
  if (!a) return;
  ev.preventDefault();
  $("assign-task").value = a.dataset.task;
  $("assign-robot").focus();
});

function assign() {
  const k = parseInt(String($("assign-task").value).trim(), 10);
  const r = parseInt(String($("assign-robot").value).trim().replace(/^M/i, ""), 10) - 1;
  if (!Number.isInteger(k) || !Number.isInteger(r)) say("assign: a task id and a robot like 7 or M7", false);
  else command("override/assign", { task: k, robot: r });
}
$("assign-btn").addEventListener("click", assign);
for (const id of ["assign-task", "assign-robot"]) $(id).addEventListener("keydown", (ev) => { if (ev.key === "Enter") assign(); });
$("hold-btn").addEventListener("click", () => command("override/hold_arrivals", { seconds: Number($("hold-s").value) }));
$("hold-s").addEventListener("keydown", (ev) => { if (ev.key === "Enter") $("hold-btn").click(); });
$("cells-text").addEventListener("keydown", (ev) => { if (ev.key === "Enter") $("block-cells").click(); });

// ---------------------------------------------------------------- wiring
// The operator token comes in the URL fragment (supervisor.html#token=…), which the browser never sends to the
// server, so it stays out of access logs; a ?token=… query still works (the server redacts it from its log).
// Either way it is taken off the address bar at once, so it is not bookmarked or shared with the link.
function tokenFromUrl() {
  const hash = new URLSearchParams(location.hash.slice(1));
  const query = new URLSearchParams(location.search);
  const token = hash.get("token") || query.get("token");
  if (hash.has("token") || query.has("token")) {
    hash.delete("token");
    query.delete("token");
    const q = query.toString(), h = hash.toString();
    history.replaceState(null, "", location.pathname + (q ? `?${q}` : "") + (h ? `#${h}` : ""));
  }
  return token;
}

async function main() {
  const params = new URLSearchParams(location.search);
  const token = tokenFromUrl();
  if (token) $("token").value = token;
  try {
    S.ros = await Rosbridge.connect(params.get("ws") || Rosbridge.defaultUrl());
  } catch (e) {
    $("conn").textContent = e.message;
    $("conn").className = "badge err";
    return;
  }
  $("conn").textContent = "connected";
  $("conn").className = "badge ok";
  S.ros.onclose = () => { $("conn").textContent = "disconnected"; $("conn").className = "badge err"; };
  S.ros.subscribe(`${P}/map`, (m) => onMap(Msgs.map(m)), "mrsched_msgs/WarehouseMap");
  S.ros.subscribe(`${P}/robots`, (m) => onRobots(Msgs.robots(m)), "mrsched_msgs/FleetState");
  S.ros.subscribe(`${P}/drops`, (m) => onDrops(Msgs.drops(m)), "mrsched_msgs/DropState");
  S.ros.subscribe(`${P}/scheduler`, (m) => onScheduler(Msgs.scheduler(m)), "mrsched_msgs/SchedulerState");
  S.ros.subscribe(`${P}/metrics`, (m) => onMetrics(Msgs.metrics(m)), "mrsched_msgs/RunMetrics");
  S.ros.subscribe(`${P}/overrides`, (m) => onOverrides(Msgs.overrides(m)), "mrsched_msgs/OverrideLog");
  S.ros.subscribe(`${P}/faults`, (m) => onFaults(Msgs.faults(m)), "mrsched_msgs/FaultState");
  requestAnimationFrame(loop);
}
main();
