"""MovingAI .map/.scen readers and the visualiser output format."""

import pytest

from mrsched.errors import InputError
from mrsched.world.movingai import format_paths, parse_map, read_map, read_scen

MAP = "type octile\nheight 2\nwidth 3\nmap\n.@.\n...\n"


def _scen(tmp_path, rows, w=3, h=2):
    text = "version 1\n" + "".join(f"0\tm.map\t{w}\t{h}\t{sx}\t{sy}\t{gx}\t{gy}\t{ln}\n" for sx, sy, gx, gy, ln in rows)
    p = tmp_path / "m.scen"
    p.write_text(text)
    return p


def test_parse_map_cells_and_coordinates():
    g = parse_map(MAP)
    assert (g.width, g.height) == (3, 2)
    assert not g.free[1] and g.free[0] and g.free[5]
    assert g.xy(5) == (2, 1)


@pytest.mark.parametrize("text,what", [
    ("height 2\nwidth 3\n", "missing 'map'"),
    ("height 2\nwidth 3\n.@.\n", "malformed header"),
    ("type octile\nheight 2\nmap\n.@.\n...\n", "width"),
    ("type octile\nheight 3\nwidth 3\nmap\n.@.\n...\n", "expected 3 rows"),
    ("type octile\nheight 2\nwidth 3\nmap\n.@\n...\n", "row 0"),
    ("type octile\nheight 2\nwidth 3\nmap\n.x.\n...\n", "unknown cell"),
])
def test_malformed_maps_raise_input_error(text, what):
    with pytest.raises(InputError, match=what):
        parse_map(text)


def test_read_scen_first_rows_and_octile_length_kept_aside(tmp_path):
    g = parse_map(MAP)
    p = _scen(tmp_path, [(0, 0, 2, 1, 3.41421356), (2, 0, 0, 1, 3.41421356), (1, 1, 2, 0, 1.41421356)])
    es = read_scen(p, g, 2)
    assert [(e.start, e.goal) for e in es] == [(0, 5), (2, 3)]
    # the file's 8-connected length is not the 4-connected optimum
    assert es[0].octile_length != g.distance(es[0].start, es[0].goal) == 3
    assert len(read_scen(p, g)) == 3


def test_read_scen_errors(tmp_path):
    g = parse_map(MAP)
    with pytest.raises(InputError, match="asked for 5 agents"):
        read_scen(_scen(tmp_path, [(0, 0, 2, 1, 1.0)]), g, 5)
    with pytest.raises(InputError, match="not a free cell"):
        read_scen(_scen(tmp_path, [(1, 0, 2, 1, 1.0)]), g, 1)
    with pytest.raises(InputError, match="map is 3x2"):
        read_scen(_scen(tmp_path, [(0, 0, 2, 1, 1.0)], w=4), g, 1)
    with pytest.raises(InputError, match="cannot read"):
        read_scen(tmp_path / "missing.scen", g, 1)
    with pytest.raises(InputError, match="at least 1"):
        read_scen(_scen(tmp_path, [(0, 0, 2, 1, 1.0)]), g, 0)
    with pytest.raises(InputError, match="9 fields"):
        (tmp_path / "bad.scen").write_text("version 1\n0\tm.map\t3\t2\t0\n")
        read_scen(tmp_path / "bad.scen", g, 1)
    with pytest.raises(InputError, match="cannot read"):
        read_map(tmp_path / "missing.map")


def test_format_paths_lists_every_agent_every_step():
    g = parse_map(MAP)
    text = format_paths(g, [[0, 3, 4], [5]])
    assert text.splitlines() == ["0:(0,0),(2,1),", "1:(0,1),(2,1),", "2:(1,1),(2,1),"]


def test_public_instances_load(mapf_instance):
    grid, entries = mapf_instance("warehouse-10-20-10-2-1", 1, 150)
    assert len(entries) == 150
    assert len({e.start for e in entries}) == 150
