"""rosbridge/ stands alone: importing every one of its modules loads no mrsched package but errors and types."""

from __future__ import annotations

import json
import subprocess
import sys

from mrsched import rosbridge


def test_rosbridge_imports_nothing_of_mrsched_but_errors_and_types():
    import pkgutil

    mods = [f"mrsched.rosbridge.{m.name}" for m in pkgutil.iter_modules(rosbridge.__path__)]
    assert {"mrsched.rosbridge.hub", "mrsched.rosbridge.server", "mrsched.rosbridge.rosapi"} <= set(mods)
    code = ("import importlib, json, sys\n"
            f"for m in {mods!r}: importlib.import_module(m)\n"
            "print(json.dumps(sorted(n for n in sys.modules if n.startswith('mrsched'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    loaded = json.loads(out.stdout)
    outside = [n for n in loaded if not n.startswith("mrsched.rosbridge") and n not in
               ("mrsched", "mrsched.errors", "mrsched.types")]
    assert outside == [], f"rosbridge/ pulled in {outside}"
