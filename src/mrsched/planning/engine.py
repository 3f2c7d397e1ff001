"""Which low-level engine plans: the native extension (C++, built by ``pip install``) or the pure-Python one.

The pure-Python searches in :mod:`mrsched.planning.lowlevel` and :mod:`mrsched.planning.space` are the reference;
the native module ``mrsched.planning._native`` (src/mrsched/planning/native/lowlevel.cpp) is a port of them that
returns identical paths. The native engine is used when it is built, unless ``MRSCHED_PURE_PYTHON=1``; when it
is not built, mrsched says so once (a logging warning, the first time it plans) and runs on pure Python.
:func:`use` switches engines at run time (tests and benchmarks compare the two in one process).
"""

from __future__ import annotations

import logging
import os
from types import ModuleType
from typing import Any

log = logging.getLogger(__name__)

ENV = "MRSCHED_PURE_PYTHON"
ENGINES = ("native", "python")

_module: ModuleType | None = None
_resolved = False
_why_not = ""


def _load() -> tuple[ModuleType | None, str]:
    try:
        from mrsched.planning import _native  # type: ignore[attr-defined]
    except ImportError as e:
        return None, str(e)
    return _native, ""


def available() -> bool:
    """Whether the native extension is built and importable (whatever engine is in use)."""
    return _load()[0] is not None


def module() -> ModuleType | None:
    """The built native extension whatever engine is in use (``None`` if it is not built); for tests that compare a
    native function with its pure-Python reference directly."""
    return _load()[0]


def native() -> ModuleType | None:
    """The native module if the native engine is in use, else ``None`` (decided on the first call)."""
    global _module, _resolved, _why_not
    if not _resolved:
        _resolved = True
        if os.environ.get(ENV, "") == "1":
            _module = None
        else:
            _module, _why_not = _load()
            if _module is None:
                log.warning("mrsched: the native planning engine is not built (%s); planning runs on the pure-Python "
                            "engine", _why_not)
    return _module


def name() -> str:
    """``"native"`` or ``"python"``: the engine planning runs on now."""
    return "native" if native() is not None else "python"


def use(engine: str) -> None:
    """Plan with ``engine`` (``"native"`` or ``"python"``) from now on; ``"native"`` needs the built extension."""
    global _module, _resolved
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; valid: {', '.join(ENGINES)}")
    if engine == "python":
        _module, _resolved = None, True
        return
    mod, why = _load()
    if mod is None:
        raise RuntimeError(f"the native planning engine is not built ({why})")
    _module, _resolved = mod, True


def reset() -> None:
    """Forget the choice: the next plan decides again from ``MRSCHED_PURE_PYTHON`` and the build."""
    global _module, _resolved
    _module, _resolved = None, False


def native_domain(dom: Any) -> Any:
    """The native twin of a :class:`~mrsched.planning.space.Domain` (moves and distance tables), built once."""
    nd = dom._native
    if nd is None:
        assert _module is not None
        free = [bool(f) for f in dom.grid.free]
        for c in dom.obstacles:
            free[c] = False
        nd = _module.NativeDomain(dom.moves, free)  # (tuples convert as lists do)
        dom._native = nd
    return nd
