"""The shipped data folders are found from a checkout and from an installed wheel."""

import subprocess
import sys
import zipfile
from pathlib import Path

from harness.paths import data_dir

ROOT = Path(__file__).resolve().parents[1]


def test_checkout_finds_its_own_folders():
    for name in ("scenarios", "policies", "aircraft"):
        assert data_dir(name) == ROOT / name


def test_wheel_carries_the_data_folders(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(tmp_path)], check=True)
    (wheel,) = tmp_path.glob("*.whl")
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        archive.extractall(site)
    assert "harness/data/scenarios/level0.yaml" in names
    assert any(n.startswith("harness/data/aircraft/") for n in names)
    assert any(n.startswith("harness/data/policies/") for n in names)
    # Run from outside the checkout with only the unpacked wheel on the path.
    code = ("import harness, harness.paths as p; from harness.world.scenario import load_scenario;"
            "print(harness.__file__); print(p.data_dir('scenarios')); print(load_scenario('level3').level)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                          env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stderr
    module, scenarios, level = proc.stdout.split()
    assert module.startswith(str(site)) and scenarios == str(site / "harness" / "data" / "scenarios")
    assert level == "3"
