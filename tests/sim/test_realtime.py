"""RealtimeRunner on a fake clock: pace, pause, resume, speed changes, the debt cap and the end of a run."""

from __future__ import annotations

import pytest

from mrsched.sim.realtime import RealtimeRunner


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


class Counter:
    def __init__(self, limit: int = 10**9) -> None:
        self.steps = 0
        self.limit = limit

    @property
    def finished(self) -> bool:
        return self.steps >= self.limit

    def step(self) -> bool:
        if self.steps >= self.limit:
            return False
        self.steps += 1
        return True

    def advance(self, steps=None, stop=None) -> int:  # as Simulation.advance: stop() is asked before each step
        done = 0
        while (steps is None or done < steps) and not (stop is not None and stop()) and self.step():
            done += 1
        return done


def test_paces_to_the_wall_clock_at_its_speed():
    clock, sim = Clock(), Counter()
    run = RealtimeRunner(sim, speed=4, clock=clock, max_debt_s=10)
    clock.now += 2.0
    assert run.advance() == 8 and sim.steps == 8
    clock.now += 0.125
    assert run.advance() == 0  # half a simulated second owed
    assert run.fraction() == pytest.approx(0.5)
    assert run.wait_s() == pytest.approx(0.125)
    clock.now += 0.125
    assert run.advance() == 1


def test_pause_stops_the_clock_and_resume_owes_nothing_for_the_pause():
    clock, sim = Clock(), Counter()
    run = RealtimeRunner(sim, speed=1, clock=clock, max_debt_s=100)
    clock.now += 3
    run.advance()
    run.pause()
    clock.now += 50
    assert run.advance() == 0 and run.paused and run.wait_s() == float("inf")
    run.resume()
    clock.now += 2
    assert run.advance() == 2 and sim.steps == 5
    assert run.running_wall_s == pytest.approx(5)


def test_speed_change_applies_from_now():
    clock, sim = Clock(), Counter()
    run = RealtimeRunner(sim, speed=1, clock=clock, max_debt_s=100)
    clock.now += 2
    run.set_speed(10)
    clock.now += 1
    assert run.advance() == 12


def test_debt_is_capped_and_reported_as_lag():
    clock, sim = Clock(), Counter()
    run = RealtimeRunner(sim, speed=100, clock=clock, max_debt_s=0.1)

    class Slow(Counter):
        def step(self):  # every step takes 0.05 wall seconds: at most 2 per 0.1 s
            clock.now += 0.05
            return super().step()

    run.sim = Slow()
    clock.now += 1.0
    steps = run.advance(max_wall_s=0.1)
    assert steps == 3  # stops after the step that passed the wall budget
    assert run.lag_s > 50  # far behind
    assert run.budget <= 10  # the debt beyond 0.1 wall s × speed is dropped


def test_finishes_when_the_simulation_ends():
    clock, sim = Clock(), Counter(limit=3)
    run = RealtimeRunner(sim, speed=10, clock=clock)
    clock.now += 5
    run.advance()
    assert run.finished and sim.steps == 3 and run.advance() == 0


def test_speed_must_be_positive():
    with pytest.raises(ValueError):
        RealtimeRunner(Counter(), speed=0)
