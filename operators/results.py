"""Where results live: the "Freeform" collection, one result per (source, kind).

Results are objects tagged with the custom properties ``freeform_source`` (the source
object's name) and ``freeform_kind`` (what was computed: "offset", "curvature", ...).
Rerunning an analysis replaces the previous result of the same kind for the same source;
the source object itself is never touched (house style: results in their own collection,
rerunning replaces, sources never modified).
"""
import re

import bpy

COLLECTION_NAME = "Freeform"
SOURCE_KEY = "freeform_source"
KIND_KEY = "freeform_kind"
_MARK_KEY = "freeform_results"  # marks the collection as ours


def result_collection(scene):
    """The scene's "Freeform" collection, created and linked under the scene collection
    when missing (an unlinked one of ours in ``bpy.data`` is relinked)."""
    for coll in scene.collection.children_recursive:
        if coll.get(_MARK_KEY) or coll.name == COLLECTION_NAME:
            return coll
    coll = None
    for candidate in bpy.data.collections:
        if candidate.get(_MARK_KEY) and candidate.library is None:
            coll = candidate
            break
    if coll is None:
        coll = bpy.data.collections.new(COLLECTION_NAME)
        coll[_MARK_KEY] = True
    scene.collection.children.link(coll)
    return coll


def find_results(scene, source_name, kind=None):
    """Result objects of ``source_name`` in the scene (of one ``kind`` if given)."""
    return [ob for ob in scene.objects
            if ob.get(SOURCE_KEY) == source_name and (kind is None or ob.get(KIND_KEY) == kind)]


def _remove_object(ob):
    """Remove an object and its data when nothing else uses that data."""
    data = ob.data
    bpy.data.objects.remove(ob, do_unlink=True)
    if data is not None and data.users == 0:
        for cls, store in ((bpy.types.Mesh, bpy.data.meshes),
                           (bpy.types.Curve, bpy.data.curves)):
            if isinstance(data, cls):
                store.remove(data)
                break


def _base_name(name):
    match = re.fullmatch(r"(.*)\.\d{3,}", name)
    return match.group(1) if match else name


def replace_result(scene, source_name, kind, new_object):
    """Make ``new_object`` the one result of ``kind`` for ``source_name``.

    Tags it, links it into the result collection when it is in no collection yet, and
    removes any earlier result of the same (source, kind) in the scene together with its
    orphaned data; the new object then takes over the old one's name when Blender had to
    suffix it ("X.001" -> "X"). The object named ``source_name`` is never removed."""
    old_names = []
    for ob in find_results(scene, source_name, kind):
        if ob == new_object or ob.name == source_name:
            continue
        old_names.append(ob.name)
        _remove_object(ob)
    new_object[SOURCE_KEY] = source_name
    new_object[KIND_KEY] = kind
    if not new_object.users_collection:
        result_collection(scene).objects.link(new_object)
    base = _base_name(new_object.name)
    if base != new_object.name and base in old_names and base not in bpy.data.objects:
        new_object.name = base
        if new_object.data is not None and new_object.data.users == 1:
            new_object.data.name = base
    return new_object


def remove_results(scene, source_name, kind_prefix):
    """Remove the results of ``source_name`` whose kind starts with ``kind_prefix`` (an
    exact kind is its own prefix), with their orphaned data: e.g. a fold report that no
    longer applies after a rerun. The source object is never removed."""
    for ob in find_results(scene, source_name):
        if ob.name != source_name and str(ob.get(KIND_KEY, "")).startswith(kind_prefix):
            _remove_object(ob)
