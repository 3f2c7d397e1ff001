// Exercise `mrsched serve` with roslib (npm) in Node: topics, services, a client-advertised service,
// rosapi topics/time/params. Usage: node roslib_client.mjs ws://127.0.0.1:PORT/  -> JSON report on stdout.
import { Ros, Topic, Service, Param } from "roslib";

const url = process.argv[2];
const report = {};
const fail = (what) => { console.log(JSON.stringify({ ...report, error: String(what) })); process.exit(1); };
setTimeout(() => fail("timed out"), 20000).unref();

const connect = () => new Promise((resolve, reject) => {
  const ros = new Ros({ url });
  ros.on("connection", () => resolve(ros));
  ros.on("error", (e) => reject(new Error(`connection error: ${e?.message || e}`)));
});
const call = (ros, name, type, args, timeout) => new Promise((resolve, reject) => {
  new Service({ ros, name, serviceType: type }).callService(args, resolve, (e) => reject(new Error(e)), timeout);
});
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

try {
  const a = await connect();
  const b = await connect();
  report.topics_initial = await new Promise((res, rej) => a.getTopics(res, rej));

  // topics: subscriber on A (leading slash) and on B (no slash); publisher on A with the ROS 2 type spelling
  const gotA = [], gotB = [];
  const subA = new Topic({ ros: a, name: "/node_chatter", messageType: "std_msgs/String" });
  subA.subscribe((m) => gotA.push(m.data));
  const subB = new Topic({ ros: b, name: "node_chatter", messageType: "std_msgs/String" });
  subB.subscribe((m) => gotB.push(m.data));
  await sleep(200);
  const pub = new Topic({ ros: a, name: "/node_chatter", messageType: "std_msgs/msg/String" });
  pub.advertise();
  for (const s of ["one", "two", "three"]) pub.publish({ data: s });
  await sleep(400);
  report.received_by_sender = gotA;
  report.received_by_other = gotB;

  // a latched topic: a late subscriber still gets the last message
  const latched = new Topic({ ros: b, name: "/node_latched", messageType: "std_msgs/String", latch: true });
  latched.advertise();
  latched.publish({ data: "kept" });
  await sleep(200);
  const late = [];
  new Topic({ ros: a, name: "/node_latched", messageType: "std_msgs/String" }).subscribe((m) => late.push(m.data));
  await sleep(300);
  report.latched = late;

  // a service advertised by B, called from A
  const add = new Service({ ros: b, name: "/node_add", serviceType: "rospy_tutorials/AddTwoInts" });
  await add.advertiseAsync(async (req) => ({ sum: req.a + req.b }));
  await sleep(200);
  report.add = await call(a, "/node_add", "rospy_tutorials/AddTwoInts", { a: 2, b: 40 });
  report.topics_after = await new Promise((res, rej) => a.getTopics(res, rej));
  report.services = await new Promise((res, rej) => a.getServices(res, rej));

  // rosapi time and params
  report.time = await call(a, "/rosapi/get_time", "rosapi/GetTime", {});
  const p = new Param({ ros: a, name: "/node/param" });
  await new Promise((res, rej) => p.set({ gains: [1, 2.5], name: "x" }, res, rej));
  report.param = await new Promise((res, rej) => p.get(res, rej));
  await new Promise((res, rej) => p.delete(res, rej));
  report.param_after_delete = await new Promise((res, rej) => p.get(res, rej));

  // an unknown service fails cleanly
  try { await call(a, "/no/such/service", "std_srvs/Trigger", {}); report.unknown = "succeeded?"; }
  catch (e) { report.unknown = String(e.message); }

  a.close(); b.close();
  console.log(JSON.stringify(report));
  process.exit(0);
} catch (e) { fail(e?.message || e); }
