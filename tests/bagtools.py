"""Helpers of the bag tests (a uniquely named module, importable because pytest has pythonpath=["tests"])."""

from __future__ import annotations

from mrsched.sim import SimConfig, Simulation


def trace(cfg: SimConfig) -> dict[int, list[tuple[int, int]]]:
    """Every robot's (x, y) at the end of each simulated second, from a run of its own."""
    sim = Simulation(cfg)
    xy = sim.scenario.grid.xy
    out = {sim.t: [xy(rv.cell) for rv in sim.view().robots]}
    while True:
        more = sim.step()
        out[sim.t] = [xy(rv.cell) for rv in sim.view().robots]
        if not more:
            return out
