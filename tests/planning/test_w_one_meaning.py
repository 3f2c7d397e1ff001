"""``--w`` has one meaning everywhere, the suboptimality bound: for windowed ECBS, whose ``w`` is its window
(RHCR's name, given in the planner's name as ``wecbs:w=10``), the flag goes to its ``bound``."""

from __future__ import annotations

import json

import pytest

from mrsched.cli import main
from mrsched.errors import InputError
from mrsched.planning import make_planner
from mrsched.planning.options import cli_planner_options, grid_planner_options


def test_w_flag_is_the_bound_for_ecbs_and_wecbs() -> None:
    assert cli_planner_options("ecbs", w=1.2) == {"w": 1.2}
    assert cli_planner_options("wecbs", w=1.2) == {"bound": 1.2}
    assert grid_planner_options(["ecbs", "wecbs", "cbs"], w=1.3) == {"ecbs": {"w": 1.3}, "wecbs": {"bound": 1.3},
                                                                     "cbs": {}}
    with pytest.raises(InputError, match="does not apply"):
        cli_planner_options("cbs", w=1.2)


def test_window_in_the_name_and_bound_from_the_flag(tmp_path) -> None:
    p = make_planner("wecbs:w=8:h=4", **cli_planner_options("wecbs", w=1.25))
    assert (p.w, p.h, p.bound) == (8, 4, 1.25)
    with pytest.raises(InputError, match="takes no option 'x'"):
        make_planner("wecbs:x=3")
    assert main(["run", "--planner", "wecbs:w=8:h=4", "--w", "1.25", "--tasks", "4", "--out", str(tmp_path)]) == 0
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["planner"] == "wecbs:w=8:h=4" and run["options"]["planner"]["bound"] == 1.25
