"""Planning backends: which engine runs a :class:`~mrsched.planning.space.Domain`'s searches.

The pure-Python searches in :mod:`mrsched.planning.lowlevel`, :mod:`~mrsched.planning.space`,
:mod:`~mrsched.planning.conflicts`, :mod:`~mrsched.planning.reasoning`, :mod:`~mrsched.planning.wdg`,
:mod:`~mrsched.planning.pibt` and :mod:`~mrsched.planning.lacam` are the reference; the native extension
``mrsched.planning._native`` (src/mrsched/planning/native/*.cpp) is a port of them that returns identical results.

A backend is chosen per domain (``Domain(grid, backend="python" | "native" | None)``), so both engines run side by
side in one process; ``None`` takes the process default: the native engine when it is built and fresh, unless
``MRSCHED_PURE_PYTHON=1``. A dispatch site asks its domain's backend for ``.native`` (``None`` on the Python
backend) and either calls the compiled twin or runs the reference code that follows.

The extension is trusted only if it matches its source: ``setup.py`` compiles in :func:`source_hash` of the
sources it built from (``SOURCE_SHA256``), and on loading it that hash is compared with the installed sources'.
A stale build is not used: one warning line, and the Python backend. The constants both sides must agree on
(``INF``, conflict kinds, status codes, the space-time key encodings) are exported by the extension and checked
against the Python ones when it is loaded; a mismatch is a bug and raises.
"""

from __future__ import annotations

import hashlib
import logging
import os
from array import array
from collections import OrderedDict
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from mrsched.planning.space import AgentSpace, Domain
    from mrsched.types import Deadline
    from mrsched.world.grid import Grid

log = logging.getLogger(__name__)

ENV = "MRSCHED_PURE_PYTHON"
ENGINES = ("native", "python")
#: the CBS/ECBS high levels on the native engine: its own (native/highlevel.cpp) or the Python reference
HIGH_LEVELS = ("native", "python")
#: ``MRSCHED_PYTHON_HIGH_LEVEL=1``: the Python high level over the native low level (the reference, and the
#: baseline of benchmarks/planners.py)
HL_ENV = "MRSCHED_PYTHON_HIGH_LEVEL"
#: the folder of the native sources; every ``*.cpp`` and ``*.h`` in it is hashed
SOURCES = Path(__file__).parent / "native"
#: distance tables a native PIBT grid keeps cached beyond those its searches hold (least recently used out)
MAX_TABLES = 4096
#: grids whose native PIBT twin is kept (the latest ones)
MAX_GRIDS = 4


def source_hash(folder: Path = SOURCES) -> str | None:
    """sha256 over the native sources in ``folder`` (name and bytes of each, by name); ``None`` if there are none.

    ``setup.py`` loads this module by its path and compiles the value in, so both sides compute it one way."""
    files = sorted(p for p in folder.glob("*") if p.suffix in (".cpp", ".h"))
    if not files:
        return None
    h = hashlib.sha256()
    for p in files:
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


class Backend:
    """A planning engine. ``native`` is the compiled backend itself, or ``None`` on the pure-Python one."""

    name: str = ""
    native: NativeBackend | None = None

    def __repr__(self) -> str:
        return f"<{self.name} planning backend>"


class PythonBackend(Backend):
    """The reference: every dispatch site runs its own pure-Python code."""

    name = "python"
    native = None


class NativeBackend(Backend):
    """The compiled engine: the argument conversions of every native call, in one place."""

    name = "native"

    def __init__(self, module: ModuleType) -> None:
        self.module = module
        self.native = self
        self._grids: OrderedDict[int, tuple[Grid, Any]] = OrderedDict()

    # --- the domain's twin (moves in CSR form, cached distance tables), built once per domain ---------------
    def twin(self, dom: Domain) -> Any:
        nd = dom._twin
        if nd is None:  # the moves of Domain.moves, made natively from the grid and the obstacles
            g = dom.grid
            nd = dom._twin = self.module.NativeDomain.from_grid(g.width, g.height, g.free.tobytes(),
                                                                sorted(dom.obstacles))
        return nd

    def dist(self, dom: Domain, goal: int) -> list[int]:
        return self.twin(dom).dist(goal)

    def dist_avoiding(self, dom: Domain, target: int, avoid: list[int]) -> array:
        table = array("q")  # the native searches read it in place
        table.frombytes(self.module.dist_avoiding_bytes(self.twin(dom), target, avoid))
        return table

    # --- the lifelong planners' loops (lifelong.cpp) -------------------------------------------------------
    def prioritized(self, dom: Domain, keep: list[list[int]], starts: list[int], goals: list[int],
                    protect_waiting: bool, max_expansions: int, deadline: Deadline | None) -> tuple:
        """``planners.prioritized_fallback``'s passes: ``(paths, [] for a robot left waiting; the routed robots'
        indices in routing order; expansions; searches)``."""
        return self.module.prioritized(self.twin(dom), keep, starts, goals, protect_waiting, max_expansions,
                                       _seconds(deadline))

    def keep_valid(self, dom: Domain, cand: list[list[int]], stand: list[int]) -> list[int]:
        """``ConflictBasedPlanner._valid_current``'s loop, ``_intact``'s path test included: the indices of the
        candidate paths to keep."""
        return self.module.keep_valid(dom.n, dom.width, bytes(dom.free_mask()), cand, stand)

    # --- searches over one agent's space -------------------------------------------------------------------
    def conflict_table(self, n: int) -> Any:
        return self.module.NativeCAT(n)

    def _cat(self, cat: Any) -> Any:
        from mrsched.planning.lowlevel import ConflictTable

        if not isinstance(cat, ConflictTable):
            return cat
        out = self.module.NativeCAT(cat.n)  # a pure-Python table handed to the native engine: copy it once
        out.load(cat.vertex, cat.edge, cat.hold)
        return out

    def search(self, space: AgentSpace, w: float | None, cat: Any, max_expansions: int,
               deadline: Deadline | None) -> tuple:
        """The native A* (``w=None``) or focal A*: ``(status code, path, cost, lb, expanded, bytes)``."""
        c = space.cons
        args = (self.twin(space.dom), space.start, space.goal, *c.lists(), space.goal_min_t, space.t_static)
        dl = _seconds(deadline)
        ncat = self._cat(cat)
        if w is None:
            return self.module.astar(*args, ncat, max_expansions, dl)
        return self.module.focal_astar(*args, float(w), ncat, max_expansions, dl)

    def mdd(self, space: AgentSpace, cost: int) -> Any:
        return self.module.mdd(self.twin(space.dom), space.start, space.goal, *space.cons.lists(), cost)

    def mdd_singles(self, space: AgentSpace, cost: int) -> bytes:
        return self.module.mdd_singles(self.twin(space.dom), space.start, space.goal, *space.cons.lists(), cost)

    def first_arrival(self, space: AgentSpace, target: int, h: Any, avoid: list[int],
                      no_entry_from: list[int]) -> int:
        return self.module.first_arrival(self.twin(space.dom), space.start, target, *space.cons.lists(),
                                         space.t_static, h, avoid, no_entry_from)

    # --- the CBS/ECBS high level (highlevel.cpp) ---------------------------------------------------------------
    def high_level(self, dom: Domain, starts: list[int], goals: list[int], options: dict[str, Any]) -> tuple:
        """``(status code, paths | None, lower bound, expanded, generated, low-level expanded, bypasses, reason)``."""
        return self.module.high_level(self.twin(dom), starts, goals, options)

    # --- PIBT and LaCAM (pibt.cpp) over a grid's native twin ---------------------------------------------------
    def pibt_grid(self, grid: Grid) -> Any:
        """The grid's native PIBT twin: its neighbours and its per-goal distance tables (2 bytes a free cell on
        grids of fewer than 65,535 free cells), shared by every one-shot search on the grid; kept for a few grids."""
        hit = self._grids.get(id(grid))
        if hit is not None and hit[0] is grid:
            self._grids.move_to_end(id(grid))
            return hit[1]
        twin = self.module.PIBTGrid(grid.neighbors, [bool(f) for f in grid.free], MAX_TABLES)
        self._grids[id(grid)] = (grid, twin)
        while len(self._grids) > MAX_GRIDS:
            self._grids.popitem(last=False)
        return twin

    def pibt_stepper(self, grid: Grid, seed: int) -> Any:
        """A native twin of ``PIBTCore(grid, seed)`` for the lifelong planner: ``step(cur, dist, order, goals,
        blocked)`` with Python's int32 tables read in place, and its ``expanded`` count."""
        return self.module.PIBTStepper(self.pibt_grid(grid), seed)

    def pibt_solve(self, grid: Grid, starts: list[int], goals: list[int], max_steps: int,
                   deadline: Deadline | None) -> tuple:
        """``(status, paths | None, lower bound, steps, 0, PIBT calls, reason)``; lower bound -1: refused."""
        return self.module.pibt_solve(self.pibt_grid(grid), starts, goals, max_steps, _seconds(deadline))

    def lacam_solve(self, grid: Grid, starts: list[int], goals: list[int], max_nodes: int,
                    deadline: Deadline | None) -> tuple:
        """``(status, paths | None, lower bound, expanded, generated, PIBT calls, reason)``; lower bound -1: refused."""
        return self.module.lacam_solve(self.pibt_grid(grid), starts, goals, max_nodes, _seconds(deadline))

    def validate(self, grid: Grid, starts: list[int], goals: list[int] | None, paths: list[list[int]],
                 obstacles: frozenset[int]) -> list[tuple[int, int, int, int, int, int]] | None:
        """conflicts.validate's findings as codes, or ``None`` if the native side cannot take the input."""
        try:
            return self.module.validate(self.pibt_grid(grid), starts, goals or [], goals is not None, paths,
                                        list(obstacles))
        except TypeError:
            return None

    # --- functions of paths only ---------------------------------------------------------------------------
    def pair_conflicts(self, a: int, pa: Any, b: int, pb: Any, first: bool) -> list:
        return self.module.pair_conflicts(a, pa, b, pb, first)

    def agent_conflicts(self, i: int, paths: Any) -> list:
        return self.module.agent_conflicts(i, paths)

    def all_conflicts(self, paths: Any, n: int) -> list:
        return self.module.all_conflicts(paths, n)

    def min_vertex_cover(self, edges: dict[tuple[int, int], int], exact_max: int) -> int:
        return self.module.min_vertex_cover([(a, b, w) for (a, b), w in edges.items()], exact_max)


def _seconds(deadline: Deadline | None) -> float:
    """A deadline as the native calls take it: the seconds left, or -1 for none."""
    return -1.0 if deadline is None or deadline.seconds is None else deadline.remaining()


PYTHON = PythonBackend()

_loaded: tuple[NativeBackend | None, str] | None = None
_default: Backend | None = None
_warned = False


def check_constants(mod: Any) -> None:
    """Raise if a constant the extension exports differs from the Python one (a bug: both are in the repository)."""
    from mrsched.planning import conflicts, lowlevel, space
    from mrsched.world.grid import UNREACHABLE

    want: dict[str, Any] = {"INF": space.INF, "VERTEX": conflicts.VERTEX, "EDGE": conflicts.EDGE,
                            "TARGET": conflicts.TARGET}
    for code, status in enumerate(lowlevel.STATUS):
        want[f"STATUS_{status.name}"] = code
    want["UNREACHABLE"] = int(UNREACHABLE)
    for key, value in want.items():
        got = getattr(mod, key, None)
        if got != value:
            raise RuntimeError(f"mrsched.planning._native.{key} is {got!r}, the Python side has {value!r}")
    n = 56_000  # a large map: the keys must not overflow either side
    for t, u, v in ((0, 0, 1), (3, 17, 18), (10_000, n - 2, n - 1)):
        if mod.vertex_key(n, t, u) != t * n + u or mod.edge_key(n, t, u, v) != (t * n + u) * n + v:
            raise RuntimeError(f"mrsched.planning._native's key encodings differ from space.Domain's at {(t, u, v)}")


def _load() -> tuple[NativeBackend | None, str]:
    """The native backend if the extension is built from the installed sources, else ``None`` and why not."""
    global _loaded
    if _loaded is None:
        try:
            from mrsched.planning import _native  # type: ignore[attr-defined]
        except ImportError as e:
            _loaded = (None, f"not built ({e})")
            return _loaded
        built, here = getattr(_native, "SOURCE_SHA256", None), source_hash()
        if here is not None and built != here:
            _loaded = (None, "built from other sources than src/mrsched/planning/native/ (a stale build; rebuild "
                             "with `pip install -e .` or `python setup.py build_ext --inplace`)")
            return _loaded
        check_constants(_native)
        _loaded = (NativeBackend(_native), "")
    return _loaded


def available() -> bool:
    """Whether the native extension is built, fresh and importable (whatever the default backend is)."""
    return _load()[0] is not None


def why_not() -> str:
    """Why the native backend is not available ("" if it is)."""
    return _load()[1]


def module() -> ModuleType | None:
    """The native extension if it is usable (``None`` if not); for tests that call a native function directly."""
    nb = _load()[0]
    return nb.module if nb is not None else None


def default() -> Backend:
    """The backend of a domain made without one: set by :func:`use`, else native if usable, else Python.

    Decided on the first call; if the native engine is wanted but not usable, one warning says why."""
    global _default, _warned
    if _default is None:
        if os.environ.get(ENV, "") == "1":
            _default = PYTHON
        else:
            nb, why = _load()
            _default = nb if nb is not None else PYTHON
            if nb is None and not _warned:
                _warned = True
                log.warning("mrsched: the native planning engine is %s; planning runs on the pure-Python engine", why)
    return _default


def get(backend: str | Backend | None) -> Backend:
    """The backend named ``backend`` (``"native"``, ``"python"``), the backend itself, or the default for ``None``."""
    if backend is None:
        return default()
    if isinstance(backend, Backend):
        return backend
    if backend == "python":
        return PYTHON
    if backend == "native":
        nb, why = _load()
        if nb is None:
            raise RuntimeError(f"the native planning engine is {why}")
        return nb
    raise ValueError(f"unknown planning backend {backend!r}; valid: {', '.join(ENGINES)}")


def name() -> str:
    """``"native"`` or ``"python"``: the default backend's name."""
    return default().name


def use(engine: str) -> None:
    """Make ``engine`` (``"native"`` or ``"python"``) the default of domains made from now on."""
    global _default
    _default = get(engine)


_high_level: str | None = None


def high_level() -> str:
    """``"native"`` or ``"python"``: which CBS/ECBS high level runs on a native-engine domain (set by
    :func:`use_high_level`, else ``"python"`` if ``MRSCHED_PYTHON_HIGH_LEVEL=1``, else ``"native"``). On the
    pure-Python engine the high level is always Python's."""
    if _high_level is not None:
        return _high_level
    return "python" if os.environ.get(HL_ENV, "") == "1" else "native"


def use_high_level(name: str | None) -> None:
    """Run CBS/ECBS on native-engine domains with the ``"native"`` or ``"python"`` high level (``None``: back to
    the environment's choice)."""
    global _high_level
    if name is not None and name not in HIGH_LEVELS:
        raise ValueError(f"unknown high level {name!r}; valid: {', '.join(HIGH_LEVELS)}")
    _high_level = name


def reset() -> None:
    """Forget the default: the next domain decides again from ``MRSCHED_PURE_PYTHON`` and the build."""
    global _default
    _default = None
