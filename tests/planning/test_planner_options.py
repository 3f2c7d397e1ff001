"""Planner options come from each planner's one declaration: not-given is None, a given option a planner does not
take is refused with one line naming the field (``planner.w``), never dropped."""

from __future__ import annotations

import pytest

from mrsched.errors import InputError
from mrsched.planning import make_planner
from mrsched.planning.options import grid_planner_options, planner_options
from mrsched.registry import OptionError


def test_not_given_leaves_the_planners_default():
    assert planner_options("cbs", w=None, time_limit_s=10.0) == {"time_limit_s": 10.0}
    assert planner_options("ecbs", w=None) == {}
    assert make_planner("ecbs", **planner_options("ecbs", w=None)).w == 1.5
    assert make_planner("ecbs", **planner_options("ecbs", w=1.2)).w == 1.2


@pytest.mark.parametrize("planner,given,msg", [
    ("cbs", {"w": 1.5}, "planner.w: lifelong planner 'cbs' takes no option 'w'; it takes cbs:<key>=<value>"),
    ("astar", {"w": 1.5}, "planner.w: lifelong planner 'astar' takes no option 'w'"),
    ("astar", {"max_nodes": 10}, "planner.max_nodes: lifelong planner 'astar' takes no option 'max_nodes'"),
    ("ecbs", {"w": 0.9}, "planner.w: must be a number >= 1, got 0.9"),
    ("ecbs", {"w": float("nan")}, "planner.w: must be a number >= 1"),
    ("cbs", {"time_limit_s": 0}, "planner.time_limit_s: must be a number > 0, got 0"),
    ("cbs", {"max_nodes": 0}, "planner.max_nodes: must be a whole number >= 1, got 0"),
    ("cbs", {"max_nodes": 2.5}, "planner.max_nodes: must be a whole number >= 1, got 2.5"),
    ("nosuch", {}, "planner: unknown lifelong planner 'nosuch'"),
])
def test_refused_with_one_line(planner, given, msg):
    with pytest.raises(OptionError) as e:
        planner_options(planner, **given)
    assert str(e.value).startswith(msg) and "\n" not in str(e.value)
    assert e.value.field == msg.split(":")[0]
    with pytest.raises(InputError):
        make_planner(planner, **given)  # the registry refuses it too, it never drops it


def test_the_nearest_name_is_suggested():
    with pytest.raises(OptionError, match=r"unknown lifelong planner 'ecb' \(did you mean 'ecbs'\?\)"):
        make_planner("ecb")
    with pytest.raises(OptionError, match=r"takes no option 'max_expansion' \(did you mean 'max_expansions'\?\)"):
        make_planner("astar:max_expansion=5")


def test_a_grid_gives_an_option_to_the_planners_that_take_it():
    opts = grid_planner_options(["astar", "cbs", "ecbs"], time_limit_s=5.0, w=1.3)
    assert opts == {"astar": {"time_limit_s": 5.0}, "cbs": {"time_limit_s": 5.0},
                    "ecbs": {"time_limit_s": 5.0, "w": 1.3}}
    with pytest.raises(OptionError, match="planner.w: w applies to none of the planners astar, cbs"):
        grid_planner_options(["astar", "cbs"], w=1.3)


def test_a_key_given_twice_in_a_planner_spec_is_refused():
    from mrsched.planning import parse_planner_spec

    with pytest.raises(OptionError, match="'corridor' given twice") as e:
        parse_planner_spec("cbs:corridor=1:corridor=0")
    assert e.value.field == "planner.corridor"
    assert parse_planner_spec("cbs:corridor=1:rectangle=0") == ("cbs", {"corridor": 1, "rectangle": 0})


def test_a_value_given_in_the_spec_and_by_the_caller_must_agree():
    assert make_planner("ecbs:w=1.2", w=1.2).w == 1.2  # a run record replayed with its spec
    with pytest.raises(OptionError, match="given twice"):
        make_planner("ecbs:w=1.2", w=1.3)
