"""The paper's benchmark (docs/design.md §7): planners × schedulers × seeds, local or Ray executors, tables, plots."""

from mrsched.bench.executors import EXECUTORS, execute
from mrsched.bench.grid import (
    DETERMINISTIC_COLUMNS,
    ExperimentGrid,
    RunSpec,
    SchedulerSpec,
    make_grid,
    parse_seeds,
    run_one,
)
from mrsched.bench.report import BenchResult, run_grid, write_outputs
from mrsched.bench.stats import paired, t_interval

__all__ = [
    "DETERMINISTIC_COLUMNS",
    "EXECUTORS",
    "BenchResult",
    "ExperimentGrid",
    "RunSpec",
    "SchedulerSpec",
    "execute",
    "make_grid",
    "paired",
    "parse_seeds",
    "run_grid",
    "run_one",
    "t_interval",
    "write_outputs",
]
