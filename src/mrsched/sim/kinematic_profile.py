"""Closed-form motion of one differential-drive robot: its parameters and the motion segments it is made of.

A robot turns in place at a constant turn rate, drives straight lines with a trapezoidal velocity profile from
rest to rest (a triangular one when the line is too short to reach top speed), brakes at its acceleration limit,
and stands still. Every segment knows its duration and the pose at any time inside it, in closed form, so the
kinematic executor (:mod:`mrsched.sim.kinematic`) integrates a 1 s kernel step exactly and deterministically.
Defaults are a TurtleBot3-Burger-class base (docs/kinematics.md); the parameters are the scenario's
``[kinematics]`` table (:class:`mrsched.world.execution.KinematicParams`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mrsched.world.execution import KinematicParams

__all__ = ["KinematicParams", "Segment", "brake", "drive", "heading_change", "turn", "wait"]


def heading_change(theta0: float, theta1: float) -> float:
    """The signed smallest rotation from heading ``theta0`` to ``theta1``, in (-π, π]."""
    d = math.remainder(theta1 - theta0, 2.0 * math.pi)
    return math.pi if d == -math.pi else d


@dataclass(frozen=True, slots=True)
class Segment:
    """One piece of motion starting at time ``t0`` from pose (``x0``, ``y0``, ``th0``) and lasting ``dur`` s.

    ``kind``: ``"turn"`` (to heading ``th0 + amount``), ``"drive"`` (``amount`` metres from rest to rest along
    the unit vector ``(ux, uy)``), ``"brake"`` (from speed ``amount`` to rest along ``(ux, uy)``) or ``"wait"``.
    """

    kind: str
    t0: float
    dur: float
    x0: float
    y0: float
    th0: float
    ux: float = 0.0
    uy: float = 0.0
    amount: float = 0.0

    @property
    def t1(self) -> float:
        return self.t0 + self.dur

    def progress(self, t: float, p: KinematicParams) -> tuple[float, float]:
        """(distance covered, speed) along the segment's line at time ``t`` (clamped to the segment)."""
        tau = min(max(t - self.t0, 0.0), self.dur)
        a, v = p.a_max, p.v_max
        if a == math.inf:  # acceleration off: top speed at once, a stop at once (a brake lasts no time)
            return (v * tau, v) if self.kind == "drive" else (0.0, 0.0)
        if self.kind == "brake":
            v0 = self.amount
            return v0 * tau - 0.5 * a * tau * tau, v0 - a * tau
        if self.kind != "drive":
            return 0.0, 0.0
        d = self.amount
        if d >= v * v / a:  # trapezoid: accelerate for v/a, cruise, brake for v/a
            ta = v / a
            if tau <= ta:
                return 0.5 * a * tau * tau, a * tau
            tb = self.dur - ta
            if tau <= tb:
                return 0.5 * v * ta + v * (tau - ta), v
            r = self.dur - tau
            return d - 0.5 * a * r * r, a * r
        th = self.dur / 2.0  # triangle
        if tau <= th:
            return 0.5 * a * tau * tau, a * tau
        r = self.dur - tau
        return d - 0.5 * a * r * r, a * r

    def pose(self, t: float, p: KinematicParams) -> tuple[float, float, float]:
        """The robot's (x, y, θ) at time ``t`` (clamped to the segment)."""
        if self.kind == "turn":
            f = 1.0 if self.dur <= 0 else min(max((t - self.t0) / self.dur, 0.0), 1.0)
            return self.x0, self.y0, self.th0 + f * self.amount
        s, _ = self.progress(t, p)
        return self.x0 + s * self.ux, self.y0 + s * self.uy, self.th0

    def end(self, p: KinematicParams) -> tuple[float, float, float]:
        return self.pose(self.t1, p)


def turn(t0: float, x: float, y: float, th: float, to: float, p: KinematicParams) -> Segment:
    """Turn in place from heading ``th`` to heading ``to`` the short way round."""
    d = heading_change(th, to)
    return Segment("turn", t0, p.turn_time(d), x, y, th, amount=d)


def drive(t0: float, x: float, y: float, th: float, ux: float, uy: float, d: float, p: KinematicParams) -> Segment:
    """Drive ``d`` metres from rest to rest along ``(ux, uy)`` (heading ``th`` kept: backwards if opposite)."""
    return Segment("drive", t0, p.drive_time(d), x, y, th, ux, uy, d)


def brake(t0: float, x: float, y: float, th: float, ux: float, uy: float, v0: float, p: KinematicParams) -> Segment:
    """Brake from speed ``v0`` along ``(ux, uy)`` to rest at the acceleration limit."""
    return Segment("brake", t0, v0 / p.a_max, x, y, th, ux, uy, v0)


def wait(t0: float, x: float, y: float, th: float, dur: float) -> Segment:
    return Segment("wait", t0, dur, x, y, th)
