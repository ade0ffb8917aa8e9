"""A built wheel carries generated/ and simulates without the source tree.

The wheel is built offline (no build isolation; setuptools and wheel come with the test
extra) from a copy of the project's packaged files, so the checkout stays clean.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGED = ("pyproject.toml", "README.md", "monopod", "generated")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src, out = tmp_path_factory.mktemp("src"), tmp_path_factory.mktemp("wheel")
    for name in PACKAGED:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        else:
            shutil.copy2(ROOT / name, src / name)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "--no-index", "-q", "-w", str(out), str(src)],
                   check=True, capture_output=True, timeout=300)
    return next(out.glob("monopod-*.whl"))


def test_the_wheel_ships_every_generated_file(wheel):
    manifest = json.loads((ROOT / "generated" / "manifest.json").read_text())
    files = {"manifest.json", "DERIVATION.md", manifest["c_source"]}
    files |= {f for entry in manifest["functions"].values() for f in entry["files"].values()}
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {f"monopod/generated/{f}" for f in files} <= names
    assert not any(n.startswith(("derive/", "tests/", "generated/")) for n in names)


def test_an_installed_wheel_simulates_outside_the_source_tree(wheel, tmp_path):
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q",
                    "--target", str(site), str(wheel)], check=True, capture_output=True,
                   timeout=300)
    script = (
        "import monopod, monopod.functions as f\n"
        "from monopod import sim as S\n"
        "from monopod.params import FIG4_GROUND\n"
        "r = S.simulate_drop(1.0, 0.5, FIG4_GROUND, 0.5, options=S.SimOptions())\n"
        "print(monopod.__file__); print(f.GENERATED); print(len(r.event_times('touchdown')))\n")
    # The session's compile cache is kept: the compiled library is keyed by the manifest's
    # hash, the same in the wheel (its generated files are the tree's, byte for byte,
    # checked below), so compiling it again (~7 s) would test only the compiler; compiling
    # into an empty cache is tests/test_functions.py's.
    env = {k: v for k, v in os.environ.items() if k != "MONOPOD_GENERATED"}
    env.update(PYTHONPATH=str(site))
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env, check=True,
                          capture_output=True, text=True, timeout=300)
    module, generated, touchdowns = done.stdout.split()
    assert Path(module).is_relative_to(site) and Path(generated) == site / "monopod" / "generated"
    assert int(touchdowns) >= 1
    for path in (ROOT / "generated").iterdir():
        assert (Path(generated) / path.name).read_bytes() == path.read_bytes(), path.name
