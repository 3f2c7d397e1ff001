"""The warehouse simulator (docs/design.md §2): ``run(SimConfig(...))`` or step a ``Simulation`` yourself."""

from mrsched.sim.config import SimConfig
from mrsched.sim.engine import Simulation, run
from mrsched.sim.errors import SimulationError
from mrsched.sim.metrics import RunResult, tasks_csv, write_run
from mrsched.sim.observe import Observer

__all__ = ["Observer", "RunResult", "SimConfig", "Simulation", "SimulationError", "run", "tasks_csv", "write_run"]
