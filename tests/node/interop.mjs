// roslib (npm) in Node against `mrsched serve`: a ROS 2 action, a throttled subscription, a CBOR subscription,
// a fragmented message, and the message definitions of /rosapi/topics_and_raw_types parsed by @foxglove/rosmsg.
// Usage: node interop.mjs ws://127.0.0.1:PORT/ [SECTION,...] [EXTRA_TOPICS_JSON] -> one JSON report on stdout's last line.
// Sections: action, throttle, cbor, fragments, png, status, definitions (default: all).
import { Ros, Topic, Service, Action } from "roslib";
import { parse } from "@foxglove/rosmsg";
import WebSocket from "ws";

const url = process.argv[2];
const sections = new Set((process.argv[3] || "action,throttle,cbor,fragments,png,status,definitions").split(","));
const report = {};
// exit only once the report is written out: a pipe takes large writes asynchronously
const emit = (obj, code) => process.stdout.write(JSON.stringify(obj) + "\n", () => process.exit(code));
const fail = (what) => emit({ ...report, error: String(what) }, 1);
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

  // 5a. a png subscription: roslib decodes the PNG image back into the message
  if (sections.has("png")) {
    const sent = { data: "png ✓ " + "0123456789abcdef".repeat(200) };
    const got = [];
    new Topic({ ros: a, name: "/interop/png", messageType: "std_msgs/String", compression: "png" })
      .subscribe((m) => got.push(m));
    const pub = new Topic({ ros: b, name: "/interop/png", messageType: "std_msgs/String" });
    pub.advertise();
    await sleep(200);
    pub.publish(sent);
    await sleep(500);
    report.png = { sent, got };
  }

  // 5b. status messages: none until set_level; then roslib emits them ("status:<id>" for an op with an id)
  if (sections.has("status")) {
    const heard = [];
    a.on("status", (s) => heard.push(s));
    a.on("status:s1", (s) => heard.push({ ...s, via: "status:s1" }));
    a.callOnConnection({ op: "dance" });
    await sleep(300);
    const before = heard.length;
    a.callOnConnection({ op: "set_level", level: "warning" });
    a.callOnConnection({ op: "dance" });
    a.callOnConnection({ op: "unadvertise", id: "s1", topic: "/interop/never" });
    await sleep(500);
    report.status = { before, heard };
  }

  // 5. every type of /rosapi/topics_and_raw_types parses with @foxglove/rosmsg (ROS 2 syntax), agrees with
  //    /rosapi/message_details, and a message received on each topic has exactly the fields of its definition, at
  //    every depth, each of its definition's type (numbers in range, strings, bools, arrays of the right length).
  //    Topics given as argv[4] (JSON [[topic, type], ...], e.g. hidden ones) are checked against message_details.
  if (sections.has("definitions")) {
    const raw_types = await call(a, "/rosapi/topics_and_raw_types", "rosapi/TopicsAndRawTypes", {});
    report.raw_types = raw_types;
    report.definitions = {};
    const parsed = {};
    // @foxglove/rosmsg reads builtin_interfaces' Time and Duration as the primitives time and duration
    const TIMES = { time: "builtin_interfaces/Time", duration: "builtin_interfaces/Duration" };
    const norm = (n) => TIMES[n] || (n || "").replace("/msg/", "/");
    const details = async (type) => (await call(a, "/rosapi/message_details", "rosapi/MessageDetails", { type })).typedefs;
    // message_details' typedefs in @foxglove/rosmsg's shape (the root first, unnamed)
    const fromDetails = (typedefs) => typedefs.map((td, i) => ({
      name: i === 0 ? undefined : td.type,
      definitions: td.fieldnames.map((name, k) => {
        const type = td.fieldtypes[k], len = td.fieldarraylen[k];
        return { name, type, isComplex: type.includes("/"), isArray: len >= 0, ...(len > 0 ? { arrayLength: len } : {}) };
      }),
    }));
    const sameDefs = (x, y) => JSON.stringify(x.map((d) => d.definitions.filter((f) => !f.isConstant)
      .map((f) => [f.name, norm(f.type), !!f.isArray, f.arrayLength || 0])))
      === JSON.stringify(y.map((d) => d.definitions.map((f) => [f.name, norm(f.type), !!f.isArray, f.arrayLength || 0])));
    for (let i = 0; i < raw_types.topics.length; i++) {
      const topic = raw_types.topics[i], type = raw_types.types[i], text = raw_types.typedefs_full_text[i];
      const entry = { type, parsed: false };
      try {
        const defs = parse(text, { ros2: true });
        entry.parsed = true;
        entry.fields = defs[0].definitions.filter((d) => !d.isConstant).map((d) => d.name);
        entry.types = defs.map((d) => d.name || "(root)");
        entry.details_agree = sameDefs(defs, fromDetails(await details(type)));
        parsed[topic] = defs;
      } catch (e) { entry.error = String(e.message || e); }
      report.definitions[topic] = entry;
    }
    const INT = { int8: [-128, 127], uint8: [0, 255], byte: [0, 255], char: [0, 255], int16: [-32768, 32767],
      uint16: [0, 65535], int32: [-(2 ** 31), 2 ** 31 - 1], uint32: [0, 2 ** 32 - 1],
      int64: [-(2 ** 63), 2 ** 63], uint64: [0, 2 ** 64] };
    const badValue = (type, v) => {
      if (type in INT) return Number.isInteger(v) && v >= INT[type][0] && v <= INT[type][1] ? null : `not ${type}: ${v}`;
      if (type === "float32" || type === "float64") return typeof v === "number" && Number.isFinite(v) ? null : `not ${type}: ${v}`;
      if (type === "string" || type === "wstring") return typeof v === "string" ? null : `not a string: ${v}`;
      if (type === "bool") return typeof v === "boolean" ? null : `not a bool: ${v}`;
      return `unknown type ${type}`;
    };
    // what differs between a message and its definition ("path: extra x", "path: missing y", "path.f: not uint32")
    const mismatches = (msg, def, defs, path, out) => {
      if (msg === null || typeof msg !== "object" || Array.isArray(msg)) { out.push(`${path}: not a message`); return out; }
      const fields = def.definitions.filter((d) => !d.isConstant);
      const want = new Set(fields.map((f) => f.name));
      for (const k of Object.keys(msg)) if (!want.has(k)) out.push(`${path}: extra ${k}`);
      for (const f of fields) {
        const fp = `${path}.${f.name}`;
        if (!(f.name in msg)) { out.push(`${path}: missing ${f.name}`); continue; }
        let values = [msg[f.name]];
        if (f.isArray) {
          values = msg[f.name];
          if (!Array.isArray(values)) { out.push(`${fp}: not an array`); continue; }
          if (f.arrayLength !== undefined && values.length !== f.arrayLength) out.push(`${fp}: length ${values.length} != ${f.arrayLength}`);
          if (f.arrayUpperBound !== undefined && values.length > f.arrayUpperBound) out.push(`${fp}: length ${values.length} > ${f.arrayUpperBound}`);
        }
        if (!f.isComplex && !(f.type in TIMES)) {
          for (const v of values.slice(0, 200)) { const bad = badValue(f.type, v); if (bad) { out.push(`${fp}: ${bad}`); break; } }
          continue;
        }
        const sub = defs.find((d) => norm(d.name) === norm(f.type))
          || defs.find((d) => !f.type.includes("/") && norm(d.name).endsWith("/" + f.type));
        if (!sub) { out.push(`${fp}: no definition of ${f.type}`); continue; }
        values.slice(0, 50).forEach((v, i) => mismatches(v, sub, defs, `${fp}${f.isArray ? `[${i}]` : ""}`, out));
      }
      return out;
    };
    const samples = {};
    const watch = (topic, type, defs) => {
      new Topic({ ros: a, name: topic, messageType: type }).subscribe((m) => {
        if (topic in samples) return;
        samples[topic] = { type, keys: Object.keys(m), mismatches: mismatches(m, defs[0], defs, topic, []) };
      });
    };
    for (let i = 0; i < raw_types.topics.length; i++) {
      const topic = raw_types.topics[i];
      if (topic === "/rosout" || !(topic in parsed)) continue;
      watch(topic, raw_types.types[i], parsed[topic]);
    }
    for (const [topic, type] of JSON.parse(process.argv[4] || "[]")) watch(topic, type, fromDetails(await details(type)));
    await sleep(1500);
    report.samples = samples;
  }

  a.close(); b.close();
  emit(report, 0);
} catch (e) { fail(e?.message || e); }
