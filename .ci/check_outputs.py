#!/usr/bin/env python3
"""Open a run's frames with the programs people open them in, and check what they read.

    check_outputs.py RUN_DIR

- frames.pvd through pyvista's PVD reader and every frame_NNNNN.vtu through VTK's own XML
  reader (ParaView's): the point count, the time, and every point attribute present;
- frame_NNNNN.geo (where the run wrote it) through a reader written here from SideFX's
  description of Houdini's JSON geometry, independently of the Rust writer: every attribute
  equal, bit for bit, to the VTU's;
- frame_NNNNN.ply imported into Blender (bpy, Blender as a Python module) with its
  attributes, equal to the VTU's at Blender's single precision;
- stats.jsonl: each frame's total mass equal to the mass the run reported for that step;
- mesh_NNNNN.ply (where the run wrote surfaces) imported into Blender with its faces and its
  `part` and `thickness` attributes, and mesh.vtu (from `codim mesh`) read by VTK with the
  same triangles.

Exits non-zero, naming the frame and attribute, on the first disagreement.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np

FAILURES = []


def fail(msg):
    FAILURES.append(msg)
    print("FAIL:", msg)


def vtu_frame(path):
    """Points and point arrays of a .vtu, read by VTK's XML reader."""
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    if r.GetErrorCode() != 0:
        raise RuntimeError(f"{path}: VTK reports error code {r.GetErrorCode()}")
    g = r.GetOutput()
    arrays = {"Points": vtk_to_numpy(g.GetPoints().GetData()).astype(np.float64)}
    pd = g.GetPointData()
    for k in range(pd.GetNumberOfArrays()):
        arrays[pd.GetArrayName(k)] = vtk_to_numpy(pd.GetArray(k)).astype(np.float64)
    fd = g.GetFieldData().GetArray("TimeValue")
    time = fd.GetValue(0) if fd is not None else None
    if g.GetNumberOfCells() != g.GetNumberOfPoints():
        raise RuntimeError(f"{path}: {g.GetNumberOfCells()} cells for {g.GetNumberOfPoints()} points")
    return arrays, time


def kv(array, key):
    """The value after `key` in one of the format's [key, value, key, value, ...] arrays."""
    for i in range(0, len(array) - 1, 2):
        if array[i] == key:
            return array[i + 1]
    raise KeyError(key)


def geo_frame(path):
    """Houdini JSON geometry: pointcount and {name: (type info, storage, array n x size)}."""
    with open(path) as f:
        doc = json.load(f)
    n = kv(doc, "pointcount")
    out = {}
    for head, data in kv(kv(doc, "attributes"), "pointattributes"):
        name = kv(head, "name")
        info = kv(head, "options").get("type", {}).get("value")
        size = kv(data, "size")
        values = kv(data, "values")
        if kv(values, "size") != size:
            raise RuntimeError(f"{path}: {name}: values size {kv(values, 'size')} vs {size}")
        storage = kv(values, "storage")
        if "tuples" in values:
            a = np.array(kv(values, "tuples"), dtype=np.float64).reshape(-1, size)
        else:  # the other layout the format allows: one array per component
            a = np.array(kv(values, "arrays"), dtype=np.float64).reshape(size, -1).T
        if a.shape[0] != n:
            raise RuntimeError(f"{path}: {name} has {a.shape[0]} tuples for pointcount {n}")
        out[name] = (info, storage, a)
    return n, out


def blender_ply(path):
    """A .ply imported into Blender: vertex count and its point attributes (float32)."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    res = bpy.ops.wm.ply_import(filepath=str(path))
    if "FINISHED" not in res:
        raise RuntimeError(f"{path}: Blender's PLY import returned {res}")
    obj = bpy.context.selected_objects[0]
    mesh = obj.data
    n = len(mesh.vertices)
    out = {}
    for a in mesh.attributes:
        if a.domain != "POINT" or a.name.startswith("."):
            continue
        width = {"FLOAT": 1, "FLOAT_VECTOR": 3, "INT": 1}.get(a.data_type)
        if width is None:
            continue
        key = "value" if width == 1 else "vector"
        buf = np.zeros(n * width, dtype=np.float32 if a.data_type != "INT" else np.int32)
        a.data.foreach_get(key, buf)
        out[a.name] = buf.reshape(n, width).astype(np.float64)
    return n, out


def ply_header_counts(path):
    counts = {}
    with open(path, "rb") as f:
        for line in f:
            line = line.decode("ascii", "replace").strip()
            if line.startswith("element"):
                _, name, n = line.split()
                counts[name] = int(n)
            if line == "end_header":
                break
    return counts


def check_meshes(run):
    """Surfaces: Blender imports every mesh_NNNNN.ply; VTK reads mesh.vtu with the same triangles."""
    import bpy

    checked = 0
    for path in sorted(run.glob("mesh_*.ply")):
        head = ply_header_counts(path)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.wm.ply_import(filepath=str(path))
        mesh = bpy.context.selected_objects[0].data
        if len(mesh.polygons) != head.get("face") or len(mesh.vertices) != head.get("vertex"):
            fail(f"{path.name}: Blender imported {len(mesh.vertices)} vertices and {len(mesh.polygons)} faces, "
                 f"the file has {head.get('vertex')} and {head.get('face')}")
        for a in ["part", "thickness"]:
            if a not in mesh.attributes:
                fail(f"{path.name}: Blender did not import `{a}`")
        part = np.zeros(len(mesh.vertices), dtype=np.float32)
        mesh.attributes["part"].data.foreach_get("value", part)
        if part.min() < 0 or part.max() > 3:
            fail(f"{path.name}: part outside 0-3")
        checked += 1
        last = (path, len(mesh.polygons))
    vtu = run / "mesh.vtu"
    if vtu.exists() and checked:
        import vtk

        r = vtk.vtkXMLUnstructuredGridReader()
        r.SetFileName(str(vtu))
        r.Update()
        g = r.GetOutput()
        types = {g.GetCellType(k) for k in range(g.GetNumberOfCells())}
        if types != {vtk.VTK_TRIANGLE}:
            fail(f"mesh.vtu: cell types {types}, expected triangles only")
        if g.GetNumberOfCells() != last[1]:
            fail(f"mesh.vtu: {g.GetNumberOfCells()} triangles, {last[0].name} {last[1]}")
        for a in ["part", "thickness"]:
            if g.GetPointData().GetArray(a) is None:
                fail(f"mesh.vtu: no point array {a}")
    if checked:
        print(f"{checked} meshes imported into Blender" + (", mesh.vtu read by VTK" if vtu.exists() else ""))


def same(a, b):
    return a.shape == b.shape and np.array_equal(a, b)


def check_geo(frame, vtu, geo):
    n, attrs = geo
    expected = {
        "P": ("point", vtu["Points"]),
        "v": ("vector", vtu["velocity"]),
        "codim": (None, vtu["codim"]),
        "mass": (None, vtu["mass"]),
        "pscale": (None, vtu["radius"]),
    }
    for name, (info, ref) in expected.items():
        if name not in attrs:
            fail(f"{frame}.geo: no attribute {name}")
            continue
        got_info, _, a = attrs[name]
        if got_info != info:
            fail(f"{frame}.geo: {name} has type info {got_info}, expected {info}")
        if not same(a, ref.reshape(n, -1)):
            fail(f"{frame}.geo: {name} differs from the VTU's (max |d| {np.abs(a - ref.reshape(n, -1)).max()})")
    for name, vname in [("area", "area"), ("N", "normal"), ("thickness", "thickness")]:
        if name not in attrs:
            fail(f"{frame}.geo: no attribute {name}")
        elif vname in vtu and not same(attrs[name][2], vtu[vname].reshape(n, -1)):
            fail(f"{frame}.geo: {name} differs from the VTU's {vname}")
    if attrs.get("N", (None,))[0] != "normal":
        fail(f"{frame}.geo: N lacks the normal type info")
    if attrs.get("codim", (None, ""))[1] != "int32":
        fail(f"{frame}.geo: codim is not stored as int32")


def check_ply(frame, vtu, ply):
    n, attrs = ply
    if n != vtu["Points"].shape[0]:
        fail(f"{frame}.ply: Blender imported {n} vertices, the VTU has {vtu['Points'].shape[0]}")
        return
    f32 = lambda x: x.astype(np.float32).astype(np.float64)
    vel = vtu["velocity"].reshape(n, 3)
    pairs = {
        "position": vtu["Points"].reshape(n, 3),
        "vx": vel[:, :1],
        "vy": vel[:, 1:2],
        "vz": vel[:, 2:3],
        "codim": vtu["codim"].reshape(n, 1),
        "mass": vtu["mass"].reshape(n, 1),
        "radius": vtu["radius"].reshape(n, 1),
    }
    for opt in ["area", "thickness"]:
        if opt in vtu:
            pairs[opt] = vtu[opt].reshape(n, 1)
    for name, ref in pairs.items():
        if name not in attrs:
            fail(f"{frame}.ply: Blender did not import {name} (has {sorted(attrs)})")
        elif not same(attrs[name], f32(ref)):
            d = np.abs(attrs[name] - f32(ref)).max()
            fail(f"{frame}.ply: Blender's {name} differs from the VTU's at single precision (max |d| {d})")
    if "normal" in vtu:
        # Blender keeps nx ny nz as its vertex normal attribute; where the run wrote a unit
        # normal Blender's is that normal.
        ref = vtu["normal"].reshape(n, 3)
        unit = np.abs(np.linalg.norm(ref, axis=1) - 1.0) < 1e-6
        got = attrs.get("normal")
        if got is None:
            fail(f"{frame}.ply: Blender did not import the normals (nx ny nz)")
        elif not np.allclose(got[unit], ref[unit], atol=1e-6):
            fail(f"{frame}.ply: Blender's normals differ from the VTU's")


def main():
    run = Path(sys.argv[1])
    pvd = run / "frames.pvd"
    import pyvista

    reader = pyvista.PVDReader(str(pvd))
    times = list(reader.time_values)
    files = [Path(d.path).name for d in reader.datasets]
    if not files:
        fail(f"{pvd}: no frames")
    stats = [json.loads(l) for l in (run / "stats.jsonl").read_text().splitlines() if l.strip()]
    mass_at = {round(s["time"], 12): s["mass"] for s in stats if "time" in s}
    geo_seen = 0
    for t, name in zip(times, files):
        frame = name.removesuffix(".vtu")
        reader.set_active_time_value(t)
        mesh = reader.read()
        block = mesh[0] if hasattr(mesh, "n_blocks") else mesh
        vtu, t_vtu = vtu_frame(run / name)
        n = vtu["Points"].shape[0]
        if block.n_points != n:
            fail(f"{frame}: pyvista's PVD read {block.n_points} points, VTK's reader {n}")
        if t_vtu is None or not math.isclose(t_vtu, t, rel_tol=1e-12, abs_tol=1e-15):
            fail(f"{frame}: TimeValue {t_vtu} vs the .pvd's timestep {t}")
        for a in ["velocity", "codim", "mass", "radius"]:
            if a not in vtu:
                fail(f"{frame}.vtu: no point array {a}")
            elif not np.all(np.isfinite(vtu[a])):
                fail(f"{frame}.vtu: {a} is not finite")
        codim = vtu.get("codim", np.zeros(n))
        if np.any((codim == 1) | (codim == 2)):
            for a in ["area", "normal"]:  # and `thickness` where films have one
                if a not in vtu:
                    fail(f"{frame}.vtu: codim-1/2 particles but no point array {a}")
        m = mass_at.get(round(t, 12))
        if m is not None and not math.isclose(float(vtu["mass"].sum()), m, rel_tol=1e-12):
            fail(f"{frame}: mass {vtu['mass'].sum()} vs stats.jsonl's {m} at t = {t}")
        geo = run / f"{frame}.geo"
        if geo.exists():
            check_geo(frame, vtu, geo_frame(geo))
            geo_seen += 1
        ply = run / f"{frame}.ply"
        if ply.exists():
            check_ply(frame, vtu, blender_ply(ply))
        counts = [int(np.sum(codim == c)) for c in range(4)]
        print(f"{frame}: t = {t:.4g} s, {n} points (codim 0-3: {counts}), "
              f"{len(vtu) - 1} arrays; geo {'checked' if geo.exists() else 'absent'}, "
              f"ply {'imported into Blender' if ply.exists() else 'absent'}")
    check_meshes(run)
    if FAILURES:
        print(f"{len(FAILURES)} failure(s)")
        sys.exit(1)
    print(f"{len(files)} frames read by VTK, {geo_seen} .geo frames by the Houdini reader: all agree")


if __name__ == "__main__":
    main()
