"""Run inside Blender: import a glTF and report what a Blender user gets.

    blender -b --factory-startup --python tools/blender_probe.py -- FILE.glb OUT.npz [FRAME,FRAME,...]

Writes OUT.npz with ``info`` (JSON: objects, vertex count, shape key names, armature bones, actions and
their frame ranges, the scene's fps), ``rest`` (the mesh's vertices as imported, Blender coordinates) and,
per requested frame, the evaluated mesh (armature and shape keys applied) in world coordinates. Blender 3.4
(Debian 12) runs its glTF importer on Debian's python3-numpy, whose numpy no longer has ``numpy.bool``:
the alias is put back before the importer loads (TECH_NOTES "Real clients for exports").
"""

import json
import sys

import numpy

numpy.bool = bool  # Blender 3.4's importer still uses the removed alias

import bpy  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
path, out = argv[0], argv[1]
frames = [float(x) for x in argv[2].split(",")] if len(argv) > 2 and argv[2] else []
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
objs = list(bpy.context.scene.objects)
meshes = [o for o in objs if o.type == "MESH"]
arms = [o for o in objs if o.type == "ARMATURE"]
mesh = meshes[0]
info = {
    "objects": [[o.name, o.type] for o in objs],
    "n_meshes": len(meshes),
    "n_vertices": len(mesh.data.vertices),
    "shape_keys": [k.name for k in mesh.data.shape_keys.key_blocks] if mesh.data.shape_keys else [],
    "bones": [b.name for b in arms[0].data.bones] if arms else [],
    "armature_modifier": any(m.type == "ARMATURE" for m in mesh.modifiers),
    "actions": [[a.name, list(a.frame_range)] for a in bpy.data.actions],
    "fps": bpy.context.scene.render.fps,
}
res = {}
for f in frames:
    bpy.context.scene.frame_set(int(f), subframe=f - int(f))
    dg = bpy.context.evaluated_depsgraph_get()
    ev = mesh.evaluated_get(dg)
    m = ev.to_mesh()
    co = numpy.empty(len(m.vertices) * 3, dtype=numpy.float64)
    m.vertices.foreach_get("co", co)
    mw = numpy.array(mesh.matrix_world)
    res[f"frame_{f:g}"] = co.reshape(-1, 3) @ mw[:3, :3].T + mw[:3, 3]
    ev.to_mesh_clear()
rest = numpy.empty(len(mesh.data.vertices) * 3)
mesh.data.vertices.foreach_get("co", rest)
numpy.savez(out, info=numpy.array(json.dumps(info)), rest=rest.reshape(-1, 3), **res)
print("probe: wrote", out)
