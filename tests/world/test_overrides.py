"""Scenario fields by TOML path (``--set``/``--sweep``), and unknown fields refused with the nearest known one."""

from __future__ import annotations

import numpy as np
import pytest
import tomli_w

from mrsched.errors import InputError
from mrsched.world.builtin import load_scenario, paper_scenario, paper_shift_scenario
from mrsched.world.overrides import apply_overrides, parse_sets, parse_sweep, parse_value, split_path
from mrsched.world.scenario import load_scenario_file, scenario_to_dict

FIELDS = ("name", "description", "p", "drop_table", "arrival_rate_per_s", "service_time_s", "load_time_s", "shift",
          "pickups", "drops", "groups")


@pytest.mark.parametrize("factory", [paper_scenario, paper_shift_scenario])
def test_a_builtin_through_its_dict_is_the_same_scenario(factory):
    a = factory()
    b = load_scenario(a.name, {"task.load_time_s": a.load_time_s})  # a no-op override takes the dict route
    assert np.array_equal(a.grid.free, b.grid.free)
    for f in FIELDS:
        assert getattr(a, f) == getattr(b, f), f


def test_overrides_change_the_field_and_nothing_else():
    sc = load_scenario("paper", parse_sets(["task.arrival_rate_per_s=0.02", "drops[0].name=Dock", "task.p="
                                            "[0.2, 0.2, 0.2, 0.2, 0.2]"]))
    assert sc.arrival_rate_per_s == 0.02 and sc.drops[0].name == "Dock" and sc.p == (0.2,) * 5
    assert sc.service_time_s == 55 and sc.drops[1].name == "D2"
    assert load_scenario("paper-shift", {"task.shift.after_tasks": 50}).shift.after_tasks == 50


def test_a_file_is_overridden_like_a_builtin(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(tomli_w.dumps(scenario_to_dict(paper_scenario())))
    assert load_scenario(str(f), {"task.service_time_s": 40}).service_time_s == 40
    assert load_scenario_file(f).service_time_s == 55


def test_paths_values_and_sweeps_parse():
    assert split_path("drops[0].bay") == split_path("drops.0.bay") == ["drops", 0, "bay"]
    assert parse_value("0.02") == 0.02 and parse_value("5") == 5 and parse_value("true") is True
    assert parse_value("[1, 2]") == [1, 2] and parse_value("hello world") == "hello world"
    assert parse_value("1979-05-27") == "1979-05-27"  # a date is kept as the text typed
    assert parse_sweep("execution.delay_prob=0,0.05,0.1") == ("execution.delay_prob", [0, 0.05, 0.1])
    assert parse_sweep("task.p=[0.5,0.5],[1,0]") == ("task.p", [[0.5, 0.5], [1, 0]])
    assert parse_sets(["a.b=1", "a.b=2"]) == {"a.b": 2}


def test_apply_creates_missing_tables_and_keeps_the_input():
    data = {"task": {"p": [1.0]}}
    out = apply_overrides(data, {"execution.delay_prob": 0.1, "task.p": [0.5, 0.5]})
    assert out == {"task": {"p": [0.5, 0.5]}, "execution": {"delay_prob": 0.1}}
    assert data == {"task": {"p": [1.0]}}


@pytest.mark.parametrize("text, needle", [
    ("task.arrival_rat=0.02", "--set task.arrival_rat=0.02: unknown field 'arrival_rat' (did you mean "
                              "arrival_rate_per_s?)"),
    ("descripton=x", "unknown field 'descripton' (did you mean description?)"),
    ("task.arrival_rate_per_s=-1", "--set task.arrival_rate_per_s=-1: must be > 0"),
    ("task.arrival_rate_per_s=fast", "--set task.arrival_rate_per_s=fast: must be a number"),
    ("task.load_time_s=2.5", "--set task.load_time_s=2.5: must be a whole number"),
    ("task.service_time_s=0", "must be >= 1"),
    ("task.p=[1, 0]", "2 probabilities for 5 pickup points"),
    ("drops[7].name=x", "drops has 3 entries"),
    ("task.p.x=1", "task.p is not a table"),
    ("drops[0].bay=3", "expected a list of [x, y]"),
    ("no_equals", "expected KEY=VALUE"),
    ("task..p=1", "bad field path"),
    ("task.p=", "no value"),
])
def test_bad_overrides_name_the_set(text, needle):
    with pytest.raises(InputError) as e:
        load_scenario("paper", parse_sets([text]))
    assert needle in str(e.value)


def _file(tmp_path, mutate):
    data = scenario_to_dict(paper_scenario())
    mutate(data)
    f = tmp_path / "bad.toml"
    f.write_text(tomli_w.dumps(data))
    return f


@pytest.mark.parametrize("mutate, needle", [
    (lambda d: d["task"].update(lod_time_s=30), "[task]: unknown field 'lod_time_s' (did you mean load_time_s?)"),
    (lambda d: d.update(descripton="x"), "unknown field 'descripton' (did you mean description?)"),
    (lambda d: d["map"].update(flie="x.map"), "[map]: unknown field 'flie' (did you mean file?)"),
    (lambda d: d["drops"][1].update(bays=[]), "drops[1]: unknown field 'bays' (did you mean bay?)"),
    (lambda d: d["groups"][0].update(parkng=[]), "groups[0]: unknown field 'parkng' (did you mean parking?)"),
    (lambda d: d["pickups"][0].update(color="red"), "pickups[0]: unknown field 'color' (known: cells, name, shelf)"),
    (lambda d: d["task"].update(shift={"after_task": 3, "p": [0.2] * 5}),
     "[task.shift]: unknown field 'after_task' (did you mean after_tasks?)"),
    (lambda d: d["task"].update(shift={"after_tasks": "soon", "p": [0.2] * 5}), "must be a whole number of tasks"),
    (lambda d: d.update(name=3), "name: must be a string"),
])
def test_unknown_or_mistyped_fields_in_a_file(tmp_path, mutate, needle):
    f = _file(tmp_path, mutate)
    with pytest.raises(InputError) as e:
        load_scenario_file(f)
    assert str(e.value).startswith(str(f)) and needle in str(e.value), str(e.value)


def test_execution_and_faults_tables_take_overrides_and_suggest_keys():
    sc = load_scenario("paper", {"execution.delay_prob": 0.05})
    assert sc.execution.delay_prob == 0.05
    for key, hint in (("execution.delay_prb", "delay_prob"), ("faults.robot_mtbf", "robot_mtbf_s")):
        with pytest.raises(InputError) as e:
            load_scenario("paper", {key: 1})
        assert str(e.value).startswith(f"--set {key}=1: unknown field") and f"did you mean {hint}?" in str(e.value)
