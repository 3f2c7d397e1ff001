// The desktop camera: orbits a target (drag to turn, wheel to zoom), and turns a mouse position into a
// world-space ray for picking, the desktop's counterpart of a WebXR input source's target ray.
"use strict";
(function () {
  class OrbitCamera {
    constructor(canvas, { target = [0, 0, 0], yaw = 0, pitch = 0.6, distance = 2, fovy = 0.9 } = {}) {
      Object.assign(this, { canvas, target, yaw, pitch, distance, fovy, near: 0.02, far: 100 });
      this.dragged = false;
      this.onClick = null;  // (ray) => void: a click that was not a drag
      this.onHover = null;  // (ray) => void: the mouse moved without a button down
      let down = null;
      canvas.addEventListener("pointerdown", (e) => { down = [e.clientX, e.clientY, this.yaw, this.pitch]; this.dragged = false; });
      canvas.addEventListener("pointermove", (e) => {
        if (!down) { if (this.onHover) this.onHover(this.ray(e.clientX, e.clientY)); return; }
        const dx = e.clientX - down[0], dy = e.clientY - down[1];
        if (Math.hypot(dx, dy) > 4) this.dragged = true;
        if (!this.dragged) return;
        this.yaw = down[2] - dx * 0.008;
        this.pitch = Math.max(0.05, Math.min(1.5, down[3] + dy * 0.008));
      });
      canvas.addEventListener("pointerup", (e) => {
        if (down && !this.dragged && this.onClick) this.onClick(this.ray(e.clientX, e.clientY));
        down = null;
      });
      canvas.addEventListener("wheel", (e) => {
        e.preventDefault();
        this.distance = Math.max(0.3, Math.min(50, this.distance * Math.exp(e.deltaY * 0.001)));
      }, { passive: false });
    }

    eye() {
      const c = Math.cos(this.pitch);
      return [this.target[0] + this.distance * c * Math.sin(this.yaw), this.target[1] + this.distance * Math.sin(this.pitch),
        this.target[2] + this.distance * c * Math.cos(this.yaw)];
    }
    view() { return M3.lookAt(this.eye(), this.target); }
    proj() { return M3.perspective(this.fovy, this.canvas.width / this.canvas.height, this.near, this.far); }

    // CSS pixel position of a world point, [x, y] relative to the page (for tests and overlays)
    project(p) {
      const ndc = M3.point(M3.mul(this.proj(), this.view()), p), r = this.canvas.getBoundingClientRect();
      return [r.left + (ndc[0] + 1) / 2 * r.width, r.top + (1 - ndc[1]) / 2 * r.height];
    }

    // the world-space ray through the page position (clientX, clientY)
    ray(clientX, clientY) {
      const r = this.canvas.getBoundingClientRect();
      const nx = ((clientX - r.left) / r.width) * 2 - 1, ny = 1 - ((clientY - r.top) / r.height) * 2;
      const inv = M3.invert(M3.mul(this.proj(), this.view()));
      const a = M3.point(inv, [nx, ny, -1]), b = M3.point(inv, [nx, ny, 1]);
      return { origin: a, dir: M3.norm(M3.sub(b, a)) };
    }
  }
  window.OrbitCamera = OrbitCamera;
})();
