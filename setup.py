"""Build hook for the optional native planning engine (docs/planning.md, "Native engine").

Everything else about the package is in pyproject.toml. The C++ low level is compiled with pybind11 when a
compiler is there; if pybind11 is missing or the compiler fails, the build says so and goes on, ``pip install``
still succeeds, and mrsched runs on its pure-Python engine (saying so once when it first plans).

The extension carries the sha256 of the sources it was compiled from (``SOURCE_SHA256``, computed by
``mrsched.planning.engine.source_hash``, loaded here by its path); mrsched does not use a build whose hash differs
from the installed sources' (a stale build: one warning, the pure-Python engine).
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_ext import build_ext

NATIVE = "mrsched.planning._native"
SOURCES = ["src/mrsched/planning/native/lowlevel.cpp", "src/mrsched/planning/native/pibt.cpp",
           "src/mrsched/planning/native/lorr_pibt.cpp", "src/mrsched/planning/native/highlevel.cpp",
           "src/mrsched/planning/native/lifelong.cpp"]
HERE = Path(__file__).resolve().parent


def _say(msg: str) -> None:
    sys.stderr.write(f"mrsched: {msg}\n")


class OptionalBuildExt(build_ext):
    """build_ext that skips, with a message, an extension it cannot compile instead of failing the install."""

    def run(self) -> None:
        try:
            super().run()
        except Exception as e:  # noqa: BLE001 - any build failure means: install without the native engine
            _say(f"native planning engine not built ({type(e).__name__}: {e}); the pure-Python engine is used")

    def build_extension(self, ext) -> None:
        try:
            super().build_extension(ext)
        except Exception as e:  # noqa: BLE001
            _say(f"native planning engine not built ({type(e).__name__}: {e}); the pure-Python engine is used")


def _extensions() -> list:
    try:
        from pybind11.setup_helpers import Pybind11Extension
    except ImportError:
        _say("pybind11 is not available; the native planning engine is not built")
        return []
    # engine.py imports only the standard library at module level, so it runs here without the package installed
    source_hash = runpy.run_path(str(HERE / "src/mrsched/planning/engine.py"))["source_hash"]
    digest = source_hash(HERE / "src/mrsched/planning/native")
    # -ffp-contract=off: the focal bound int(w * f_min + 1e-9) must round exactly as Python's floats do
    return [Pybind11Extension(NATIVE, SOURCES, cxx_std=17, extra_compile_args=["-O2", "-ffp-contract=off"],
                              define_macros=[("MRSCHED_SOURCE_SHA256", f'"{digest}"')])]


setup(ext_modules=_extensions(), cmdclass={"build_ext": OptionalBuildExt})
