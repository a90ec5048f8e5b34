"""tools/pins.py: locks hold only exact pins, and the check names every difference."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.append(str(ROOT / "tools"))
import pins  # noqa: E402

LOCKS = [ROOT / "requirements-dev.txt", ROOT / "requirements-np2.txt"]


@pytest.mark.parametrize("lock", LOCKS, ids=lambda p: p.name)
def test_committed_locks_pin_everything_exactly(lock):
    found = pins.read_pins(lock)
    assert "pip" in found and "numpy" in found and "manifold3d" in found and "trimesh" in found
    top_level = lock.with_suffix(".in").read_text().splitlines()
    names = {pins.normalise(line.split("#")[0].strip().split("==")[0].split(">")[0].split("<")[0])
             for line in top_level if line.split("#")[0].strip()}
    assert names <= set(found), f"{lock.name} lacks {names - set(found)}"


def test_loose_lines_are_refused(tmp_path):
    lock = tmp_path / "requirements.txt"
    lock.write_text("# header\nnumpy==1.26.4\ntrimesh\n")
    with pytest.raises(pins.PinError, match=r"requirements.txt:3: not an exact pin: 'trimesh'"):
        pins.read_pins(lock)
    lock.write_text("numpy>=1.26\n")
    with pytest.raises(pins.PinError, match="not an exact pin"):
        pins.read_pins(lock)


def test_names_are_compared_normalised(tmp_path):
    lock = tmp_path / "r.txt"
    lock.write_text("Cython==3.0\nsplipy_core==1.0\n")
    assert pins.read_pins(lock) == {"cython": "3.0", "splipy-core": "1.0"}
    assert pins.pinned("Splipy.Core", lock) == "Splipy.Core==1.0"
    with pytest.raises(pins.PinError, match="pins no shapely"):
        pins.pinned("shapely", lock)


def test_this_environment_equals_one_of_the_locks():
    """What ./run installed is exactly a lock (the check ./run makes after installing)."""
    results = [pins.differences(sys.executable, lock) for lock in LOCKS]
    assert any(not lines for lines in results), results


def test_check_passes_on_its_own_lock_and_names_a_difference(tmp_path):
    (own,) = [lock for lock in LOCKS if not pins.differences(sys.executable, lock)]
    check = [sys.executable, str(ROOT / "tools" / "pins.py"), "check", sys.executable]
    assert subprocess.run(check + [str(own)], capture_output=True).returncode == 0
    lock = tmp_path / "r.txt"
    lock.write_text(re.sub(r"(?m)^pytest==.*$", "pytest==0.0.0", own.read_text()))
    out = subprocess.run(check + [str(lock)], capture_output=True, text=True)
    assert out.returncode == 1
    assert f"pytest: lock 0.0.0, installed {pins.read_pins(own)['pytest']}" in out.stderr


def test_upgrade_report_names_what_moved():
    lines = pins.report({"numpy": "1.26.4", "gone": "1.0"}, {"numpy": "2.0.0", "new": "3"})
    assert lines == ["  gone: 1.0 -> -", "  new: - -> 3", "  numpy: 1.26.4 -> 2.0.0"]
