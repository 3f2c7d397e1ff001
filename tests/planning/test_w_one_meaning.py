"""``w`` has one meaning everywhere, the suboptimality bound: windowed ECBS's window is ``window`` (RHCR's ``w``),
so ``--w`` and ``wecbs:w=`` both set the bound; the old ``bound`` is refused with a pointer to ``w``."""

from __future__ import annotations

import json

import pytest

from mrsched.cli import main
from mrsched.errors import InputError
from mrsched.planning import make_planner
from mrsched.planning.options import cli_planner_options, grid_planner_options


def test_w_flag_is_the_bound_for_ecbs_and_wecbs() -> None:
    assert cli_planner_options("ecbs", w=1.2) == {"w": 1.2}
    assert cli_planner_options("wecbs", w=1.2) == {"w": 1.2}
    assert grid_planner_options(["ecbs", "wecbs", "cbs"], w=1.3) == {"ecbs": {"w": 1.3}, "wecbs": {"w": 1.3},
                                                                     "cbs": {}}
    with pytest.raises(InputError, match="takes no option 'w'"):
        cli_planner_options("cbs", w=1.2)


def test_window_in_the_name_and_bound_from_the_flag(tmp_path) -> None:
    p = make_planner("wecbs:window=8:h=4", **cli_planner_options("wecbs", w=1.25))
    assert (p.window, p.h, p.w) == (8, 4, 1.25)
    with pytest.raises(InputError, match="takes no option 'x'"):
        make_planner("wecbs:x=3")
    with pytest.raises(InputError, match="'bound' is now 'w'"):
        make_planner("wecbs:bound=1.2")
    assert main(["run", "--planner", "wecbs:window=8:h=4", "--w", "1.25", "--tasks", "4", "--out", str(tmp_path)]) == 0
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["planner"] == "wecbs:window=8:h=4"
    assert run["options"]["planner"] == {"window": 8, "h": 4, "w": 1.25, "time_limit_s": 10.0, "max_nodes": 200,
                                         "max_expansions": 200_000}  # every option, from the declaration
