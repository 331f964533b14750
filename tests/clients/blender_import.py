"""Run by Blender's own Python (the bpy package), not by pytest: imports a run's USD stage the way
File > Import > Universal Scene Description does and writes what Blender made of it as JSON.

    python blender_import.py STAGE.usdc OUT.json FRAME [FRAME...]

For each object: its type, its modifiers and its point attributes; for each FRAME (the scene set to
it, the cache modifiers evaluated) the points of every object and the values of its float point
attributes; and the scene's frame range and frame rate after the import."""

import json
import sys

import bpy
import numpy as np


def _values(attribute) -> list:
    width = 3 if attribute.data_type == "FLOAT_VECTOR" else 1
    out = np.zeros(len(attribute.data) * width, dtype=np.float32)
    attribute.data.foreach_get("vector" if width == 3 else "value", out)
    return out.reshape(-1, width).tolist() if width == 3 else out.tolist()


def main(stage: str, out: str, frames: list[int]) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.wm.usd_import(filepath=stage, set_frame_range=True)
    scene = bpy.context.scene
    report = {"result": sorted(result), "version": bpy.app.version_string,
              "fps": scene.render.fps / scene.render.fps_base,
              "frame_range": [scene.frame_start, scene.frame_end], "objects": {}, "frames": {}}
    for ob in bpy.data.objects:
        attributes = getattr(ob.data, "attributes", None)
        report["objects"][ob.name] = {
            "type": ob.type, "modifiers": [m.type for m in ob.modifiers],
            "attributes": sorted(a.name for a in attributes if a.domain == "POINT" and not a.name.startswith("."))
            if attributes is not None else []}
    for frame in frames:
        scene.frame_set(frame)
        graph = bpy.context.evaluated_depsgraph_get()
        seen = {}
        for ob in bpy.data.objects:
            data = ob.evaluated_get(graph).data
            if getattr(data, "attributes", None) is None:
                continue
            seen[ob.name] = {a.name: _values(a) for a in data.attributes
                             if a.domain == "POINT" and a.data_type in ("FLOAT", "FLOAT_VECTOR")
                             and not a.name.startswith(".")}
        report["frames"][str(frame)] = seen
    with open(out, "w") as file:
        json.dump(report, file)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], [int(f) for f in sys.argv[3:]])
