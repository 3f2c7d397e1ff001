"""``scenario export`` TOML: compact ``[x, y]`` pairs, a comment per field, and it reads back to the same scenario."""

from __future__ import annotations

import re
import tomllib

import numpy as np
import pytest

from mrsched.world.builtin import paper_scenario, paper_shift_scenario
from mrsched.world.scenario import load_scenario_file, scenario_to_dict
from mrsched.world.scenario_toml import COMMENTS, dict_to_toml, scenario_to_toml_text


@pytest.mark.parametrize("factory", [paper_scenario, paper_shift_scenario])
def test_export_reads_back_to_the_same_scenario(tmp_path, factory):
    sc = factory()
    f = tmp_path / "s.toml"
    f.write_text(scenario_to_toml_text(sc))
    back = load_scenario_file(f)
    assert np.array_equal(back.grid.free, sc.grid.free)
    assert scenario_to_dict(back) == scenario_to_dict(sc)


def test_pairs_are_compact_and_fields_commented():
    text = scenario_to_toml_text(paper_shift_scenario())
    lines = text.splitlines()
    assert len(lines) < 150  # tomli_w wrote 538
    assert not [ln for ln in lines if re.fullmatch(r"\s*-?\d+,?\s*", ln)], "a number alone on a line"
    assert "cells = [[1, 2], [1, 3], [1, 4], [1, 5]]" in text
    assert max(map(len, lines)) <= 120
    for path in ("task.arrival_rate_per_s", "task.load_time_s", "task.drop_table", "task.shift.after_tasks",
                 "drops.bay", "groups.parking", "pickups.cells", "map.rows"):
        assert COMMENTS[path] in text, path


def test_any_table_is_written_even_without_comments():
    data = {"name": "x", "extra": {"k": 1, "deep": {"v": [1, 2, 3]}, "events": [{"t_s": 5, "kind": "a"}]},
            "cells": [{"from": [0, 0], "to": [2, 3]}]}
    assert tomllib.loads(dict_to_toml(data)) == data


def test_execution_and_faults_are_exported_with_comments(tmp_path):
    from mrsched.world.builtin import load_scenario

    sc = load_scenario("paper", {"execution.delay_prob": 0.1, "faults.robot_mtbf_s": 3600, "faults.robot_mttr_s": 300,
                                 "faults.events": [{"t_s": 600, "kind": "robot", "target": "M3", "duration_s": 300}]})
    text = scenario_to_toml_text(sc)
    for path in ("execution.delay_prob", "faults.robot_mtbf_s", "faults.events.kind"):
        assert COMMENTS[path] in text, path
    f = tmp_path / "f.toml"
    f.write_text(text)
    assert scenario_to_dict(load_scenario_file(f)) == scenario_to_dict(sc)
