// Text as textures: a label is drawn on a 2-D canvas and uploaded once; the same text and style reuse it.
"use strict";
(function () {
  class Labels {
    constructor(renderer) { this.r = renderer; this.cache = new Map(); }

    // {tex, aspect} of `text` (lines split at "\n"); style: fg, bg (null = transparent), px (font size), bold,
    // aspect (width / height of the canvas: the text is centred in it, never stretched)
    get(text, style = {}) {
      const s = { fg: "#ffffff", bg: null, px: 48, bold: true, pad: 0.25, ...style };
      const key = JSON.stringify([text, s]);
      let l = this.cache.get(key);
      if (l) return l;
      const lines = String(text).split("\n"), font = `${s.bold ? "bold " : ""}${s.px}px sans-serif`;
      const cv = document.createElement("canvas"), ctx = cv.getContext("2d");
      ctx.font = font;
      const w = Math.max(...lines.map((t) => ctx.measureText(t).width));
      const pad = Math.round(s.px * s.pad), lh = Math.round(s.px * 1.2);
      cv.width = Math.ceil(w + 2 * pad);
      cv.height = lh * lines.length + 2 * pad;
      if (s.aspect) {
        cv.width = Math.max(cv.width, Math.ceil(cv.height * s.aspect));
        cv.height = Math.max(cv.height, Math.ceil(cv.width / s.aspect));
      }
      if (s.bg) { ctx.fillStyle = s.bg; ctx.fillRect(0, 0, cv.width, cv.height); }
      ctx.font = font;
      ctx.fillStyle = s.fg;
      ctx.textAlign = "center";
      ctx.textBaseline = "middle";
      const top = (cv.height - lh * lines.length) / 2;  // centred, also in a canvas widened to `aspect`
      lines.forEach((t, i) => ctx.fillText(t, cv.width / 2, top + lh * (i + 0.5)));
      l = { tex: this.r.texture(cv), aspect: cv.width / cv.height, canvas: cv };
      if (this.cache.size > 400) {  // rewards change every trial; keep the cache (and GPU memory) bounded
        for (const old of this.cache.values()) this.r.gl.deleteTexture(old.tex);
        this.cache.clear();
      }
      this.cache.set(key, l);
      return l;
    }
  }
  window.Labels = Labels;
})();
