// A small WebGL renderer: one shader (vertex colour × uniform colour × optional texture, Lambert light or
// unlit), meshes from Geometry, textures from 2-D canvases, and billboards that turn to face the eye.
// It draws a list of items for one view (a view matrix, a projection, a viewport), so the desktop camera
// and every eye of a WebXR pose go through the same code.
"use strict";
(function () {
  const VS = `
attribute vec3 aPos; attribute vec3 aNormal; attribute vec2 aUV; attribute vec4 aColor;
uniform mat4 uModel; uniform mat4 uViewProj;
varying vec3 vNormal; varying vec2 vUV; varying vec4 vColor;
void main() {
  vNormal = (uModel * vec4(aNormal, 0.0)).xyz;
  vUV = aUV; vColor = aColor;
  gl_Position = uViewProj * uModel * vec4(aPos, 1.0);
}`;
  const FS = `
precision mediump float;
varying vec3 vNormal; varying vec2 vUV; varying vec4 vColor;
uniform vec4 uColor; uniform sampler2D uTex; uniform float uUseTex; uniform float uUnlit; uniform vec3 uLight;
void main() {
  vec4 c = vColor * uColor;
  if (uUseTex > 0.5) c *= texture2D(uTex, vUV);
  if (c.a < 0.02) discard;
  float l = uUnlit > 0.5 ? 1.0 : 0.5 + 0.5 * max(dot(normalize(vNormal), uLight), 0.0);
  gl_FragColor = vec4(c.rgb * l, c.a);
}`;

  function compile(gl, type, src) {
    const s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(`shader: ${gl.getShaderInfoLog(s)}`);
    return s;
  }

  class Renderer {
    constructor(canvas) {
      const attrs = { antialias: true, alpha: true, preserveDrawingBuffer: true, xrCompatible: true };
      const gl = canvas.getContext("webgl2", attrs) || canvas.getContext("webgl", attrs);
      if (!gl) throw new Error("WebGL is not available in this browser");
      this.gl = gl;
      this.canvas = canvas;
      const p = gl.createProgram();
      gl.attachShader(p, compile(gl, gl.VERTEX_SHADER, VS));
      gl.attachShader(p, compile(gl, gl.FRAGMENT_SHADER, FS));
      gl.linkProgram(p);
      if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(`program: ${gl.getProgramInfoLog(p)}`);
      this.prog = p;
      this.attr = {};
      for (const a of ["aPos", "aNormal", "aUV", "aColor"]) this.attr[a] = gl.getAttribLocation(p, a);
      this.uni = {};
      for (const u of ["uModel", "uViewProj", "uColor", "uTex", "uUseTex", "uUnlit", "uLight"]) {
        this.uni[u] = gl.getUniformLocation(p, u);
      }
      this.light = M3.norm([0.35, 1, 0.55]);
      this.unitQuad = this.mesh(Geometry.quad());
      const px = document.createElement("canvas");
      px.width = px.height = 1;
      const c = px.getContext("2d");
      c.fillStyle = "#fff";
      c.fillRect(0, 0, 1, 1);
      this.white = this.texture(px);  // bound when an item has no texture, so the sampler is never empty
      this.draws = 0;  // draw calls issued, for tests and the frame counter
    }

    info() {  // which WebGL and which GPU (or software rasteriser) draws
      const gl = this.gl, d = gl.getExtension("WEBGL_debug_renderer_info");
      return { webgl2: typeof WebGL2RenderingContext !== "undefined" && gl instanceof WebGL2RenderingContext,
        renderer: d ? gl.getParameter(d.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER) };
    }

    mesh(g) {  // upload a Geometry to buffers
      const gl = this.gl, buf = (data) => {
        const b = gl.createBuffer();
        gl.bindBuffer(gl.ARRAY_BUFFER, b);
        gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(data), gl.STATIC_DRAW);
        return b;
      };
      return { pos: buf(g.positions), normal: buf(g.normals), uv: buf(g.uvs),
        color: g.colors ? buf(g.colors) : null, count: g.positions.length / 3 };
    }

    texture(source, tex = null) {  // a texture from a canvas (re-uploaded into `tex` if given)
      const gl = this.gl;
      tex = tex || gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, tex);
      gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, source);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
      return tex;
    }

    // Clear the bound framebuffer's `viewport` ([x, y, w, h]) to `rgba` (alpha 0 lets AR passthrough show).
    clear(viewport, rgba) {
      const gl = this.gl;
      gl.viewport(...viewport);
      gl.disable(gl.SCISSOR_TEST);
      gl.clearColor(...rgba);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    }

    // Draw `items` for one view. An item: {mesh, model, color, tex, unlit} or a billboard
    // {billboard: {pos, w, h}, tex, color}: a quad centred at pos, turned to face `eye`.
    render(items, view, proj, viewport, eye) {
      const gl = this.gl, A = this.attr, U = this.uni;
      gl.viewport(...viewport);
      gl.useProgram(this.prog);
      gl.enable(gl.DEPTH_TEST);
      gl.depthFunc(gl.LEQUAL);
      gl.disable(gl.CULL_FACE);
      gl.enable(gl.BLEND);
      gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
      gl.uniformMatrix4fv(U.uViewProj, false, M3.mul(proj, view));
      gl.uniform3fv(U.uLight, this.light);
      gl.uniform1i(U.uTex, 0);
      gl.activeTexture(gl.TEXTURE0);
      // opaque first, then the translucent and textured ones (labels) so their edges blend over the scene
      const order = items.filter((it) => !it.tex && !(it.color && it.color[3] < 1))
        .concat(items.filter((it) => it.tex || (it.color && it.color[3] < 1)));
      for (const it of order) {
        const mesh = it.billboard ? this.unitQuad : it.mesh;
        let model = it.model;
        if (it.billboard) {
          // turned to face the eye: yaw about y, then pitch up or down towards it
          const b = it.billboard, d = M3.norm(M3.sub(eye, b.pos));
          model = M3.trs(b.pos, Math.atan2(d[0], d[2]), Math.asin(-d[1]), [b.w, b.h, 1]);
        }
        this._bind(A.aPos, mesh.pos, 3);
        this._bind(A.aNormal, mesh.normal, 3);
        this._bind(A.aUV, mesh.uv, 2);
        if (mesh.color) this._bind(A.aColor, mesh.color, 4);
        else if (A.aColor >= 0) { gl.disableVertexAttribArray(A.aColor); gl.vertexAttrib4f(A.aColor, 1, 1, 1, 1); }
        gl.uniformMatrix4fv(U.uModel, false, model);
        gl.uniform4fv(U.uColor, it.color || [1, 1, 1, 1]);
        gl.uniform1f(U.uUnlit, it.unlit || it.billboard ? 1 : 0);
        gl.uniform1f(U.uUseTex, it.tex ? 1 : 0);
        gl.bindTexture(gl.TEXTURE_2D, it.tex || this.white);
        gl.drawArrays(gl.TRIANGLES, 0, mesh.count);
        this.draws++;
      }
    }

    _bind(loc, buffer, size) {
      if (loc < 0) return;
      const gl = this.gl;
      gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
    }
  }

  window.Renderer = Renderer;
})();
