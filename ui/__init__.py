"""Blender UI: the Freeform sidebar panel, the Object menu entry and the add-on preferences.

Loaded in phase 1 of the registration (see the root ``__init__``), so nothing here may
import the bundled wheels; the panel reports them as missing instead.
"""
