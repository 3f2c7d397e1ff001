// The supervisor's warehouse in the 3-D view (and in WebXR): subscribes to the live console's topics (map,
// robots, drops, faults, metrics under /mrsched, or ?prefix=) and draws them with the project's WebGL renderer. Read-only:
// it sends no commands (the supervisor console, supervisor.html, does that).
"use strict";
const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const P = params.get("prefix") || "/mrsched";
const W = (window.warehouse3d = { ros: null, map: null, robots: [], drops: null, faults: null, metrics: null, scene: null,
  frames: 0, messages: 0, lastAt: 0, dur: 0.1 });

const renderer = new Renderer($("view"));
const labels = new Labels(renderer);
const camera = new OrbitCamera($("view"), { target: [0, -0.7, -1.6], pitch: 0.95, distance: 2.3 });
const xr = new XRView(renderer, {
  draw: (view, proj, viewport, eye) => draw(view, proj, viewport, eye),
  onEnd: () => requestAnimationFrame(frame),
});
W.xr = xr;
W.gl = renderer.info();

function draw(view, proj, viewport, eye) {
  if (!W.scene) return;
  renderer.render(W.scene.items(performance.now() / 1000, { names: W.robots.length <= 60 }), view, proj, viewport, eye);
  W.frames++;
}

function frame() {
  if (xr.session) return;
  const cv = $("view"), dpr = window.devicePixelRatio || 1;
  const w = Math.round(cv.clientWidth * dpr), h = Math.round(cv.clientHeight * dpr);
  if (cv.width !== w || cv.height !== h) { cv.width = w; cv.height = h; }
  renderer.gl.bindFramebuffer(renderer.gl.FRAMEBUFFER, null);
  renderer.clear([0, 0, cv.width, cv.height], [0.08, 0.09, 0.11, 1]);
  draw(camera.view(), camera.proj(), [0, 0, cv.width, cv.height], camera.eye());
  requestAnimationFrame(frame);
}

function onMap(m) {
  W.map = m;
  W.scene = new WarehouseScene(renderer, labels, m);
  if (W.drops) W.scene.drops = W.drops;
  if (W.faults) W.scene.faults = W.faults;
  if (W.robots.length) W.scene.setRobots(W.robots, performance.now() / 1000, 0);
  $("run-info").textContent = `${m.scenario} · ${m.robots.length} robots · ${m.tasks} tasks`;
}

function onRobots(msg) {
  const now = performance.now() / 1000;
  if (W.lastAt) W.dur = Math.max(0.03, Math.min(1, 0.8 * W.dur + 0.2 * (now - W.lastAt)));
  W.lastAt = now;
  W.robots = msg.robots;
  W.messages++;
  if (W.scene) W.scene.setRobots(msg.robots, now, W.dur);
}

function onDrops(msg) { W.drops = msg; if (W.scene) W.scene.drops = msg; }
function onFaults(msg) { W.faults = msg; if (W.scene) W.scene.faults = msg; }

function onMetrics(m) {
  W.metrics = m;
  $("simtime").textContent = `t = ${Math.floor(m.t)} s · ${m.status} · ${m.tasks_done} / ${m.tasks} tasks done`;
}

// For tests and the browser console: page positions of a world point, of a cell at h cells' height, of a robot's body
W.project = (p) => camera.project(p);
W.projectCell = (x, y, h) => camera.project(W.scene.world(x, y, h * W.scene.cell));
W.projectRobot = (id) => {
  const p = W.scene.robotPos(id, performance.now() / 1000), s = W.scene.cell;
  return p && camera.project([p[0], p[1] + 0.2 * s, p[2] + 0.3 * s]);  // its top front edge: seen past shelves
};

async function main() {
  xrButton($("xr"), xr, $("xr-note"));
  requestAnimationFrame(frame);
  try {
    W.ros = await Rosbridge.connect(params.get("ws") || Rosbridge.defaultUrl());
  } catch (e) {
    $("conn").textContent = e.message;
    return;
  }
  $("conn").textContent = "connected";
  W.ros.onclose = () => { $("conn").textContent = "disconnected"; };
  W.ros.subscribe(`${P}/map`, (m) => onMap(Msgs.map(m)), "mrsched_msgs/WarehouseMap");
  W.ros.subscribe(`${P}/robots`, (m) => onRobots(Msgs.robots(m)), "mrsched_msgs/FleetState");
  W.ros.subscribe(`${P}/drops`, (m) => onDrops(Msgs.drops(m)), "mrsched_msgs/DropState");
  W.ros.subscribe(`${P}/faults`, (m) => onFaults(Msgs.faults(m)), "mrsched_msgs/FaultState");
  W.ros.subscribe(`${P}/metrics`, (m) => onMetrics(Msgs.metrics(m)), "mrsched_msgs/RunMetrics");
}
main();
