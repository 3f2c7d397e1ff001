// A tiny rosbridge v2 client: JSON over one WebSocket. Enough for the mrsched pages (no roslibjs needed).
// Usage: const ros = await Rosbridge.connect(url); await ros.call("/svc", {...}); ros.subscribe(t, cb).
"use strict";
class Rosbridge {
  constructor(ws) {
    this.ws = ws;
    this.nextId = 1;
    this.pending = new Map();
    this.subs = new Map();
    this.onclose = null;
    ws.onmessage = (ev) => this._dispatch(JSON.parse(ev.data));
    ws.onclose = () => {
      for (const { reject } of this.pending.values()) reject(new Error("connection closed"));
      this.pending.clear();
      if (this.onclose) this.onclose();
    };
  }
  static defaultUrl() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    return `${proto}//${location.host}/`;
  }
  static connect(url = Rosbridge.defaultUrl()) {
    return new Promise((resolve, reject) => {
      const ws = new WebSocket(url);
      ws.onopen = () => resolve(new Rosbridge(ws));
      ws.onerror = () => reject(new Error(`cannot connect to ${url}`));
    });
  }
  _send(msg) { this.ws.send(JSON.stringify(msg)); }
  _dispatch(msg) {
    if (msg.op === "publish") {
      for (const cb of this.subs.get(msg.topic) || []) cb(msg.msg);
    } else if (msg.op === "service_response") {
      const p = this.pending.get(msg.id);
      if (!p) return;
      this.pending.delete(msg.id);
      if (msg.result === false) p.reject(new Error(String(msg.values)));
      else p.resolve(msg.values || {});
    }
  }
  call(service, args = {}, timeoutS = 30) {
    const id = `call:${service}:${this.nextId++}`;
    return new Promise((resolve, reject) => {
      this.pending.set(id, { resolve, reject });
      this._send({ op: "call_service", id, service, args, timeout: timeoutS });
    });
  }
  subscribe(topic, cb, type) {
    if (!this.subs.has(topic)) this.subs.set(topic, []);
    this.subs.get(topic).push(cb);
    const msg = { op: "subscribe", id: `sub:${topic}`, topic };
    if (type) msg.type = type;
    this._send(msg);
  }
  unsubscribe(topic) {
    this.subs.delete(topic);
    this._send({ op: "unsubscribe", topic });
  }
  advertise(topic, type, latch = false) { this._send({ op: "advertise", topic, type, latch }); }
  publish(topic, msg) { this._send({ op: "publish", topic, msg }); }
  close() { this.ws.close(); }
}
window.Rosbridge = Rosbridge;
