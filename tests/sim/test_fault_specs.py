"""Bad [execution] and [faults] tables: one line naming file, field and value, exit 2, nothing written."""

from __future__ import annotations

import subprocess
import sys

import pytest
import tomli_w

from mrsched.errors import InputError
from mrsched.world.builtin import load_scenario
from mrsched.world.execution import parse_duration
from mrsched.world.scenario import scenario_from_dict, scenario_to_dict

EV = {"t_s": 10, "kind": "robot", "target": "M1", "duration_s": 60}
BAD = [
    ("negative rate", {"faults": {"robot_mtbf_s": -5, "robot_mttr_s": 60}}, "faults.robot_mtbf_s", "-5"),
    ("zero repair", {"faults": {"drop_mtbf_s": 100, "drop_mttr_s": 0}}, "faults.drop_mttr_s", "0"),
    ("unknown robot", {"faults": {"events": [{**EV, "target": "M21"}]}}, "faults.events[0].target", "M21"),
    ("unknown drop", {"faults": {"events": [{**EV, "kind": "drop", "target": "D4"}]}}, "faults.events[0].target",
     "D4"),
    ("cell off the map", {"faults": {"events": [{**EV, "kind": "cells", "target": [[40, 3]]}]}},
     "faults.events[0].target", "[40, 3]"),
    ("cell on a wall", {"faults": {"events": [{**EV, "kind": "cells", "target": [[0, 0]]}]}},
     "faults.events[0].target", "[0, 0]"),
    ("unknown distribution", {"execution": {"transfer_time": "gamma(2, 3)"}}, "execution.transfer_time", "gamma"),
    ("probability above 1", {"execution": {"delay_prob": 1.5}}, "execution.delay_prob", "1.5"),
    ("unknown kind", {"faults": {"events": [{**EV, "kind": "meteor"}]}}, "faults.events[0].kind", "meteor"),
    ("unknown field", {"execution": {"delay": 0.1}}, "execution.delay", "delay"),
    ("rate without repair", {"faults": {"robot_mtbf_s": 100}}, "faults.robot_mtbf_s", "robot_mttr_s"),
]


def _with(extra: dict) -> dict:
    d = scenario_to_dict(load_scenario("paper"))
    d.update(extra)
    return d


@pytest.mark.parametrize(("what", "extra", "field", "value"), BAD, ids=[b[0] for b in BAD])
def test_bad_spec_names_field_and_value(what, extra, field, value):
    with pytest.raises(InputError) as e:
        scenario_from_dict(_with(extra), source="bad.toml")
    text = str(e.value)
    assert "bad.toml" in text and field in text and value in text, text


@pytest.mark.parametrize(("what", "extra", "field", "value"), BAD[:8], ids=[b[0] for b in BAD[:8]])
def test_bad_spec_on_the_command_line_is_one_line_and_exit_2(tmp_path, what, extra, field, value):
    f = tmp_path / "bad.toml"
    f.write_text(tomli_w.dumps(_with(extra)))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "mrsched", "run", "--scenario", str(f), "--tasks", "5", "--out",
                        str(out)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and value in lines[0], p.stderr
    assert "Traceback" not in p.stderr and not out.exists()


def test_distributions_parse_and_round_trip():
    for text in ("fixed", "fixed(50)", "uniform(50, 60)", "lognormal(55, 5)"):
        assert parse_duration(parse_duration(text, "x").text(), "x") == parse_duration(text, "x")
    for bad in ("uniform(60, 50)", "lognormal(0, 1)", "uniform(1)", "fixed(-1)", 3):
        with pytest.raises(InputError):
            parse_duration(bad, "x")


def test_a_scenario_with_both_tables_round_trips():
    extra = {"execution": {"delay_prob": 0.1, "transfer_time": "uniform(50, 60)", "replan_delay_s": 8},
             "faults": {"robot_mtbf_s": 3600.0, "robot_mttr_s": 300.0, "carried_load": "handover",
                        "events": [{"t_s": 5, "kind": "slow", "target": "M2", "duration_s": 50, "every": 3},
                                   {"t_s": 9, "kind": "cells", "target": [[3, 1], [4, 1]], "duration_s": 20}]}}
    sc = scenario_from_dict(_with(extra))
    d = scenario_to_dict(sc)
    assert d["execution"] == extra["execution"] and d["faults"] == extra["faults"]
    assert "execution" not in scenario_to_dict(load_scenario("paper"))
