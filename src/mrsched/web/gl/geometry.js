// Meshes as plain arrays (non-indexed triangles): a unit box, a unit quad, and a builder that merges many
// coloured boxes into one static mesh (the arena's floor tiles and walls are one draw call).
"use strict";
(function () {
  // Faces of the unit cube [-0.5, 0.5]³: normal, then the two in-plane axes (u, v) seen from outside.
  const FACES = [
    [[0, 0, 1], [1, 0, 0], [0, 1, 0]], [[0, 0, -1], [-1, 0, 0], [0, 1, 0]],
    [[1, 0, 0], [0, 0, -1], [0, 1, 0]], [[-1, 0, 0], [0, 0, 1], [0, 1, 0]],
    [[0, 1, 0], [1, 0, 0], [0, 0, -1]], [[0, -1, 0], [1, 0, 0], [0, 0, 1]],
  ];
  const CORNERS = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]];

  function empty() { return { positions: [], normals: [], uvs: [], colors: null }; }

  function face(g, n, u, v, offset) {
    for (const [a, b] of CORNERS) {
      for (let i = 0; i < 3; i++) g.positions.push(offset * n[i] + a * u[i] + b * v[i]);
      g.normals.push(...n);
      g.uvs.push(a + 0.5, 0.5 - b);  // v grows downwards, as in a 2-D canvas
    }
  }

  function box() {  // the unit cube; scale it with the model matrix
    const g = empty();
    for (const [n, u, v] of FACES) face(g, n, u, v, 0.5);
    return g;
  }

  function quad() {  // the unit square in the xy-plane, facing +z
    const g = empty();
    face(g, ...FACES[0], 0);
    return g;
  }

  // Merge unit boxes placed by model matrices, each with its own colour, into one mesh with vertex colours.
  class Builder {
    constructor() { this.g = empty(); this.g.colors = []; this.unit = box(); }
    box(model, color) {
      const P = this.unit.positions, N = this.unit.normals;
      for (let i = 0; i < P.length; i += 3) {
        this.g.positions.push(...M3.point(model, [P[i], P[i + 1], P[i + 2]]));
        this.g.normals.push(...M3.norm(M3.dir(model, [N[i], N[i + 1], N[i + 2]])));
        this.g.uvs.push(0, 0);
        this.g.colors.push(color[0], color[1], color[2], color.length > 3 ? color[3] : 1);
      }
      return this;
    }
    build() { return this.g; }
  }

  // "#rrggbb" → [r, g, b, 1] in 0..1
  const rgb = (hex, a = 1) => [parseInt(hex.slice(1, 3), 16) / 255, parseInt(hex.slice(3, 5), 16) / 255,
    parseInt(hex.slice(5, 7), 16) / 255, a];

  window.Geometry = { box, quad, Builder, rgb };
})();
