"""The 3-D pages' matrix and ray code (web/gl/math.js, web/xr.js's ray convention), run in node against
values computed here with numpy: products, inverses, projection of known points, target rays and ray-box hits."""

from __future__ import annotations

import json
import subprocess

import numpy as np

from mrsched.rosbridge.server import web_dir
from servertools import node_path

SCRIPT = r"""
const vm = require("vm"), fs = require("fs");
const ctx = { window: {} };
vm.createContext(ctx);
vm.runInContext(fs.readFileSync(process.argv[1], "utf8"), ctx);
const M3 = ctx.window.M3, A = (m) => Array.from(m);
const cases = JSON.parse(fs.readFileSync(0, "utf8"));
const out = {};
out.mul = A(M3.mul(new Float32Array(cases.a), new Float32Array(cases.b)));
out.inv = A(M3.invert(new Float32Array(cases.a)));
out.singular = M3.invert(new Float32Array(16)) === null;
const trs = M3.trs(cases.t, cases.yaw, cases.pitch, cases.s);
out.trs = A(trs);
const vp = M3.mul(M3.perspective(1.2, 1.5, 0.1, 50), M3.lookAt([0, 1, 2], [0, 0, 0]));
out.centre = M3.point(vp, [0, 0, 0]);
out.ray = M3.rayFromPose(trs);
const box = M3.trs([1, 0, -2], 0.3, 0, [0.4, 0.2, 0.1]);
out.hit = M3.rayBox({ origin: [0, 0, 0], dir: M3.norm([1, 0, -2]) }, box);
out.miss = M3.rayBox({ origin: [0, 0, 0], dir: M3.norm([-1, 0, -2]) }, box);
out.behind = M3.rayBox({ origin: [0, 0, 0], dir: M3.norm([-1, 0, 2]) }, box);
console.log(JSON.stringify(out));
"""


def col(m: np.ndarray) -> list[float]:
    return m.T.reshape(-1).tolist()  # column-major, as WebGL


def rot(yaw: float, pitch: float) -> np.ndarray:
    cy, sy, cx, sx = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    return ry @ rx


def test_matrices_and_rays_agree_with_numpy():
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(4, 4)), rng.normal(size=(4, 4))
    t, yaw, pitch, s = [0.5, -0.2, -1.0], 0.7, -0.4, [2.0, 1.0, 0.5]
    cases = {"a": col(a), "b": col(b), "t": t, "yaw": yaw, "pitch": pitch, "s": s}
    res = subprocess.run([node_path(), "-e", SCRIPT, str(web_dir() / "gl" / "math.js")], input=json.dumps(cases),
                         capture_output=True, text=True, timeout=30, check=True)
    out = json.loads(res.stdout)
    np.testing.assert_allclose(np.array(out["mul"]).reshape(4, 4).T, a @ b, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(np.array(out["inv"]).reshape(4, 4).T, np.linalg.inv(a), rtol=1e-4, atol=1e-4)
    assert out["singular"]
    want = np.eye(4)
    want[:3, :3] = rot(yaw, pitch) @ np.diag(s)
    want[:3, 3] = t
    np.testing.assert_allclose(np.array(out["trs"]).reshape(4, 4).T, want, atol=1e-6)
    # the look-at target lands at the centre of the view
    np.testing.assert_allclose(out["centre"][:2], [0, 0], atol=1e-6)
    assert -1 < out["centre"][2] < 1
    # a pose's target ray: from its position along its −z axis (the WebXR convention)
    np.testing.assert_allclose(out["ray"]["origin"], t, atol=1e-6)
    np.testing.assert_allclose(out["ray"]["dir"], -rot(yaw, pitch)[:, 2], atol=1e-6)
    # the ray towards the box's centre hits its near face, about |centre| − half its depth away; others miss
    assert abs(out["hit"] - (np.sqrt(5) - 0.05)) < 0.05
    assert out["miss"] is None and out["behind"] is None
