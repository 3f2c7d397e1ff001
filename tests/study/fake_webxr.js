// A test double of WebXR (navigator.xr, XRSession, XRFrame, XRReferenceSpace, XRWebGLLayer, input sources),
// injected before the page loads (Playwright add_init_script). It is enough for web/xr.js's code path and
// behaves like the real API where that code could go wrong: requestSession needs a user gesture and allows one
// session at a time, XRWebGLLayer needs an XR-compatible context, frames are only valid inside their callback
// or event, the target ray points along the input space's −z. The window's requestAnimationFrame drives
// frames; window.__xrTest lets the test aim and fire `select` events and end the session.
(() => {
  "use strict";
  const T = (window.__xrTest = { supported: ["immersive-ar", "immersive-vr"], session: null, requested: [],
    frames: 0, views: [], ipd: 0.064 });
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const norm = (a) => { const l = Math.hypot(...a) || 1; return a.map((x) => x / l); };
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const translation = (x, y, z) => new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, x, y, z, 1]);

  // A pose at `origin` whose −z axis points at `target` (columns x, y, z, translation)
  function aim(origin, target) {
    const back = norm(sub(origin, target));
    let up = [0, 1, 0];
    if (Math.abs(back[1]) > 0.99) up = [0, 0, 1];
    const x = norm(cross(up, back)), y = cross(back, x);
    return new Float32Array([...x, 0, ...y, 0, ...back, 0, ...origin, 1]);
  }

  function invertRigid(m) {  // inverse of a rotation + translation
    const r = [m[0], m[4], m[8], 0, m[1], m[5], m[9], 0, m[2], m[6], m[10], 0];
    const t = [m[12], m[13], m[14]];
    const o = new Float32Array(16);
    o.set(r);
    for (let i = 0; i < 3; i++) o[12 + i] = -(r[i] * t[0] + r[4 + i] * t[1] + r[8 + i] * t[2]);
    o[15] = 1;
    return o;
  }

  class XRRigidTransform {
    constructor(matrix) {
      this.matrix = matrix;
      this.position = { x: matrix[12], y: matrix[13], z: matrix[14], w: 1 };
    }
    get inverse() { return new XRRigidTransform(invertRigid(this.matrix)); }
  }
  class XRSpace { constructor(matrix) { this._matrix = matrix || translation(0, 0, 0); } }
  class XRReferenceSpace extends XRSpace { constructor(type) { super(); this.type = type; } }

  function perspective(fovy, aspect, near, far) {
    const f = 1 / Math.tan(fovy / 2), o = new Float32Array(16);
    o[0] = f / aspect; o[5] = f; o[10] = (far + near) / (near - far); o[11] = -1; o[14] = (2 * far * near) / (near - far);
    return o;
  }

  class XRFrame {
    constructor(session) { this.session = session; this.active = true; }
    _check() { if (!this.active) throw new DOMException("XRFrame used outside its callback", "InvalidStateError"); }
    getViewerPose(space) {
      this._check();
      const layer = this.session.renderState.baseLayer;
      const aspect = (layer.framebufferWidth / 2) / layer.framebufferHeight;
      const views = ["left", "right"].map((eye, i) => {
        const m = translation((i ? 0.5 : -0.5) * T.ipd, 0, 0);
        return { eye, projectionMatrix: perspective(1.6, aspect, 0.05, 100), transform: new XRRigidTransform(m) };
      });
      T.views = views;
      return { transform: new XRRigidTransform(translation(0, 0, 0)), views };
    }
    getPose(space, base) { this._check(); return space instanceof XRSpace ? { transform: new XRRigidTransform(space._matrix) } : null; }
  }

  class XRSession extends EventTarget {
    constructor(mode) {
      super();
      this.mode = mode;
      this.renderState = { baseLayer: null };
      this.inputSources = [];
      this.environmentBlendMode = mode === "immersive-ar" ? "alpha-blend" : "opaque";
      this.ended = false;
      this._cbs = new Map();
      this._next = 1;
      const tick = (t) => {
        if (this.ended) return;
        const cbs = [...this._cbs.entries()];
        this._cbs.clear();
        if (cbs.length && this.renderState.baseLayer) {
          const frame = new XRFrame(this);
          for (const [, cb] of cbs) cb(t, frame);
          frame.active = false;
          T.frames++;
        } else for (const [id, cb] of cbs) this._cbs.set(id, cb);
        window.requestAnimationFrame(tick);
      };
      window.requestAnimationFrame(tick);
    }
    updateRenderState(s) { Object.assign(this.renderState, s); }
    requestReferenceSpace(type) {
      if (!["viewer", "local", "local-floor"].includes(type)) return Promise.reject(new DOMException(type, "NotSupportedError"));
      return Promise.resolve(new XRReferenceSpace(type));
    }
    requestAnimationFrame(cb) { const id = this._next++; this._cbs.set(id, cb); return id; }
    cancelAnimationFrame(id) { this._cbs.delete(id); }
    end() {
      if (!this.ended) {
        this.ended = true;
        T.session = null;
        this.dispatchEvent(new Event("end"));
      }
      return Promise.resolve();
    }
  }

  class XRWebGLLayer {
    constructor(session, gl) {
      if (!(session instanceof XRSession) || session.ended) throw new DOMException("bad session", "InvalidStateError");
      if (!gl.__xrCompatible && !(gl.getContextAttributes() || {}).xrCompatible) {
        throw new DOMException("context is not XR compatible", "InvalidStateError");
      }
      this.framebuffer = null;  // the test draws into the page's canvas, so screenshots show what the eyes see
      this.framebufferWidth = gl.drawingBufferWidth;
      this.framebufferHeight = gl.drawingBufferHeight;
    }
    getViewport(view) {
      const w = this.framebufferWidth / 2;
      return { x: view.eye === "right" ? w : 0, y: 0, width: w, height: this.framebufferHeight };
    }
  }

  for (const C of [window.WebGLRenderingContext, window.WebGL2RenderingContext]) {
    if (C) C.prototype.makeXRCompatible = function () { this.__xrCompatible = true; return Promise.resolve(); };
  }
  const xr = {
    isSessionSupported: (mode) => Promise.resolve(T.supported.includes(mode)),
    requestSession(mode, options = {}) {
      T.requested.push({ mode, options });
      if (!T.supported.includes(mode)) return Promise.reject(new DOMException(mode, "NotSupportedError"));
      if (T.session) return Promise.reject(new DOMException("a session is active", "InvalidStateError"));
      if (!navigator.userActivation.isActive) return Promise.reject(new DOMException("needs a user gesture", "SecurityError"));
      T.session = new XRSession(mode);
      return Promise.resolve(T.session);
    },
  };
  Object.defineProperty(navigator, "xr", { value: xr, configurable: true });
  for (const [k, v] of Object.entries({ XRWebGLLayer, XRSession, XRFrame, XRReferenceSpace, XRSpace, XRRigidTransform })) {
    Object.defineProperty(window, k, { value: v, configurable: true, writable: true });
  }

  // Fire selectstart/select/selectend from an input source at `origin` aimed at `target` (world metres).
  T.select = (origin, target, { handedness = "right", hand = false } = {}) => {
    const s = T.session;
    if (!s) throw new Error("no XR session");
    let src = s.inputSources.find((x) => x.handedness === handedness);
    if (!src) {
      src = { handedness, targetRayMode: "tracked-pointer", targetRaySpace: new XRSpace(), gripSpace: new XRSpace(),
        profiles: hand ? ["generic-hand"] : ["generic-trigger"], hand: hand ? {} : null };
      s.inputSources = [...s.inputSources, src];
    }
    src.targetRaySpace._matrix = aim(origin, target);
    const frame = new XRFrame(s);
    for (const type of ["selectstart", "select", "selectend"]) {
      const ev = new Event(type);
      ev.inputSource = src;
      ev.frame = frame;
      s.dispatchEvent(ev);
    }
    frame.active = false;
  };
  T.end = () => T.session && T.session.end();
  // page position of a world point as eye `i` of the last frame sees it (the layer draws into the canvas)
  T.project = (p, i) => {
    const v = T.views[i], cv = document.getElementById("view"), r = cv.getBoundingClientRect();
    const view = invertRigid(v.transform.matrix), P = v.projectionMatrix;
    const e = [0, 1, 2].map((k) => view[k] * p[0] + view[4 + k] * p[1] + view[8 + k] * p[2] + view[12 + k]);
    const c = [0, 1, 3].map((k) => P[k] * e[0] + P[4 + k] * e[1] + P[8 + k] * e[2] + P[12 + k]);
    const nx = c[0] / c[2], ny = c[1] / c[2];
    const half = cv.width / 2, px = (i ? half : 0) + (nx + 1) / 2 * half, py = (1 - ny) / 2 * cv.height;
    return [r.left + px * r.width / cv.width, r.top + py * r.height / cv.height];
  };
})();
