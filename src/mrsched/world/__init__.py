"""The warehouse world: grid, MovingAI I/O, scenarios."""

from mrsched.world.grid import Grid

__all__ = ["Grid"]
