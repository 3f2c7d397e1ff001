// Participant page: join with a key, play the sessions in order. Talks to the server only via rosbridge.
"use strict";
const $ = (id) => document.getElementById(id);
let ros = null, key = null, current = null, state = null;

function showError(e) { $("error").textContent = e ? String(e.message || e) : ""; }

async function join() {
  key = $("key").value.trim();
  if (!key) return;
  showError("");
  try {
    if (!ros) {
      ros = await Rosbridge.connect();
      ros.onclose = () => showError("connection to the server lost; reload the page");
    }
    const info = await ros.call("/study/join", { key });
    $("login").hidden = true;
    $("info").textContent = `Participant ${info.label}`;
    renderSessions(info);
  } catch (e) { showError(e); }
}

function renderSessions(info) {
  const box = $("sessions");
  box.innerHTML = "";
  info.sessions.forEach((s, i) => {
    const line = document.createElement("div");
    const done = s.trials_done >= s.trials;
    line.textContent = `Session ${i + 1} of ${info.sessions.length} (case ${s.case}): ` +
      (done ? "complete" : `${s.trials_done} of ${s.trials} trials`);
    if (!done && s.session === info.next_session) {
      const b = document.createElement("button");
      b.textContent = s.trials_done ? "Resume" : "Start";
      b.id = "start";
      b.onclick = () => start(s.session);
      line.appendChild(b);
    }
    box.appendChild(line);
  });
  if (info.next_session === null) $("info").textContent += " — all sessions complete. Thank you!";
}

async function start(sid) {
  showError("");
  try {
    if (current) ros.unsubscribe(current.topic);
    current = await ros.call("/study/start", { key, session: sid });
    state = null;
    $("sessions").innerHTML = "";
    $("play").hidden = false;
    $("next").hidden = true;
    $("agent-legend").hidden = current.case !== 2;
    makeButtons();
    ros.subscribe(current.topic, (msg) => { state = msg; render(); }, "mrsched_msgs/StudyState");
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
  const busy = state.busy || state.done;
  setButtons(!busy);
  let s = `Completed ${state.trials_done} of ${state.trials} trials — your total reward ` +
    state.total_reward.toFixed(1);
  if (state.busy) s += ` — trial ${state.trials_done + 1}: robot on its way…`;
  if (state.done) s += " — session complete";
  $("status").textContent = s;
  $("status").dataset.trialsDone = state.trials_done;
  $("next").hidden = !state.done;
  draw();
}

function draw() {
  const cv = $("scene"), ctx = cv.getContext("2d");
  const sc = current.scene, rows = sc.map.length, cols = sc.map[0].length;
  const cs = Math.floor(Math.min(cv.width / cols, (cv.height - 10) / rows));
  const ox = (cv.width - cs * cols) / 2, oy = 10;
  const cx = (c) => ox + c * cs + cs / 2, cy = (r) => oy + r * cs + cs / 2;
  ctx.clearRect(0, 0, cv.width, cv.height);
  for (let r = 0; r < rows; r++) for (let c = 0; c < cols; c++) {
    ctx.fillStyle = sc.map[r][c] === "@" ? "#555b66" : "#1a1f26";
    ctx.fillRect(ox + c * cs, oy + r * cs, cs - 1, cs - 1);
  }
  ctx.fillStyle = "#3d6fb6";
  ctx.fillRect(ox + sc.base.col * cs, oy + sc.base.row * cs, cs - 1, cs - 1);
  ctx.fillStyle = "#fff"; ctx.font = `${Math.floor(cs * 0.4)}px sans-serif`; ctx.textAlign = "center";
  ctx.fillText("base", cx(sc.base.col), cy(sc.base.row) + cs * 0.15);
  for (const st of sc.stations) {
    ctx.fillStyle = "#8a5cc7";
    ctx.beginPath(); ctx.arc(cx(st.col), cy(st.row), cs * 0.45, 0, 2 * Math.PI); ctx.fill();
    ctx.fillStyle = "#fff"; ctx.font = `bold ${Math.floor(cs * 0.5)}px sans-serif`;
    ctx.fillText(st.name, cx(st.col), cy(st.row) + cs * 0.18);
    const shown = state && state.shown[st.index];
    ctx.font = `bold ${Math.floor(cs * 0.45)}px sans-serif`;
    if (shown && shown.user !== null) {
      ctx.fillStyle = "#46e06a"; ctx.fillText(shown.user.toFixed(1), cx(st.col) - cs * 0.5, cy(st.row) - cs * 0.65);
    }
    if (shown && shown.agent !== null) {
      ctx.fillStyle = "#ffd33d"; ctx.fillText(shown.agent.toFixed(1), cx(st.col) + cs * 0.6, cy(st.row) - cs * 0.65);
    }
  }
  for (const rb of (state ? state.robots : [])) {
    ctx.fillStyle = rb.id === "user" ? "#46e06a" : "#ffd33d";
    // robots sit at the lower edge of their cell, side by side, so station letters stay readable
    const dx = rb.id === "user" ? -cs * 0.2 : cs * 0.2;
    ctx.fillRect(cx(rb.col) - cs * 0.17 + dx, cy(rb.row) + cs * 0.12, cs * 0.34, cs * 0.34);
  }
}

$("join").onclick = join;
$("key").addEventListener("keydown", (e) => { if (e.key === "Enter") join(); });
$("next").onclick = async () => {
  $("play").hidden = true;
  try { renderSessions(await ros.call("/study/join", { key })); } catch (e) { showError(e); }
};
const fromUrl = new URLSearchParams(location.search).get("key");
if (fromUrl) { $("key").value = fromUrl; join(); }
