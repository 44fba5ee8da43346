"""Render a frame of a codim run's surfaces with Blender, headless (bpy, Blender as a Python
module: `pip install bpy`).

    codim run SCENE --out run            # with [output] mesh = true, or afterwards:
    codim mesh run --out run/mesh.ply
    python examples/blender_render.py run/mesh.ply frame.png [--size 960x720] [--samples 32]
    python examples/blender_render.py --short   # CI: the CI scene's last mesh, small and fast

The mesh's per-vertex `part` (0 volume, 1 film, 2 filament, 3 droplet) picks the colour:
water blue for the volume, a pale translucent film, orange rims and filaments, red droplets.
The camera frames the mesh's bounding box from above and to the side; Cycles renders on the
CPU. The script checks that the picture shows the liquid (it fails on an empty frame).
"""

import math
import sys
from pathlib import Path

import bpy
from mathutils import Vector

PART_COLOURS = [
    (0.10, 0.35, 0.85, 1.0),  # volume
    (0.75, 0.90, 0.95, 1.0),  # film
    (0.95, 0.55, 0.10, 1.0),  # filament
    (0.85, 0.10, 0.10, 1.0),  # droplet
]


def material():
    mat = bpy.data.materials.new("codim")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes["Principled BSDF"]
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = "part"
    scale = nodes.new("ShaderNodeMath")
    scale.operation = "DIVIDE"
    scale.inputs[1].default_value = 3.0
    ramp = nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.interpolation = "CONSTANT"
    stops = ramp.color_ramp.elements
    stops[0].position, stops[0].color = 0.0, PART_COLOURS[0]
    stops[1].position, stops[1].color = 0.3, PART_COLOURS[1]
    for pos, col in [(0.6, PART_COLOURS[2]), (0.9, PART_COLOURS[3])]:
        e = stops.new(pos)
        e.color = col
    links.new(attr.outputs["Fac"], scale.inputs[0])
    links.new(scale.outputs[0], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.25
    return mat


def frame_camera(obj):
    corners = [obj.matrix_world @ Vector(c) for c in obj.bound_box]
    lo = Vector([min(c[i] for c in corners) for i in range(3)])
    hi = Vector([max(c[i] for c in corners) for i in range(3)])
    centre, size = (lo + hi) / 2, (hi - lo).length
    cam_data = bpy.data.cameras.new("camera")
    cam_data.lens = 50
    cam = bpy.data.objects.new("camera", cam_data)
    bpy.context.scene.collection.objects.link(cam)
    direction = Vector((1.0, -1.4, 0.9)).normalized()
    cam.location = centre + direction * (1.9 * size)
    track = cam.constraints.new("TRACK_TO")
    track.target = obj
    cam_data.clip_start, cam_data.clip_end = size * 1e-3, size * 100
    bpy.context.scene.camera = cam
    sun_data = bpy.data.lights.new("sun", type="SUN")
    sun_data.energy = 3.0
    sun = bpy.data.objects.new("sun", sun_data)
    sun.rotation_euler = (math.radians(40), math.radians(10), math.radians(30))
    bpy.context.scene.collection.objects.link(sun)


def render(mesh, out, size=(960, 720), samples=32):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    res = bpy.ops.wm.ply_import(filepath=str(mesh))
    if "FINISHED" not in res or not bpy.context.selected_objects:
        raise SystemExit(f"{mesh}: Blender could not import it")
    obj = bpy.context.selected_objects[0]
    if len(obj.data.polygons) == 0:
        raise SystemExit(f"{mesh}: no faces (is it a particle frame rather than a mesh?)")
    if "part" not in obj.data.attributes:
        raise SystemExit(f"{mesh}: no `part` attribute (not a codim mesh?)")
    for poly in obj.data.polygons:
        poly.use_smooth = True
    obj.data.materials.append(material())
    frame_camera(obj)
    scene = bpy.context.scene
    world = bpy.data.worlds.new("world")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.9, 0.9, 0.92, 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.6
    scene.world = world
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(Path(out).resolve())
    bpy.ops.render.render(write_still=True)
    # The picture must show the liquid: pixels that differ from the background.
    img = bpy.data.images.load(str(Path(out).resolve()))
    px = list(img.pixels)
    bg = px[0:3]
    n = len(px) // 4
    differ = sum(
        1
        for k in range(0, len(px), 4)
        if abs(px[k] - bg[0]) + abs(px[k + 1] - bg[1]) + abs(px[k + 2] - bg[2]) > 0.05
    )
    share = differ / n
    print(f"rendered {out}: {size[0]}x{size[1]}, {samples} samples, {len(obj.data.polygons)} triangles, "
          f"{100 * share:.1f}% of the picture is liquid")
    if share < 0.01:
        raise SystemExit(f"{out}: the picture is empty (the camera missed the mesh)")


def main(argv):
    if "--short" in argv:
        mesh = Path("target/ci-outputs/mesh_00002.ply")
        render(mesh, "target/ci-outputs/blender.png", size=(240, 180), samples=4)
        return
    if len(argv) < 2:
        raise SystemExit(__doc__)
    size, samples = (960, 720), 32
    if "--size" in argv:
        w, h = argv[argv.index("--size") + 1].split("x")
        size = (int(w), int(h))
    if "--samples" in argv:
        samples = int(argv[argv.index("--samples") + 1])
    render(Path(argv[0]), argv[1], size, samples)


if __name__ == "__main__":
    main(sys.argv[1:])
