// The participant page in 3-D and mixed reality: the same services, state topic and records as the 2-D page
// (study.js), drawn with the project's WebGL renderer (gl/*.js). Station panels are pressed by a mouse click
// on the desktop, or by an XR select event (controller or hand) whose target ray hits the panel (xr.js).
"use strict";
const $ = (id) => document.getElementById(id);
const S = (window.study3d = {
  ros: null, key: null, info: null, current: null, state: null, arena: null, frames: 0, presses: 0,
  ready: false, hover: null, lastMsgAt: 0, msgDur: 0.1,
});

function showError(e) { $("error").textContent = e ? String(e.message || e) : ""; }

const renderer = new Renderer($("view"));
const labels = new Labels(renderer);
const camera = new OrbitCamera($("view"), { target: [0, -0.45, -1.12], pitch: 0.8, distance: 1.3 });
const xr = new XRView(renderer, {
  draw: (view, proj, viewport, eye, rays) => {
    S.hover = null;
    for (const ray of rays) { const h = S.arena && S.arena.pick(ray, { next: showNext() }); if (h) S.hover = h.panel.id; }
    drawScene(view, proj, viewport, eye, rays);
  },
  onSelect: (ray) => select(ray),
  onStart: () => { document.body.classList.add("in-xr"); },
  onEnd: () => { document.body.classList.remove("in-xr"); requestAnimationFrame(desktopFrame); },
});
S.xr = xr;
S.gl = renderer.info();

// ---------------------------------------------------------------- the protocol (as the 2-D page)
async function join() {
  S.key = $("key").value.trim();
  if (!S.key) return;
  showError("");
  try {
    if (!S.ros) {
      S.ros = await Rosbridge.connect();
      S.ros.onclose = () => showError("connection to the server lost; reload the page");
    }
    $("login").hidden = true;
    await advance();
  } catch (e) { showError(e); $("login").hidden = false; }
}

// Fetch the participant's steps and go to the next one: a form (HTML) or a session (3-D).
async function advance() {
  S.info = await S.ros.call("/study/join", { key: S.key });
  $("info").textContent = `Participant ${S.info.label}`;
  const steps = S.info.steps || [], step = steps.find((x) => x.index === S.info.next_step);
  renderSteps(S.info);
  const box = $("form");
  if (!step) { $("info").textContent += " — all sessions complete. Thank you!"; return; }
  if (step.kind === "session") return;  // the Start button in the steps list
  if (xr.session) await xr.end();  // forms are HTML: leave the immersive session for them
  if (step.kind === "consent") await StudyForms.consent(box, S.ros, S.key, S.info);
  else if (step.kind === "demographics") await StudyForms.demographics(box, S.ros, S.key, S.info);
  else if (step.kind === "questionnaire") await StudyForms.questionnaire(box, S.ros, S.key, step);
  else throw new Error(`unknown step ${step.kind}`);
  return advance();
}

function renderSteps(info) {
  const box = $("sessions");
  box.innerHTML = "";
  for (const st of info.steps || []) {
    const line = document.createElement("div");
    line.className = st.done ? "step done" : "step";
    line.textContent = `${st.done ? "✓" : "·"} ${st.title}` +
      (st.kind === "session" ? ` (${st.practice ? "practice" : `case ${st.case}`}, ${st.trials} trials)` : "");
    if (st.index === info.next_step && st.kind === "session") {
      const s = info.sessions.find((x) => x.session === st.session);
      const b = document.createElement("button");
      b.textContent = s && s.trials_done ? "Resume" : "Start";
      b.id = "start";
      b.onclick = () => start(st.session);
      line.append(" ", b);
      if (st.instructions) { const p = document.createElement("p"); p.className = "instructions"; p.textContent = st.instructions; line.append(p); }
    }
    box.appendChild(line);
  }
}

async function start(sid) {
  showError("");
  try {
    if (S.current) S.ros.unsubscribe(S.current.topic);
    S.current = await S.ros.call("/study/start", { key: S.key, session: sid });
    S.state = null;
    S.arena = new StudyArena(renderer, labels, S.current.scene);
    S.arena.setRobots(S.current.robots.map((id) => ({ id, cell: cellXY(S.current.scene.base) })), performance.now() / 1000, 0);
    $("sessions").innerHTML = "";
    $("instructions").textContent = S.current.instructions || "";
    $("next").hidden = true;
    $("agent-legend").hidden = S.current.case !== 2;
    S.ros.subscribe(S.current.topic, (m) => onState(Msgs.study(m)), "mrsched_msgs/StudyState");
    S.ready = true;
  } catch (e) { showError(e); }
}

function onState(msg) {
  if (!S.current || msg.session !== S.current.session) return;
  const now = performance.now() / 1000;
  // ease robots over the measured interval between messages (one cell per message while they move)
  if (S.lastMsgAt) S.msgDur = Math.max(0.02, Math.min(0.6, 0.7 * S.msgDur + 0.3 * (now - S.lastMsgAt)));
  S.lastMsgAt = now;
  S.state = msg;
  S.arena.setRobots(msg.robots, now, S.msgDur);
  let s = `${msg.label || ""} · completed ${msg.trials_done} of ${msg.trials} trials — your total reward ${msg.total_reward.toFixed(1)}`;
  if (msg.busy) s += ` — trial ${msg.trials_done + 1}: robot on its way…`;
  if (msg.done) s += " — session complete";
  $("status").textContent = s;
  $("status").dataset.trialsDone = msg.trials_done;
  const ended = msg.done && $("next").hidden;
  $("next").hidden = !msg.done;
  if (ended && !xr.session) {  // the end of the session and the next action, in view and focused
    $("next").scrollIntoView({ block: "nearest" });
    $("next").focus({ preventScroll: true });
  }
}

const canPress = () => !!(S.state && S.current && !S.state.busy && !S.state.done && !S.pressing);
const showNext = () => !!(S.state && S.state.done);

async function press(i) {
  if (!canPress()) return;
  showError("");
  S.pressing = true;
  try {
    await S.ros.call("/study/press", { key: S.key, session: S.current.session, station: i });
    S.presses++;
  } catch (e) { showError(e); } finally { S.pressing = false; }
}

// After a session: in XR go straight on when the next step is a session, else to the form (outside XR).
async function nextSession() {
  try {
    S.info = await S.ros.call("/study/join", { key: S.key });
    const step = (S.info.steps || []).find((x) => x.index === S.info.next_step);
    if (xr.session && step && step.kind === "session") { await start(step.session); return; }
    if (S.current) S.ros.unsubscribe(S.current.topic);
    S.arena = null; S.state = null; S.current = null; S.ready = false;
    $("next").hidden = true;
    $("instructions").textContent = "";
    await advance();
  } catch (e) { showError(e); }
}

// A ray (mouse or XR target ray) pressed a panel.
function select(ray) {
  const hit = S.arena && S.arena.pick(ray, { next: showNext() });
  S.lastSelect = hit ? hit.panel.id : null;
  if (!hit) return;
  if (hit.panel.id === "next") nextSession();
  else press(hit.panel.id);
}
camera.onClick = (ray) => select(ray);
camera.onHover = (ray) => {
  const h = S.arena && S.arena.pick(ray);
  S.hover = h ? h.panel.id : null;
  $("view").style.cursor = h && canPress() ? "pointer" : "";
};

// ---------------------------------------------------------------- drawing
function statusText() {
  const st = S.state, c = S.current;
  if (!c) return null;
  const err = $("error").textContent;
  if (err) return wrap(`Problem: ${err}`, 70);  // in a headset the page's text is out of sight
  const label = c.label || `Case ${c.case}`;
  if (!st) return label;
  let t = `${label} · trial ${Math.min(st.trials_done + 1, st.trials)} of ${st.trials} · your total ${st.total_reward.toFixed(1)}`;
  if (st.done) t = `${label} complete · your total ${st.total_reward.toFixed(1)}`;
  // the case's instructions before its first trial: on the board in a headset or a wide view (on a narrow one
  // they are in the page above the view, and the board would hide the arena)
  else if (st.trials_done === 0 && !st.busy && c.instructions && (xr.session || !narrowView())) t += "\n" + wrap(c.instructions, wideView() ? 100 : 70);
  else if (st.busy) t += " · robot on its way…";
  return t;
}

function wrap(text, n) {  // break a long text into lines of at most ~n characters for the 3-D board
  const out = [];
  let line = "";
  for (const w of String(text).split(/\s+/)) {
    if (line && line.length + w.length + 1 > n) { out.push(line); line = w; } else line = line ? `${line} ${w}` : w;
  }
  if (line) out.push(line);
  return out.join("\n");
}

function drawScene(view, proj, viewport, eye, rays) {
  if (!S.arena) return;
  const items = S.arena.items(performance.now() / 1000, {
    state: S.state, enabled: canPress(), showNext: showNext(), hover: S.hover,
    status: statusText(), rays, additive: !!(xr.session && xr.session.environmentBlendMode === "additive") });
  renderer.render(items, view, proj, viewport, eye);
  S.frames++;
}

const narrowView = () => $("view").clientWidth < 1.1 * $("view").clientHeight;
const wideView = () => !xr.session && $("view").clientWidth > 1.8 * $("view").clientHeight;  // fewer, longer lines

// The status board's box on the page (CSS pixels) and whether it lies inside the canvas, with a small margin.
function boardRect() {
  const text = statusText();
  if (!S.arena || !text) return null;
  const pts = S.arena.boardCorners(text, camera.eye()).map((p) => camera.project(p));
  const r = $("view").getBoundingClientRect(), m = 4;
  const box = { left: Math.min(...pts.map((p) => p[0])), right: Math.max(...pts.map((p) => p[0])),
    top: Math.min(...pts.map((p) => p[1])), bottom: Math.max(...pts.map((p) => p[1])) };
  box.inside = box.left >= r.left + m && box.right <= r.right - m && box.top >= r.top + m && box.bottom <= r.bottom - m;
  return box;
}
S.boardRect = boardRect;

// Whether the station panels (and the next one, when shown) lie wholly inside the canvas, ends included.
function panelsInView() {
  if (!S.arena) return true;
  const r = $("view").getBoundingClientRect(), L = S.arena.L;
  const panels = showNext() ? [...S.arena.panels, S.arena.nextPanel] : S.arena.panels;
  return panels.every((p) => {
    const half = (p.id === "next" ? L.panelW : L.panelW / 2);
    return [-half, half].every((dx) => {
      const [x, y] = camera.project([p.centre[0] + dx, p.centre[1], p.centre[2]]);
      return x >= r.left && x <= r.right && y >= r.top && y <= r.bottom;
    });
  });
}

// When the board's text or the canvas's size changes and the board is not wholly in view, the board shrinks (to
// 75% at most) until it is; if it or a panel is still out of view, the camera backs off until they are (a zoom by
// the participant is otherwise kept).
let fitted = "", fit = { base: null, got: null };  // the distance before backing off (the participant's), and after
function fitBoard() {
  const cv = $("view"), text = statusText();
  const key = `${cv.width}x${cv.height}|${text}`;
  if (!S.arena || !text || key === fitted) return;
  fitted = key;
  if (fit.got === null || camera.distance !== fit.got) fit.base = camera.distance;  // a zoom of the participant's
  camera.distance = fit.base;  // a shorter text lets the view come back to it
  S.arena.boardScale = 1;
  while (S.arena.boardScale > 0.75 && !boardRect().inside) S.arena.boardScale *= 0.93;
  for (let i = 0; i < 60; i++) {
    const b = boardRect();
    if ((!b || b.inside) && panelsInView()) break;
    camera.distance *= 1.05;
  }
  fit.got = camera.distance;
}

function desktopFrame() {
  if (xr.session) return;  // the XR session's own frame loop draws now
  const cv = $("view"), dpr = window.devicePixelRatio || 1;
  if (innerWidth > 800) {  // a wide window: the view takes the height left below the bars, so nothing scrolls
    const want = `${Math.max(240, Math.floor(innerHeight - cv.getBoundingClientRect().top - scrollY - 8))}px`;
    if (cv.style.height !== want) cv.style.height = want;
  } else if (cv.style.height) cv.style.height = "";
  const w = Math.round(cv.clientWidth * dpr), h = Math.round(cv.clientHeight * dpr);
  if (cv.width !== w || cv.height !== h) { cv.width = w; cv.height = h; }
  fitBoard();
  const gl = renderer.gl;
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  renderer.clear([0, 0, cv.width, cv.height], [0.08, 0.09, 0.11, 1]);
  drawScene(camera.view(), camera.proj(), [0, 0, cv.width, cv.height], camera.eye(), []);
  requestAnimationFrame(desktopFrame);
}

// For tests and the browser console: page position of a world point, and the panels' geometry.
S.project = (p) => camera.project(p);
S.panelInfo = () => S.arena ? [...S.arena.panels, S.arena.nextPanel].map((p) => ({ id: p.id, centre: p.centre, normal: p.normal })) : [];
S.stationInfo = () => S.arena ? S.arena.stations.map((s) => ({ index: s.index, name: s.name, top: s.top,
  centre: [s.model[12], s.model[13], s.model[14]] })) : [];
S.baseInfo = () => S.arena ? S.arena.basePos : null;
S.robotInfo = () => S.arena ? [...S.arena.robots.keys()].map((id) => ({ id, pos: S.arena.robotPos(id, performance.now() / 1000) })) : [];

$("join").onclick = join;
$("key").addEventListener("keydown", (e) => { if (e.key === "Enter") join(); });
$("next").onclick = () => nextSession();
xrButton($("xr"), xr, $("xr-note")).then((mode) => { S.xrMode = mode; });
requestAnimationFrame(desktopFrame);
const fromUrl = new URLSearchParams(location.search).get("key");
if (fromUrl) { $("key").value = fromUrl; join(); }
