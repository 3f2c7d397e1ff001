"""benchmarks/ablation.py: the data directory is checked first (exit 2, one line) and the summary is right."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "ablation.py"


def _module():
    spec = importlib.util.spec_from_file_location("ablation_bench", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


def test_missing_data_is_one_line_and_exit_2(tmp_path, monkeypatch):
    monkeypatch.delenv("MRSCHED_MOVINGAI", raising=False)
    p = subprocess.run([sys.executable, str(SCRIPT), "--quick"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "MRSCHED_MOVINGAI" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    p = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--data", str(tmp_path)], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2 and "random-32-32-20.map: no such file" in p.stderr
    assert not (tmp_path / "ablation-planning.md").exists()


def test_summary_counts_unsolved_as_the_limit_and_compares_nodes_on_common_instances():
    mod = _module()

    def run(config, scen, status, rt, nodes, soc):
        return {"map": "m", "search": "cbs", "config": config, "scen": scen, "agents": 30, "status": status,
                "valid": True if status == "solved" else "", "runtime_s": rt, "high_level_expanded": nodes,
                "sum_of_costs": soc}

    base, wdg = mod.CONFIGS[0][1], mod.CONFIGS[1][1]
    runs = [run(base, 1, "solved", 1.0, 100, 50), run(base, 2, "timeout", 10.0, 900, ""),
            run(wdg, 1, "solved", 3.0, 10, 50), run(wdg, 2, "solved", 4.0, 20, 60)]
    rows = {r["config"]: r for r in mod.summarise(runs, 10.0)}
    assert rows[base]["solved"] == 1 and rows[wdg]["solved"] == 2
    assert rows[base]["median_runtime_s"] == 5.5 and rows[wdg]["median_runtime_s"] == 3.5
    assert rows[base]["common"] == rows[wdg]["common"] == 1  # only scenario 1 is solved by both
    assert rows[base]["median_hl_expanded_common"] == 100 and rows[wdg]["median_hl_expanded_common"] == 10
