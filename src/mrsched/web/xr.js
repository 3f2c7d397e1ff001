// WebXR for the 3-D pages: picks immersive-ar where the device offers it (HoloLens 2, Quest browsers),
// otherwise immersive-vr; runs the session's frame loop (one render per view of the viewer pose into the
// XRWebGLLayer) and turns `select` events (controller trigger, hand pinch or air tap) into world-space
// target rays. The page supplies draw(view, proj, viewport, eye, rays) and onSelect(ray, inputSource).
"use strict";
(function () {
  class XRView {
    constructor(renderer, { draw, onSelect = () => {}, onStart = () => {}, onEnd = () => {}, background = [0.08, 0.09, 0.11, 1] }) {
      Object.assign(this, { renderer, draw, onSelect, onStart, onEnd, background });
      this.session = null; this.space = null; this.mode = null; this.frames = 0; this.selects = 0;
      this._onFrame = (t, frame) => this._frame(t, frame);
    }

    // "immersive-ar", "immersive-vr" or null: what this browser and device can start.
    static async supportedMode() {
      if (!navigator.xr || !navigator.xr.isSessionSupported) return null;
      for (const mode of ["immersive-ar", "immersive-vr"]) {
        try { if (await navigator.xr.isSessionSupported(mode)) return mode; } catch (e) { /* not offered */ }
      }
      return null;
    }

    async start(mode) {
      if (this.session) return;
      const gl = this.renderer.gl;
      const session = await navigator.xr.requestSession(mode, { optionalFeatures: ["hand-tracking"] });
      try {
        if (gl.makeXRCompatible) await gl.makeXRCompatible();
        session.updateRenderState({ baseLayer: new XRWebGLLayer(session, gl) });
        // "local" is offered by every immersive session: origin at the head where the session starts
        this.space = await session.requestReferenceSpace("local");
      } catch (e) {
        await session.end().catch(() => {});
        throw e;
      }
      this.session = session;
      this.mode = mode;
      session.addEventListener("select", (ev) => {
        const src = ev.inputSource, pose = src && src.targetRaySpace && ev.frame.getPose(src.targetRaySpace, this.space);
        if (!pose) return;
        this.selects++;
        this.onSelect(M3.rayFromPose(pose.transform.matrix), src);
      });
      session.addEventListener("end", () => {
        this.session = null; this.space = null; this.mode = null;
        this.onEnd();
      });
      session.requestAnimationFrame(this._onFrame);
      this.onStart(mode);
    }

    end() { if (this.session) return this.session.end(); return Promise.resolve(); }

    _frame(t, frame) {
      const s = this.session;
      if (!s) return;
      s.requestAnimationFrame(this._onFrame);
      const pose = frame.getViewerPose(this.space);
      if (!pose) return;  // tracking lost for this frame
      const gl = this.renderer.gl, layer = s.renderState.baseLayer;
      gl.bindFramebuffer(gl.FRAMEBUFFER, layer.framebuffer);
      // AR (additive or alpha-blend): a transparent clear lets the room show through
      const opaque = !s.environmentBlendMode || s.environmentBlendMode === "opaque";
      this.renderer.clear([0, 0, layer.framebufferWidth, layer.framebufferHeight], opaque ? this.background : [0, 0, 0, 0]);
      const rays = [];
      for (const src of s.inputSources || []) {
        const p = src.targetRaySpace && frame.getPose(src.targetRaySpace, this.space);
        if (p) rays.push({ ...M3.rayFromPose(p.transform.matrix), source: src });
      }
      for (const view of pose.views) {
        const vp = layer.getViewport(view), p = view.transform.position;
        this.draw(view.transform.inverse.matrix, view.projectionMatrix, [vp.x, vp.y, vp.width, vp.height],
          [p.x, p.y, p.z], rays);
      }
      this.frames++;
    }
  }

  // Wire a button to an XRView: "Enter AR"/"Enter VR" when a mode is offered, "Exit …" while in a session.
  async function xrButton(button, xr, note) {
    const mode = await XRView.supportedMode();
    const name = mode === "immersive-ar" ? "AR" : "VR";
    button.dataset.mode = mode || "";
    if (!mode) {
      button.disabled = true;
      button.textContent = "AR/VR not available";
      if (note) note.textContent = window.isSecureContext ? "This browser offers no immersive WebXR session."
        : "WebXR needs https:// or localhost (see docs/study-3d.md).";
      return null;
    }
    button.disabled = false;
    button.textContent = `Enter ${name}`;
    const started = xr.onStart, ended = xr.onEnd;
    xr.onStart = (m) => { button.textContent = `Exit ${name}`; started(m); };
    xr.onEnd = () => { button.textContent = `Enter ${name}`; ended(); };
    button.onclick = async () => {
      try {
        if (xr.session) await xr.end();
        else await xr.start(mode);
      } catch (e) { if (note) note.textContent = `could not start ${mode}: ${e.message || e}`; }
    };
    return mode;
  }

  window.XRView = XRView;
  window.xrButton = xrButton;
})();
