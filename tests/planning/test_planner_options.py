"""Planner options are built in one place: not-given is None, a given option a planner does not take is refused."""

from __future__ import annotations

import pytest

from mrsched.errors import InputError
from mrsched.planning import make_planner
from mrsched.planning.options import grid_planner_options, planner_options


def test_not_given_leaves_the_planners_default():
    assert planner_options("cbs", w=None, time_limit_s=10.0) == {"time_limit_s": 10.0}
    assert planner_options("ecbs", w=None) == {}
    assert make_planner("ecbs", **planner_options("ecbs", w=None)).w == 1.5
    assert make_planner("ecbs", **planner_options("ecbs", w=1.2)).w == 1.2


@pytest.mark.parametrize("planner,given,msg", [
    ("cbs", {"w": 1.5}, "--w: does not apply to planner 'cbs'"),
    ("astar", {"w": 1.5}, "--w: does not apply to planner 'astar'"),
    ("astar", {"max_nodes": 10}, "--max-nodes: does not apply to planner 'astar'"),
    ("ecbs", {"w": 0.9}, "--w: must be a number >= 1, got 0.9"),
    ("ecbs", {"w": float("nan")}, "--w: must be a number >= 1"),
    ("cbs", {"time_limit_s": 0}, "--time-limit: must be a positive number of seconds"),
    ("cbs", {"max_nodes": 0}, "--max-nodes: must be a positive integer"),
    ("nosuch", {}, "--planner: unknown planner 'nosuch'"),
])
def test_refused_with_one_line(planner, given, msg):
    with pytest.raises(InputError) as e:
        planner_options(planner, **given)
    assert str(e.value).startswith(msg) and "\n" not in str(e.value)
    if planner != "nosuch":
        with pytest.raises(InputError):
            make_planner(planner, **given)  # the registry refuses it too, it never drops it


def test_a_grid_gives_an_option_to_the_planners_that_take_it():
    opts = grid_planner_options(["astar", "cbs", "ecbs"], time_limit_s=5.0, w=1.3)
    assert opts == {"astar": {"time_limit_s": 5.0}, "cbs": {"time_limit_s": 5.0},
                    "ecbs": {"time_limit_s": 5.0, "w": 1.3}}
    with pytest.raises(InputError, match="--w: applies to none of the planners astar, cbs"):
        grid_planner_options(["astar", "cbs"], w=1.3)


def test_a_key_given_twice_in_a_planner_spec_is_refused():
    from mrsched.planning import parse_planner_spec

    with pytest.raises(InputError, match="'corridor' given twice") as e:
        parse_planner_spec("cbs:corridor=1:corridor=0")
    assert e.value.where == "--planner"
    assert parse_planner_spec("cbs:corridor=1:rectangle=0") == ("cbs", {"corridor": 1, "rectangle": 0})
