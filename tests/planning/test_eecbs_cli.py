"""``mrsched plan`` with the EECBS technique switches (name:key=value) and their one-line refusals."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from mrsched.errors import InputError
from mrsched.planning.options import PLAN_DEFAULTS, technique_options


def mrsched(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("spec", ["cbs:wdg=1", "cbs:wdg=1:prioritize=0", "ecbs:ees=1:bypass=1:prioritize=1"])
def test_plan_with_techniques_solves_and_validates(spec, movingai):
    mp, sc = movingai / "random-32-32-20.map", movingai / "random-32-32-20-random-1.scen"
    p = mrsched("plan", "--map", str(mp), "--scen", str(sc), "--agents", "12", "--planner", spec,
                "--time-limit", "30", "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["status"] == "solved" and doc["valid"] is True
    assert doc["planner"] == spec.partition(":")[0]
    assert doc["techniques"] == {**PLAN_DEFAULTS.get(doc["planner"], {}), **technique_options(doc["planner"], {
        k: int(v) for k, v in (kv.split("=") for kv in spec.split(":")[1:])})}


def test_plan_switches_on_its_default_techniques_for_cbs_unless_told_not_to(movingai):
    mp, sc = movingai / "random-32-32-20.map", movingai / "random-32-32-20-random-1.scen"
    on = {"corridor": True, "rectangle": True, "disjoint": True, "target_first": True, "target_claim": True}
    assert PLAN_DEFAULTS["cbs"] == on
    for spec, want in (("cbs", on), ("cbs:corridor=0", {**on, "corridor": False}),
                       ("cbs:rectangle=0:disjoint=0", {**on, "rectangle": False, "disjoint": False}),
                       ("cbs:target_first=0:target_claim=0", {**on, "target_first": False, "target_claim": False})):
        p = mrsched("plan", "--map", str(mp), "--scen", str(sc), "--agents", "8", "--planner", spec, "--json")
        assert p.returncode == 0, p.stderr
        doc = json.loads(p.stdout)
        assert doc["techniques"] == want and doc["valid"] is True


@pytest.mark.parametrize("spec,message", [
    ("cbs:ees=1", "--planner cbs:ees: one-shot solver 'cbs' takes no option 'ees'; it takes cbs:<key>=<value>"),
    ("ecbs:wdg=1", "--planner ecbs:wdg: one-shot solver 'ecbs' takes no option 'wdg'"),
    ("prioritized:wdg=1", "--planner prioritized:wdg: one-shot solver 'prioritized' takes no option 'wdg'; "
                          "it takes --time-limit"),
    ("cbs:wdg=2", "--planner cbs:wdg: must be 0 or 1, got '2'"),
    ("cbs:wdg", "--planner: bad option 'wdg' in 'cbs:wdg'; write cbs:key=value"),
])
def test_bad_technique_switches_are_one_line_and_exit_2(spec, message, movingai):
    mp, sc = movingai / "random-32-32-20.map", movingai / "random-32-32-20-random-1.scen"
    p = mrsched("plan", "--map", str(mp), "--scen", str(sc), "--agents", "4", "--planner", spec)
    assert p.returncode == 2
    assert message in p.stderr and "--planner" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr


def test_technique_values():
    assert technique_options("ecbs", {"ees": 1, "bypass": "off", "prioritize": "true"}) == {
        "ees": True, "bypass": False, "prioritize": True}
    with pytest.raises(InputError, match="must be 0 or 1"):
        technique_options("cbs", {"wdg": 1.0})
