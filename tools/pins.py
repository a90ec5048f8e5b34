"""Exact pins for every environment ``./run`` installs (standard library only).

Each lane has a top-level file ``requirements-<lane>.in`` (what we depend on, loose where
a newer version is welcome) and a lock ``requirements-<lane>.txt`` (every installed
package, ``==`` everywhere, pip itself included). Installs read only the lock, so a fresh
machine gets exactly what the suite last passed with; ``./run upgrade`` is the one way the
lock moves.

    python tools/pins.py lock requirements-dev.in requirements-dev.txt   # resolve newest
    python tools/pins.py check VENV_PYTHON requirements-dev.txt          # installed == lock
    python tools/pins.py pip requirements-dev.txt                        # the pinned pip

``tools/build.py`` reads the bundled wheels' versions from the dev lock (``pinned``).
"""
import datetime
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEV_LOCK = ROOT / "requirements-dev.txt"


class PinError(Exception):
    pass


def normalise(name):
    """PEP 503 name: ``Cython`` and ``cython``, ``splipy_core`` and ``splipy-core`` match."""
    return re.sub(r"[-_.]+", "-", name).lower()


def read_pins(lock):
    """``{normalised name: version}`` of a lock file; any line that is not ``name==version``
    (comments and blanks aside) is an error, so a loose requirement cannot slip in."""
    pins = {}
    for number, raw in enumerate(Path(lock).read_text().splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        match = re.fullmatch(r"([A-Za-z0-9][A-Za-z0-9._-]*)==([A-Za-z0-9.+!_-]+)", line)
        if not match:
            raise PinError(f"{lock}:{number}: not an exact pin: {raw.strip()!r}")
        pins[normalise(match.group(1))] = match.group(2)
    return pins


def pinned(name, lock=DEV_LOCK):
    """The requirement ``name==version`` exactly as the lock pins it."""
    pins = read_pins(lock)
    try:
        return f"{name}=={pins[normalise(name)]}"
    except KeyError:
        raise PinError(f"{Path(lock).name} pins no {name}") from None


def installed(python):
    """``{normalised name: version}`` of what ``python``'s environment has, pip included."""
    out = subprocess.run([str(python), "-m", "pip", "list", "--format=freeze",
                          "--disable-pip-version-check"], capture_output=True, text=True, check=True)
    found = {}
    for line in out.stdout.splitlines():
        if "==" in line:
            name, version = line.split("==", 1)
            found[normalise(name)] = version.strip()
    # venv's own bootstrap packages are not ours to pin (setuptools comes with Python 3.11)
    found.pop("setuptools", None)
    return found


def differences(python, lock):
    """Lines saying where ``python``'s environment differs from the lock (empty: equal)."""
    want, have = read_pins(lock), installed(python)
    lines = []
    for name in sorted(set(want) | set(have)):
        if want.get(name) != have.get(name):
            lines.append(f"{name}: lock {want.get(name, '-')}, installed {have.get(name, '-')}")
    return lines


def lock(top_level, lock_file, python=sys.executable):
    """Resolve ``top_level`` to the newest versions in a throw-away venv of ``python`` and
    write every installed package, pinned, to ``lock_file``. Returns (old, new) pins."""
    top_level, lock_file = Path(top_level), Path(lock_file)
    try:
        old = read_pins(lock_file) if lock_file.exists() else {}
    except PinError:  # a loose file from before the locks: everything counts as moved
        old = {}
    with tempfile.TemporaryDirectory() as tmp:
        env_dir = Path(tmp) / "venv"
        subprocess.run([str(python), "-m", "venv", str(env_dir)], check=True)
        env_python = env_dir / "bin" / "python"
        pip = [str(env_python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
        subprocess.run(pip + ["--upgrade", "pip"], check=True)
        subprocess.run(pip + ["-r", str(top_level)], check=True)
        new = installed(env_python)
    header = [f"# Exact pins for {top_level.name}, resolved by `./run upgrade` on "
              f"{datetime.date.today().isoformat()}.",
              "# Every install reads only this file; edit the .in file and run ./run upgrade,",
              "# do not edit the pins by hand.",
              "pip==" + new.pop("pip")]
    lock_file.write_text("\n".join(header + [f"{name}=={new[name]}" for name in sorted(new)]) + "\n")
    return old, read_pins(lock_file)


def report(old, new):
    """Lines naming what an upgrade moved."""
    return [f"  {name}: {old.get(name, '-')} -> {new.get(name, '-')}"
            for name in sorted(set(old) | set(new)) if old.get(name) != new.get(name)]


def main(argv):
    try:
        if argv[:1] == ["lock"] and len(argv) == 3:
            old, new = lock(argv[1], argv[2])
            moved = report(old, new)
            print(f"pins: {argv[2]}: " + (f"{len(moved)} moved" if moved else "unchanged"))
            print("\n".join(moved)) if moved else None
            return 0
        if argv[:1] == ["check"] and len(argv) == 3:
            lines = differences(argv[1], argv[2])
            if lines:
                print(f"pins: the environment differs from {argv[2]}:\n  " + "\n  ".join(lines),
                      file=sys.stderr)
                return 1
            return 0
        if argv[:1] == ["pip"] and len(argv) == 2:
            print(pinned("pip", argv[1]))
            return 0
    except PinError as error:
        print(f"pins: error: {error}", file=sys.stderr)
        return 1
    print(__doc__.split("\n\n")[1], file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
