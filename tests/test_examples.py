"""The examples/ scripts run, small (MONOPOD_EXAMPLE_SMALL=1), and write what they say;
they import monopod only through the facade; each opens with the docstring the gallery
(`make docs`) titles it by, then percent cells."""
import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
WRITES = {"first_simulation.py": ("first_run.png", "first_run.gif"),
          "custom_terrain.py": ("custom_terrain.png", "custom_terrain.gif"),
          "optimal_stride.py": ("stride.gif",),
          "sweep_map.py": ("sweep_map.png",),
          "animation_still.py": ("still.gif", "still.png")}


def test_every_example_is_listed():
    assert sorted(p.name for p in EXAMPLES) == sorted(WRITES)


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_small(script, tmp_path):
    env = {**os.environ, "MONOPOD_EXAMPLE_SMALL": "1", "MONOPOD_EXAMPLE_OUT": str(tmp_path),
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
           "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    for name in WRITES[script.name]:
        assert (tmp_path / name).stat().st_size > 0, name


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_is_in_percent_cells_and_uses_the_facade(script):
    text = script.read_text()
    docstring = ast.get_docstring(ast.parse(text), clean=False)
    assert text.startswith('"""') and docstring, f"{script.name}: no docstring first"
    title, underline = docstring.strip().splitlines()[:2]
    assert underline == "=" * len(title), f"{script.name}: the title's underline"
    assert text.count("\n# %%") >= 3
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("monopod"):
            assert node.module == "monopod", f"{script.name}: from {node.module} import ..."
        if isinstance(node, ast.Import):
            assert not any(a.name.startswith("monopod") for a in node.names), script.name
