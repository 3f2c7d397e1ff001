"""Helpers of the 3-D page tests: chromium with WebGL through SwiftShader, PNG pixels, colour checks."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
# Headless Chromium 156 renders WebGL 2 through ANGLE on SwiftShader (a CPU Vulkan); these make it explicit.
GL_ARGS = ["--headless", "--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--use-gl=angle", "--use-angle=swiftshader",
           "--enable-unsafe-swiftshader"]


def png_rgb(png: bytes) -> np.ndarray:
    """A screenshot as an (h, w, 3) array of 0..255 ints."""
    from matplotlib import image

    a = image.imread(io.BytesIO(png), format="png")
    if a.dtype != np.uint8:
        a = np.round(a * 255)
    return a[..., :3].astype(int)


def patch(img: np.ndarray, x: float, y: float, r: int = 2) -> np.ndarray:
    """The median colour of the (2r+1)² pixels around page position (x, y)."""
    xi, yi = int(round(x)), int(round(y))
    return np.median(img[yi - r: yi + r + 1, xi - r: xi + r + 1].reshape(-1, 3), axis=0)


def purple(c) -> bool:
    """The stations' and panels' violet (#8a5cc7, lit or shaded): blue and red well above green."""
    r, g, b = c
    return b > g + 40 and r > g + 20 and b > 60


def blue(c) -> bool:
    """The base's blue (#3d6fb6): blue well above red."""
    r, g, b = c
    return b > r + 50 and b > g + 20


def green(c) -> bool:
    r, g, b = c
    return g > r + 60 and g > b + 40


FAKE_WEBXR = Path(__file__).resolve().parent / "study" / "fake_webxr.js"
