"""League of Robot Runners (LoRR 2024): its problem files, rules and output JSON, with our schedulers and a
rotation-aware PIBT (docs/lorr.md).

Modules: ``problem`` (reading a problem), ``grid`` (free cells as nodes), ``rules`` (the MAPF_T action model and
the task rules), ``distances`` (a bounded cache of distance tables per goal), ``assign`` (which free robot takes
which task), ``pibt`` (the planner), ``run`` (the step loop), ``output`` (the output JSON), ``check`` (the
validator).
"""

from __future__ import annotations

from mrsched.lorr.problem import Problem, read_problem

__all__ = ["Problem", "read_problem"]
