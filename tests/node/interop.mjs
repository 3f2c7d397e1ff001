// roslib (npm) in Node against `mrsched serve`: a ROS 2 action, a throttled subscription, a CBOR subscription,
// a fragmented message, and the message definitions of /rosapi/topics_and_raw_types parsed by @foxglove/rosmsg.
// Usage: node interop.mjs ws://127.0.0.1:PORT/ [SECTION,...]  -> one JSON report on the last line of stdout.
// Sections: action, throttle, cbor, fragments, definitions (default: all).
import { Ros, Topic, Service, Action } from "roslib";
import { parse } from "@foxglove/rosmsg";
import WebSocket from "ws";

const url = process.argv[2];
const sections = new Set((process.argv[3] || "action,throttle,cbor,fragments,definitions").split(","));
const report = {};
const fail = (what) => { console.log(JSON.stringify({ ...report, error: String(what) })); process.exit(1); };
setTimeout(() => fail("timed out"), 90000).unref();
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const connect = () => new Promise((resolve, reject) => {
  const ros = new Ros({ url });
  ros.on("connection", () => resolve(ros));
  ros.on("error", (e) => reject(new Error(`connection error: ${e?.message || e}`)));
});
const call = (ros, name, type, args) => new Promise((resolve, reject) => {
  new Service({ ros, name, serviceType: type }).callService(args, resolve, (e) => reject(new Error(e)));
});

try {
  const a = await connect();
  const b = await connect();

  // 1. the /mrsched/run action: feedback while it runs, the summary as its result
  if (sections.has("action")) {
    const action = new Action({ ros: a, name: "/mrsched/run", actionType: "mrsched_msgs/action/Run" });
    const feedback = [];
    report.action = await new Promise((resolve, reject) => {
      action.sendGoal({ scenario: "paper", planner: "astar", scheduler: "rm", tasks: 12, seed: 4 },
        resolve, (f) => feedback.push(f), (e) => reject(new Error(e)));
    });
    report.action_feedback = feedback;
  }

  // 2. a throttled subscription: B publishes every 20 ms for 1.5 s, A asked for one message per 100 ms
  if (sections.has("throttle")) {
    const arrivals = [];
    const throttled = new Topic({ ros: a, name: "/interop/tick", messageType: "std_msgs/UInt32", throttle_rate: 100 });
    throttled.subscribe((m) => arrivals.push([Date.now(), m.data]));
    const tick = new Topic({ ros: b, name: "/interop/tick", messageType: "std_msgs/UInt32" });
    tick.advertise();
    await sleep(200);
    const t0 = Date.now();
    let n = 0;
    while (Date.now() - t0 < 1500) { tick.publish({ data: n++ }); await sleep(20); }
    await sleep(400);
    report.throttle = { sent: n, published_ms: Date.now() - t0 - 400, arrivals };
  }

  // 3. a CBOR subscription: the message decodes to exactly what was published
  if (sections.has("cbor")) {
    const sent = { data: "héllo ✓", values: [1.5, -2.25, 1e-9, 12345678.125], count: 2 ** 40, ok: true };
    const cborGot = [];
    new Topic({ ros: a, name: "/interop/cbor", messageType: "mrsched_msgs/Interop", compression: "cbor" })
      .subscribe((m) => cborGot.push(m));
    const cborPub = new Topic({ ros: b, name: "/interop/cbor", messageType: "mrsched_msgs/Interop" });
    cborPub.advertise();
    await sleep(200);
    cborPub.publish(sent);
    await sleep(300);
    report.cbor = { sent, got: cborGot };
  }

  // 4. a fragmented message: roslib reassembles it; a raw socket sees the fragment ops
  if (sections.has("fragments")) {
    const big = { data: "x".repeat(5000) + "end" };
    const bigGot = [];
    a.on("/interop/big", (m) => bigGot.push(m.msg));
    a.callOnConnection({ op: "subscribe", topic: "/interop/big", type: "std_msgs/String", fragment_size: 700 });
    const raw = new WebSocket(url);
    const rawFrames = [];
    await new Promise((r) => raw.on("open", r));
    raw.on("message", (d) => rawFrames.push(JSON.parse(String(d))));
    raw.send(JSON.stringify({ op: "subscribe", topic: "/interop/big", fragment_size: 700 }));
    const bigPub = new Topic({ ros: b, name: "/interop/big", messageType: "std_msgs/String" });
    bigPub.advertise();
    await sleep(300);
    bigPub.publish(big);
    await sleep(400);
    raw.close();
    report.fragments = {
      equal: bigGot.length === 1 && JSON.stringify(bigGot[0]) === JSON.stringify(big),
      raw_ops: rawFrames.map((f) => f.op), raw_sizes: rawFrames.map((f) => (f.data || "").length),
    };
  }

  // 5. every type of /rosapi/topics_and_raw_types parses with @foxglove/rosmsg (ROS 2 syntax), and a
  //    message received on each topic has exactly the fields of its definition, at every depth
  if (sections.has("definitions")) {
    const raw_types = await call(a, "/rosapi/topics_and_raw_types", "rosapi/TopicsAndRawTypes", {});
    report.raw_types = raw_types;
    report.definitions = {};
    const parsed = {};
    for (let i = 0; i < raw_types.topics.length; i++) {
      const topic = raw_types.topics[i], type = raw_types.types[i], text = raw_types.typedefs_full_text[i];
      const entry = { type, parsed: false };
      try {
        const defs = parse(text, { ros2: true });
        entry.parsed = true;
        entry.fields = defs[0].definitions.filter((d) => !d.isConstant).map((d) => d.name);
        entry.types = defs.map((d) => d.name || "(root)");
        parsed[topic] = defs;
      } catch (e) { entry.error = String(e.message || e); }
      report.definitions[topic] = entry;
    }
    // the fields a message has that its definition lacks, and those it lacks ("path: extra x" / "path: missing y")
    const mismatches = (msg, def, defs, path, out) => {
      const fields = def.definitions.filter((d) => !d.isConstant);
      const want = new Set(fields.map((f) => f.name));
      for (const k of Object.keys(msg)) if (!want.has(k)) out.push(`${path}: extra ${k}`);
      for (const f of fields) {
        if (!(f.name in msg)) { out.push(`${path}: missing ${f.name}`); continue; }
        if (!f.isComplex) continue;
        const norm = (n) => (n || "").replace("/msg/", "/");
        const sub = defs.find((d) => norm(d.name) === norm(f.type))
          || defs.find((d) => !f.type.includes("/") && norm(d.name).endsWith("/" + f.type));
        if (!sub) { out.push(`${path}.${f.name}: no definition of ${f.type}`); continue; }
        const values = f.isArray ? msg[f.name] : [msg[f.name]];
        values.slice(0, 50).forEach((v, i) => mismatches(v, sub, defs, `${path}.${f.name}${f.isArray ? `[${i}]` : ""}`, out));
      }
      return out;
    };
    const samples = {};
    for (let i = 0; i < raw_types.topics.length; i++) {
      const topic = raw_types.topics[i];
      if (topic === "/rosout" || !(topic in parsed)) continue;
      const t = new Topic({ ros: a, name: topic, messageType: raw_types.types[i] });
      t.subscribe((m) => {
        if (topic in samples) return;
        samples[topic] = { keys: Object.keys(m), mismatches: mismatches(m, parsed[topic][0], parsed[topic], topic, []) };
      });
    }
    await sleep(1500);
    report.samples = samples;
  }

  a.close(); b.close();
  console.log(JSON.stringify(report));
  process.exit(0);
} catch (e) { fail(e?.message || e); }
