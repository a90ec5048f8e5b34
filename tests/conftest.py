"""Shared test set-up.

Core tests import ``core`` as a top-level package (the repository root is put on
``sys.path``), so they run with a bare Python and numpy, no Blender. Blender tests
live under ``tests/blender`` and import the whole extension as ``freeform``
(see ``tests/blender/conftest.py``).
"""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
