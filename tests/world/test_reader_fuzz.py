"""A fixed-seed fuzz of every reader: mutated bytes and mutated structures of a valid .map, .scen, scenario TOML,
run.json, commands.json and study database. Each variant is read as the CLI reads it; it must load or be refused
with one InputError of one line (the CLI's exit 2), never another exception (a traceback) and never a hang."""

from __future__ import annotations

import json
import os
import re
import signal
import sqlite3
from contextlib import contextmanager
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrsched.errors import InputError
from mrsched.records import check_replay
from mrsched.world.generate import GenerateRequest, generate_scenario
from mrsched.world.movingai import parse_map, read_map, read_scen
from mrsched.world.scenario import load_scenario_file

DATA = Path(__file__).resolve().parents[1] / "data" / "movingai"
MAP8 = (DATA / "empty-8-8.map").read_bytes()
SCEN8 = b"version 1\n" + b"".join(f"0\tempty-8-8.map\t8\t8\t{x}\t0\t{7 - x}\t7\t9.0\n".encode() for x in range(4))
LIMIT_S = 10  # a read that takes longer is a hang
FUZZ = settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck))


class Hang(Exception):
    pass


@contextmanager
def time_limit(seconds: int):
    def fire(signum, frame):
        raise Hang(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


#: reader -> outcome -> variants; written to $MRSCHED_FUZZ_COUNTS (JSON) at the end, for the figures in a report.
COUNTS: dict[str, dict[str, int]] = {}


@pytest.fixture(scope="module", autouse=True)
def _write_counts():
    yield
    if os.environ.get("MRSCHED_FUZZ_COUNTS"):
        Path(os.environ["MRSCHED_FUZZ_COUNTS"]).write_text(json.dumps(COUNTS, indent=2) + "\n")


def read_or_refuse(read, reader: str) -> bool:
    """True if the variant loaded, False if refused with one line (the CLI's exit 2); anything else (an exception
    that would be a traceback, a hang, a message of several lines) fails the test."""
    tally = COUNTS.setdefault(reader, {"variants": 0, "loaded (exit 0)": 0, "refused (exit 2)": 0,
                                       "tracebacks": 0, "hangs": 0})
    tally["variants"] += 1
    try:
        with time_limit(LIMIT_S):
            try:
                read()
            except InputError as e:
                text = f"mrsched: error: {e}"
                assert "\n" not in text and "\r" not in text and len(text) < 400, text
                tally["refused (exit 2)"] += 1
                return False
    except Hang:
        tally["hangs"] += 1
        raise
    except BaseException:
        tally["tracebacks"] += 1
        raise
    tally["loaded (exit 0)"] += 1
    return True


# --- mutations ---------------------------------------------------------------------------------------------------
@st.composite
def mutated_bytes(draw, base: bytes) -> bytes:
    """1-4 edits of ``base``: overwrite, insert, delete, truncate or repeat a piece."""
    data = bytearray(base)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["set", "insert", "delete", "truncate", "repeat"]))
        i = draw(st.integers(0, max(0, len(data) - 1)))
        if op == "set" and data:
            data[i] = draw(st.integers(0, 255))
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=8) | st.sampled_from(
                [b"\xff\xfe", b"\x00", b"\n", b"[" * 2000, b"{", b"\"", b"1e999", b"-1", b"\xe2\x80\xa8"]))
        elif op == "delete":
            del data[i:i + draw(st.integers(1, 16))]
        elif op == "truncate":
            del data[i:]
        elif op == "repeat":
            piece = data[i:i + draw(st.integers(1, 64))]
            data[i:i] = piece * draw(st.integers(1, 4))
    return bytes(data)


JSON_LEAVES = st.one_of(
    st.none(), st.booleans(), st.integers(-(10**13), 10**13), st.sampled_from([10**12, -1, 0, 99999, 2**64]),
    st.floats(allow_nan=False, allow_infinity=False), st.sampled_from([1.5, -0.5, 1e300]),
    st.text(max_size=12), st.sampled_from(["abc", "rm -rf", "", "x" * 300, "M99999", "paper"]),
)
JSON_VALUES = st.recursive(JSON_LEAVES, lambda kids: st.lists(kids, max_size=4)
                           | st.dictionaries(st.text(max_size=8), kids, max_size=4), max_leaves=12)


@st.composite
def mutated_structure(draw, base, values=JSON_VALUES):
    """``base`` with one node replaced, removed, or given an extra key, at a path drawn from the root down."""
    root = json.loads(json.dumps(base))
    node, key = None, None
    cur = root
    while isinstance(cur, dict | list) and cur and draw(st.integers(0, 3)) > 0:
        keys = list(cur) if isinstance(cur, dict) else list(range(len(cur)))
        node, key = cur, draw(st.sampled_from(keys))
        cur = cur[key]
    op = draw(st.sampled_from(["replace", "remove", "extra"]))
    if node is None:
        return draw(values) if op == "replace" else root
    if op == "replace":
        node[key] = draw(values)
    elif op == "remove":
        del node[key]
    elif isinstance(node, dict):
        node[draw(st.text(min_size=1, max_size=8))] = draw(values)
    else:
        node.append(draw(values))
    return root


# --- .map and .scen ----------------------------------------------------------------------------------------------
@st.composite
def edited_cells(draw, base: bytes) -> bytes:
    """``base`` with some cells changed to any cell character MovingAI knows (still a well-formed map)."""
    data = bytearray(base)
    start = base.index(b"map\n") + 4
    for _ in range(draw(st.integers(1, 6))):
        i = draw(st.integers(start, len(data) - 1))
        if data[i] != ord("\n"):
            data[i] = ord(draw(st.sampled_from(".@GSTOW")))
    return bytes(data).replace(b"\n", b"\r\n") if draw(st.booleans()) else bytes(data)


@FUZZ
@given(mutated_bytes(MAP8) | edited_cells(MAP8))
def test_map_reader_loads_or_refuses_in_one_line(tmp_path_factory, data):
    p = tmp_path_factory.mktemp("map") / "m.map"
    p.write_bytes(data)
    read_or_refuse(lambda: read_map(p), ".map")


@FUZZ
@given(mutated_bytes(SCEN8))
def test_scen_reader_loads_or_refuses_in_one_line(tmp_path_factory, data):
    p = tmp_path_factory.mktemp("scen") / "m.scen"
    p.write_bytes(data)
    grid = parse_map(MAP8.decode())
    read_or_refuse(lambda: read_scen(p, grid), ".scen")


@pytest.mark.parametrize("text,what", [
    ("type octile\nheight 2\nwidth 3\nmap\n...\n...\n...\n", "more rows than the header's height 2"),
    ("height 2\nwidth 3\nmap\n...\n...\n", "missing header field 'type'"),
    ("type octile\nheight 2\nwidth 3\nwidth 3\nmap\n...\n...\n", "given twice"),
    ("type octile\nheight 2\nwidth 3\ncolour red\nmap\n...\n...\n", "unknown field"),
])
def test_maps_whose_rows_or_header_do_not_match_are_refused(text, what):
    with pytest.raises(InputError, match=what):
        parse_map(text)


def test_a_scen_with_no_agents_is_an_error(tmp_path):
    p = tmp_path / "none.scen"
    p.write_text("version 1\n")
    with pytest.raises(InputError, match="no agents"):
        read_scen(p, parse_map(MAP8.decode()))


# --- scenario TOML -----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def scenario_toml(tmp_path_factory) -> tuple[Path, str]:
    d = tmp_path_factory.mktemp("scenario")
    (d / "empty-16-16.map").write_bytes((DATA / "empty-16-16.map").read_bytes())
    text = generate_scenario(GenerateRequest(map_file=d / "empty-16-16.map", robots=4, pickups=2, drops=1))
    (d / "s.toml").write_text(text)
    return d, text


TOML_VALUES = st.recursive(
    st.one_of(st.booleans(), st.integers(-(2**63), 2**63 - 1), st.floats(allow_nan=True), st.text(max_size=12),
              st.sampled_from([10**12, -1, 0, 1.5, "abc", "../../etc/passwd", "x.map"])),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(min_size=1, max_size=8), kids, max_size=3),
    max_leaves=10)


@FUZZ
@given(st.data())
def test_scenario_toml_reader_loads_or_refuses_in_one_line(scenario_toml, data):
    d, text = scenario_toml
    import tomllib

    if data.draw(st.booleans()):
        raw = data.draw(mutated_bytes(text.encode()))
    else:
        tree = data.draw(mutated_structure(tomllib.loads(text), TOML_VALUES))
        if not isinstance(tree, dict):
            tree = {"x": tree}
        try:
            raw = tomli_w.dumps(tree).encode()
        except (TypeError, ValueError):  # a structure TOML cannot hold (null): nothing to read
            return
    p = d / "fuzz.toml"
    p.write_bytes(raw)
    read_or_refuse(lambda: load_scenario_file(p), "scenario TOML")


# --- run.json and commands.json ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def saved_run(scenario_toml) -> tuple[Path, dict, list]:
    d, _ = scenario_toml
    rec = {"version": 1, "mrsched": "0.1.0", "scenario": str(d / "s.toml"), "overrides": {}, "planner": "astar",
           "scheduler": "fcfs", "options": {"planner": {"time_limit_s": 10.0}, "scheduler": {}},
           "allocator": "auction", "tasks": 3, "seed": 0, "supervised": True}
    cmds = [{"t": 0.0, "wall": 1.0, "what": "pause", "who": "supervisor"},
            {"t": 3.0, "wall": 2.0, "what": "pin", "drop": 0, "robot": 1, "who": "supervisor"},
            {"t": 4.0, "wall": 2.0, "what": "order", "drop": 0, "kappa": [1, 0], "services": 2, "who": "supervisor"},
            {"t": 5.0, "wall": 3.0, "what": "break_robot", "target": 2, "who": "supervisor", "reallocated": []},
            {"t": 6.0, "wall": 3.5, "what": "block_cells", "target": [[3, 3], [4, 3]], "who": "supervisor"},
            {"t": 9.0, "wall": 4.0, "what": "assign", "task": 1, "robot": 0, "who": "supervisor"}]
    return d, rec, cmds


def _replay_inputs(run_dir: Path) -> None:
    """What ``mrsched run --replay`` does before its first step: read both records, build the run."""
    from mrsched.sim import Simulation
    from mrsched.sim.replay import config_from_record

    rec, _ = check_replay(run_dir)
    Simulation(config_from_record(rec))


@FUZZ
@given(st.data())
def test_run_json_reader_loads_or_refuses_in_one_line(saved_run, tmp_path_factory, data):
    d, rec, cmds = saved_run
    run = tmp_path_factory.mktemp("run")
    if data.draw(st.booleans()):
        raw = data.draw(mutated_bytes(json.dumps(rec, indent=2).encode()))
    else:
        raw = json.dumps(data.draw(mutated_structure(rec))).encode()
    (run / "run.json").write_bytes(raw)
    (run / "commands.json").write_text(json.dumps(cmds))
    read_or_refuse(lambda: _replay_inputs(run), "run.json")


@FUZZ
@given(st.data())
def test_commands_json_reader_loads_or_refuses_in_one_line(saved_run, tmp_path_factory, data):
    d, rec, cmds = saved_run
    run = tmp_path_factory.mktemp("run")
    if data.draw(st.booleans()):
        raw = data.draw(mutated_bytes(json.dumps(cmds, indent=2).encode()))
    else:
        raw = json.dumps(data.draw(mutated_structure(cmds))).encode()
    (run / "run.json").write_text(json.dumps(rec))
    (run / "commands.json").write_bytes(raw)
    read_or_refuse(lambda: _replay_inputs(run), "commands.json")


@pytest.mark.parametrize("change,what", [
    (lambda r, c: r.update(tasks=10**12), "tasks: must be an integer in [1, 100000]"),
    (lambda r, c: r.update(tasks="abc"), "tasks: must be an integer"),
    (lambda r, c: r.update(seed=1.5), "seed: must be a non-negative integer"),
    (lambda r, c: r.update(version=999), "version: must be a known version"),
    (lambda r, c: r.update(colour="red"), "unknown field 'colour'"),
    (lambda r, c: c.append({"t": 1.0, "what": "rm -rf"}), "unknown command kind \"rm -rf\""),
    (lambda r, c: c.append({"t": "x", "what": "pause"}), "t: must be a non-negative number"),
    (lambda r, c: c.append({"t": 1.0, "what": "break_robot", "target": 99999}), "robot index in [0, 4)"),
    (lambda r, c: c.append({"t": 1.0, "what": "pin", "drop": 0, "robot": 1, "colour": 2}), "unknown field"),
    (lambda r, c: c.append({"t": 1.0, "what": "block_cells", "target": [[99, 0]]}), "16×16 map"),
])
def test_tampered_replay_records_are_refused_in_one_line(saved_run, tmp_path, change, what):
    d, rec, cmds = saved_run
    rec, cmds = json.loads(json.dumps(rec)), json.loads(json.dumps(cmds))
    change(rec, cmds)
    (tmp_path / "run.json").write_text(json.dumps(rec))
    (tmp_path / "commands.json").write_text(json.dumps(cmds))
    with pytest.raises(InputError, match=re.escape(what)):
        check_replay(tmp_path)


@pytest.mark.parametrize("raw,what", [
    (b"\xff\xfe{}", "not UTF-8"), (b"[" * 100_000, "nested 33 levels deep"), (b'{"version": 1', "not valid JSON"),
    (b'{"tasks": NaN}', "not valid JSON"),
])
def test_unreadable_run_json_is_one_line(tmp_path, raw, what):
    (tmp_path / "run.json").write_bytes(raw)
    with pytest.raises(InputError, match=what):
        check_replay(tmp_path)


# --- the study database ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def study_db(tmp_path_factory) -> bytes:
    from mrsched.study.storage import StudyStore, Trial

    p = tmp_path_factory.mktemp("study") / "base.db"
    store = StudyStore(p)
    part = store.create_participant(seed=1)
    store.set_demographics(part["participant"], {"age": "30"}, 1.0)
    sid = part["sessions"][1]["session"]
    for k in range(3):
        store.add_trial(Trial(session_id=sid, participant_id=part["participant"], case_no=part["sessions"][1]["case"],
                              trial=k, station=k, reward=1.0, start_time=1.0, press_time=2.0, user_arrival_time=3.0,
                              completion_time=4.0, distance=5))
    store.conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    store.close()
    return p.read_bytes()


def _read_study(p: Path) -> None:
    from mrsched.study.storage import StudyStore

    store = StudyStore(p)
    try:
        for part in store.participants():
            for s in part["sessions"]:
                store.session_trials(s["session"])
        store.export_csv()
    finally:
        store.close()


SQL_VALUES = st.one_of(st.none(), st.integers(-(2**63), 2**63 - 1), st.floats(allow_nan=False), st.text(max_size=10),
                       st.binary(max_size=6), st.sampled_from(["[1,", "{}", "[]", "abc", "9", "null"]))


@FUZZ
@given(st.data())
def test_study_database_reader_loads_or_refuses_in_one_line(study_db, tmp_path_factory, data):
    p = tmp_path_factory.mktemp("db") / "study.db"
    if data.draw(st.booleans()):
        p.write_bytes(data.draw(mutated_bytes(study_db)))
    else:
        p.write_bytes(study_db)
        conn = sqlite3.connect(p)
        table = data.draw(st.sampled_from(["meta", "participants", "sessions", "trials"]))
        cols = [r[1] for r in conn.execute(f"PRAGMA table_info({table})")]
        col = data.draw(st.sampled_from(cols))
        try:
            conn.execute("PRAGMA ignore_check_constraints = 1")
            conn.execute("PRAGMA foreign_keys = 0")
            conn.execute(f"UPDATE {table} SET {col} = ? WHERE rowid = (SELECT MIN(rowid) FROM {table})",
                         (data.draw(SQL_VALUES),))
            conn.commit()
        except sqlite3.DatabaseError:  # a NOT NULL or UNIQUE column refused it: the file stays valid
            pass
        conn.close()
    read_or_refuse(lambda: _read_study(p), "study database")


# --- the same through the command line: exit 2, one line, no traceback --------------------------------------------
def _mrsched(*args: str):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, timeout=120)


def test_each_reader_through_the_cli_is_exit_2_and_one_line(tmp_path, saved_run, study_db):
    d, rec, cmds = saved_run
    bad_map = tmp_path / "bad.map"
    bad_map.write_bytes(b"\x80" + MAP8[1:])
    no_agents = tmp_path / "none.scen"
    no_agents.write_text("version 1\n")
    good_map = tmp_path / "m.map"
    good_map.write_bytes(MAP8)
    bad_toml = tmp_path / "bad.toml"
    bad_toml.write_bytes(b"name = \"\xff\"\n")
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({**rec, "tasks": 10**12}))
    bad_db = tmp_path / "bad.db"
    bad_db.write_bytes(study_db[:3000])
    cases = [
        (["plan", "--map", str(bad_map), "--scen", str(no_agents)], "not UTF-8"),
        (["plan", "--map", str(good_map), "--scen", str(no_agents)], "no agents"),
        (["scenario", "generate", "--map", str(bad_map), "--robots", "2", "--pickups", "1", "--drops", "1",
          "--out", str(tmp_path / "x.toml")], "not UTF-8"),
        (["scenario", "check", str(bad_toml)], "not UTF-8"),
        (["run", "--replay", str(run), "--out", str(tmp_path / "out")], "tasks: must be an integer in [1, 100000]"),
        (["study", "admin", "list", "--db", str(bad_db)], "study database"),
    ]
    for args, what in cases:
        p = _mrsched(*args)
        assert p.returncode == 2, (args, p.stderr)
        assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1, (args, p.stderr)
        assert what in p.stderr, (args, p.stderr)
    assert not (tmp_path / "out").exists() and not (tmp_path / "x.toml").exists()
