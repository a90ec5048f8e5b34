"""The newer operators say what to select when their poll fails (issue 14: Blender's
generic "poll() failed, context is incorrect" says nothing)."""
import bpy
import pytest

CASES = {
    "to_bezier": "Select a curve to convert to Bézier",
    "paper_layout": "Select a NURBS surface to lay out on paper",
    "toolpath": "Select a NURBS surface to mill",
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_poll_says_what_to_select(freeform, name):
    mesh = bpy.data.objects.new("Cube", bpy.data.meshes.new("Cube"))
    bpy.context.scene.collection.objects.link(mesh)
    mesh.select_set(True)
    with pytest.raises(RuntimeError) as info:
        getattr(bpy.ops.freeform, name)()
    assert CASES[name] in str(info.value) and "context is incorrect" not in str(info.value)
