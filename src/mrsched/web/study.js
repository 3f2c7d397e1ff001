// Participant page (2-D): join with a key, then walk the protocol's steps (docs/study.md): consent,
// demographics, practice, each case with its instructions and questionnaires, SUS. Talks to the server only
// via rosbridge. Cells on the wire are [x, y].
"use strict";
const $ = (id) => document.getElementById(id);
let ros = null, key = null, info = null, step = null, current = null, state = null;
const SECTIONS = ["consent", "demographics", "instructions", "play", "questionnaire", "finished", "declined"];
const CONDITION = { 0: "practice", 1: "your robot alone", 2: "with the autonomous agent", 3: "no robots" };

function showError(e) { $("error").textContent = e ? String(e.message || e) : ""; }
function show(id) { for (const s of SECTIONS) $(s).hidden = s !== id; }

function setProgress() {
  if (!info) return;
  const parts = [`Participant ${info.label}`];
  const n = info.steps.length, done = info.steps.filter((s) => s.done).length;
  if (step && step.kind === "session") {
    parts.push(step.practice ? "Practice" : `Case ${caseIndex(step)} of ${info.cases}`);
    const t = state && state.session === step.session
      ? Math.min(state.trials_done + (state.done ? 0 : 1), state.trials) : null;
    if (t !== null) parts.push(`trial ${t} of ${step.trials}`);
  } else if (step) parts.push(step.title);
  parts.push(`step ${Math.min(done + 1, n)} of ${n}`);
  $("progress").textContent = parts.join(" · ");
}

function caseIndex(st) {
  const s = info.sessions.find((x) => x.session === st.session);
  return s ? s.case_index : "?";
}

async function join() {
  key = $("key").value.trim();
  if (!key) return;
  showError("");
  try {
    if (!ros) {
      ros = await Rosbridge.connect();
      ros.onclose = () => showError("connection to the server lost; reload the page");
    }
    await refresh();
    $("login").hidden = true;
  } catch (e) { showError(e); }
}

async function refresh() {
  info = await ros.call("/study/join", { key });
  step = info.next_step === null ? null : info.steps[info.next_step];
  state = null;
  setProgress();
  document.body.dataset.step = step ? String(step.index) : "done";  // for tests and screen readers' logs
  if (!step) { show("finished"); $("progress").textContent = `Participant ${info.label} · complete`; return; }
  if (step.kind === "consent") return showConsent();
  if (step.kind === "demographics") return showDemographics();
  if (step.kind === "session") return showInstructions();
  return showQuestionnaire();
}

function showConsent() {
  $("consent-text").textContent = info.consent_text;
  show("consent");
}

function showDemographics() {
  const form = $("demo-form");
  form.innerHTML = "";
  for (const f of info.demographics_form) {
    const lab = document.createElement("label");
    lab.textContent = f.label + " ";
    const sel = document.createElement("select");
    sel.id = `demo-${f.field}`;
    sel.name = f.field;
    sel.appendChild(new Option("— choose —", ""));
    for (const o of f.options) sel.appendChild(new Option(o, o));
    lab.appendChild(sel);
    form.appendChild(lab);
  }
  show("demographics");
}

async function submitDemographics() {
  showError("");
  const args = { key };
  for (const f of info.demographics_form) {
    const v = $(`demo-${f.field}`).value;
    if (!v) return showError(`please answer: ${f.label}`);
    args[f.field] = v;
  }
  try { await ros.call("/study/demographics", args); await refresh(); } catch (e) { showError(e); }
}

function showInstructions() {
  $("instructions-title").textContent = step.practice ? "Practice" : `Case ${caseIndex(step)} of ${info.cases}`;
  $("instructions-text").textContent = step.instructions;
  const s = info.sessions.find((x) => x.session === step.session);
  $("start").textContent = s && s.trials_done ? "Resume" : "Start";
  show("instructions");
}

async function start() {
  showError("");
  try {
    if (current) ros.unsubscribe(current.topic);
    current = await ros.call("/study/start", { key, session: step.session });
    state = null;
    show("play");
    $("next").hidden = true;
    $("agent-legend").hidden = current.case !== 2;
    $("play-head").textContent = `${current.label} · session ${current.session} · ${CONDITION[current.case]}`;
    $("done-note").hidden = true;
    makeButtons();
    fitScene();
    ros.subscribe(current.topic, (msg) => { state = Msgs.study(msg); render(); }, "mrsched_msgs/StudyState");
    draw();
  } catch (e) { showError(e); }
}

function makeButtons() {
  const box = $("buttons");
  box.innerHTML = "";
  current.scene.stations.forEach((st) => {
    const b = document.createElement("button");
    b.id = `station-${st.index}`;
    b.textContent = `Station ${st.name}`;
    b.onclick = () => press(st.index);
    box.appendChild(b);
  });
}

async function press(i) {
  showError("");
  setButtons(false);
  try {
    await ros.call("/study/press", { key, session: current.session, station: i });
  } catch (e) { showError(e); render(); }
}

function setButtons(on) {
  for (const b of $("buttons").querySelectorAll("button")) b.disabled = !on;
}

function render() {
  if (!state || !current || state.session !== current.session) return;
  setButtons(!(state.busy || state.done));
  let s = `Completed ${state.trials_done} of ${state.trials} trials — your total reward ` +
    state.total_reward.toFixed(1);
  if (state.busy) s += ` — trial ${state.trials_done + 1}: on the way…`;
  if (state.done) s += " — session complete";
  $("status").textContent = s;
  $("status").dataset.trialsDone = state.trials_done;
  const ended = state.done && $("next").hidden;
  $("next").hidden = !state.done;
  $("done-note").hidden = !state.done;
  if (ended) {  // the end of the session and the next action, in view and focused
    $("next").scrollIntoView({ block: "nearest" });
    $("next").focus({ preventScroll: true });
  }
  setProgress();
  draw();
}

// The canvas's size: the arena at the largest whole cell size that fits the box's width and, on a wide screen,
// the window's height below it (so the controls beside it stay in view); drawn at the screen's pixel density.
let view = { w: 760, h: 520, dpr: 1, cs: 0 };
function fitScene() {
  if (!current) return;
  const sc = current.scene, rows = sc.map.length, cols = sc.map[0].length, cv = $("scene");
  const boxW = $("scene-box").clientWidth - 2;  // the canvas's 1 px border
  const wide = innerWidth > 800;
  const availH = wide ? innerHeight - $("scene-box").getBoundingClientRect().top - scrollY - 16 : Infinity;
  // 12 px above the top row for the rewards' labels, half a cell below the bottom one for a robot at the base
  const cs = Math.max(8, Math.floor(Math.min(boxW / cols, (Math.max(200, availH) - 12) / (rows + 0.5), 56)));
  const dpr = window.devicePixelRatio || 1;
  view = { w: cols * cs, h: rows * cs + 12 + Math.ceil(cs / 2), dpr, cs };
  cv.style.width = `${view.w}px`;
  cv.style.height = `${view.h}px`;
  cv.width = Math.round(view.w * dpr);
  cv.height = Math.round(view.h * dpr);
  draw();
}
window.addEventListener("resize", fitScene);

// A tap or click on a station (within about a cell of it) sends the robot there, as its button does.
$("scene").addEventListener("click", (ev) => {
  if (!current) return;
  const sc = current.scene, r = $("scene").getBoundingClientRect(), g = geometry();
  const x = ev.clientX - r.left, y = ev.clientY - r.top;
  let best = null, bestD = Infinity;
  for (const st of sc.stations) {
    const d = Math.hypot(x - g.cx(st.cell[0]), y - g.cy(st.cell[1]));
    if (d < bestD) { bestD = d; best = st; }
  }
  const b = best && $(`station-${best.index}`);
  if (b && bestD <= g.cs * 1.1 && !b.disabled) press(best.index);
});

function geometry() {
  const sc = current.scene, rows = sc.map.length, cols = sc.map[0].length;
  const cs = view.cs || Math.floor(Math.min(view.w / cols, (view.h - 12) / (rows + 0.5)));
  const ox = (view.w - cs * cols) / 2, oy = 12;
  return { cs, ox, oy, cx: (x) => ox + x * cs + cs / 2, cy: (y) => oy + y * cs + cs / 2 };
}

function draw() {
  const cv = $("scene"), ctx = cv.getContext("2d");
  const sc = current.scene, rows = sc.map.length, cols = sc.map[0].length;
  const { cs, ox, oy, cx, cy } = geometry();
  ctx.setTransform(view.dpr, 0, 0, view.dpr, 0, 0);
  ctx.clearRect(0, 0, view.w, view.h);
  for (let y = 0; y < rows; y++) for (let x = 0; x < cols; x++) {
    ctx.fillStyle = sc.map[y][x] === "@" ? "#555b66" : "#1a1f26";
    ctx.fillRect(ox + x * cs, oy + y * cs, cs - 1, cs - 1);
  }
  const [bx, by] = sc.base;
  ctx.fillStyle = "#3d6fb6";
  ctx.fillRect(ox + bx * cs, oy + by * cs, cs - 1, cs - 1);
  ctx.fillStyle = "#fff"; ctx.font = `${Math.floor(cs * 0.4)}px sans-serif`; ctx.textAlign = "center";
  ctx.fillText("base", cx(bx), cy(by) + cs * 0.15);
  for (const st of sc.stations) {
    const [x, y] = st.cell;
    ctx.fillStyle = "#8a5cc7";
    ctx.beginPath(); ctx.arc(cx(x), cy(y), cs * 0.45, 0, 2 * Math.PI); ctx.fill();
    ctx.fillStyle = "#fff"; ctx.font = `bold ${Math.floor(cs * 0.5)}px sans-serif`;
    ctx.fillText(st.name, cx(x), cy(y) + cs * 0.18);
    const shown = state && state.shown[st.index];
    ctx.font = `bold ${Math.floor(cs * 0.5)}px sans-serif`;
    if (shown && shown.user !== null) {
      ctx.fillStyle = "#46e06a"; ctx.fillText(shown.user.toFixed(1), cx(x) - cs * 0.55, cy(y) - cs * 0.7);
    }
    if (shown && shown.agent !== null) {
      ctx.fillStyle = "#ffd33d"; ctx.fillText(shown.agent.toFixed(1), cx(x) + cs * 0.65, cy(y) - cs * 0.7);
    }
  }
  for (const rb of (state ? state.robots : [])) {
    // a robot is a disc about a cell wide with a dark rim and a heading notch; the two sit side by side
    const [x, y] = rb.cell;
    const dx = rb.id === "user" ? -cs * 0.36 : cs * 0.36;
    const px = cx(x) + dx, py = cy(y) + cs * 0.5, r = cs * 0.4;
    ctx.fillStyle = rb.id === "user" ? "#46e06a" : "#ffd33d";
    ctx.strokeStyle = "#0b0d10"; ctx.lineWidth = Math.max(2, cs * 0.08);
    ctx.beginPath(); ctx.arc(px, py, r, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    ctx.fillStyle = "#0b0d10"; ctx.font = `bold ${Math.floor(cs * 0.32)}px sans-serif`;
    ctx.fillText(rb.id === "user" ? "you" : "AI", px, py + cs * 0.11);
  }
}

// ---------------------------------------------------------------- questionnaires
let qspec = null;
async function showQuestionnaire() {
  qspec = await ros.call("/study/questionnaire", { key, instrument: step.instrument });
  $("q-title").textContent = qspec.title;
  $("q-instructions").textContent = qspec.instructions;
  const form = $("q-form");
  form.innerHTML = "";
  const { min, max, step: inc } = qspec.scale;
  for (const item of qspec.items) {
    const row = document.createElement("fieldset");
    row.id = `q-${item.id}`;
    const legend = document.createElement("legend");
    legend.textContent = item.text;
    row.appendChild(legend);
    const lo = document.createElement("span"); lo.className = "anchor"; lo.textContent = item.anchors[0];
    row.appendChild(lo);
    for (let v = min; v <= max; v += inc) {
      const lab = document.createElement("label");
      lab.className = "opt";
      const r = document.createElement("input");
      r.type = "radio"; r.name = item.id; r.value = String(v); r.id = `q-${item.id}-${v}`;
      r.setAttribute("aria-label", String(v));  // the tick under it may be blank (a 0–100 scale in steps of 5)
      lab.appendChild(r);
      const tick = document.createElement("span");  // every option has a tick line, labelled or blank
      tick.textContent = max - min <= 10 || v % 25 === 0 ? String(v) : "\u00a0";
      lab.appendChild(tick);
      row.appendChild(lab);
    }
    const hi = document.createElement("span"); hi.className = "anchor"; hi.textContent = item.anchors[1];
    row.appendChild(hi);
    form.appendChild(row);
  }
  form.onchange = () => showError("");
  show("questionnaire");
}

async function submitQuestionnaire() {
  showError("");
  const answers = {};
  for (const item of qspec.items) {
    const r = document.querySelector(`input[name="${item.id}"]:checked`);
    if (!r) return showError(`please answer every item (missing: "${item.text}")`);
    answers[item.id] = Number(r.value);
  }
  try {
    await ros.call("/study/answer", { key, instrument: step.instrument, session: step.session, answers });
    window.scrollTo(0, 0);
    await refresh();
  } catch (e) { showError(e); }
}

$("join").onclick = join;
$("key").addEventListener("keydown", (e) => { if (e.key === "Enter") join(); });
$("agree").onclick = async () => {
  try { await ros.call("/study/consent", { key, agree: true }); await refresh(); } catch (e) { showError(e); }
};
$("disagree").onclick = () => { show("declined"); $("progress").textContent = ""; };
$("demo-submit").onclick = (e) => { e.preventDefault(); submitDemographics(); };
$("start").onclick = start;
$("q-submit").onclick = (e) => { e.preventDefault(); submitQuestionnaire(); };
$("next").onclick = async () => {
  try { if (current) { ros.unsubscribe(current.topic); current = null; } await refresh(); } catch (e) { showError(e); }
};
const fromUrl = new URLSearchParams(location.search).get("key");
if (fromUrl) { $("key").value = fromUrl; join(); }
