"""``mien info FILE``: what a unit holds: name, duration, keys, which controls move and their ranges.

Faces and rigs get a short summary too (vertices, muscles); other kinds print their schema.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("info", help="describe a unit file (or a preset name): duration, keys, moving controls")
    p.add_argument("file", metavar="FILE")
    p.set_defaults(func=run)


def describe_unit(unit) -> list[str]:  # type: ignore[no-untyped-def]
    """The lines ``mien info`` prints for a unit."""
    from facecore.controls import CONTROLS

    modes = list(unit.interpolation)
    lines = [f"name: {unit.name}"]
    if unit.description:
        lines.append(f"description: {unit.description}")
    if unit.provenance:
        import yaml

        flow = yaml.safe_dump(unit.provenance, default_flow_style=True, sort_keys=False, width=1000).strip()
        lines.append(f"provenance: {flow}")
    lines.append(f"duration: {unit.duration:g} s ({unit.start:g} .. {unit.end:g} s)")
    lines.append(f"keys: {unit.n_keys} at " + ", ".join(f"{t:g}" for t in unit.times[:12])
                 + (" ..." if unit.n_keys > 12 else ""))
    if len(set(modes)) == 1:
        lines.append(f"interpolation: {modes[0]}")
    else:
        more = " ..." if len(modes) > 12 else ""
        lines.append("interpolation: " + (", ".join(modes[:12]) + more if modes else "-"))
    if "muscle" in unit.interpolation:
        p = unit.profile
        lines.append(f"muscle profile: epsilon {p.epsilon:g}, sigma1 {p.sigma1:g}, sigma2 {p.sigma2:g}")
    used = [j for j in range(unit.values.shape[1]) if (unit.values[:, j] != 0).any()]
    moving = set(unit.moving())
    lines.append(f"controls: {len(used)} used, {len(moving)} moving")
    for j in used:
        c = CONTROLS[j]
        col = unit.values[:, j]
        tag = "moves" if j in moving else "held "
        lines.append(f"  {c.name:<22} {tag} {col.min():g} .. {col.max():g}  (range {c.lo:g} .. {c.hi:g} {c.unit})")
    return lines


def describe_face_parts(face) -> list[str]:  # type: ignore[no-untyped-def]
    """The lines ``mien info FACE.yaml`` prints about a face's parts (vertex counts) and, for a face rigged
    from an artist's mesh, its materials (triangles, colour, opacity, texture) and UVs."""
    import numpy as np

    from facecore.face import PARTS

    counts = np.bincount(np.asarray(face.labels, dtype=np.int64), minlength=len(PARTS))
    lines = ["parts: " + ", ".join(f"{PARTS[i]} {int(c)}" for i, c in enumerate(counts) if c)]
    s = face.surface
    if s is None:
        return lines
    n_tri = np.bincount(s.triangle_material[s.triangle_material >= 0], minlength=len(s.materials))
    lines.append(f"materials: {len(s.materials)}")
    for m, k in zip(s.materials, n_tri, strict=True):
        col = " ".join(f"{c:.2f}" for c in m.color)
        tex = f", texture {m.texture}" if m.texture else ""
        lines.append(f"  {m.name:<22} {int(k)} triangles, colour {col}, opacity {m.alpha:g}{tex}")
    if s.has_uv:
        lines.append(f"uv: {len(s.uv)} coordinates")
    if len(s.normals):
        lines.append(f"normals: {len(s.normals)} per-corner normals")
    if s.source:
        lines.append(f"source: {s.source}")
    return lines


def run(args: argparse.Namespace) -> int:
    from app.commands.compose import print_warnings, unit_arg
    from app.commands.validate import schema_kind

    path = unit_arg(args.file)
    schema, kind = schema_kind(Path(path))
    if kind == "unit":
        from facecore.units import read_unit

        unit, warns = read_unit(path)
        print_warnings(warns)
        print(f"{path}: {schema}")
        print("\n".join(describe_unit(unit)))
        return 0
    if kind == "face":
        from facecore.face import load_face

        face = load_face(path)
        print(f"{path}: {schema}")
        print(f"name: {face.name}\nvertices: {len(face.rest)}\ntriangles: {len(face.faces)}\n"
              f"landmarks: {len(face.landmarks)}\nmuscles: {len(face.rig.muscles)}")
        print("\n".join(describe_face_parts(face)))
        return 0
    if kind == "rig":
        from facecore.rig import load_rig

        rig = load_rig(str(path))
        print(f"{path}: {schema}\nmuscles: {len(rig.muscles)}")
        return 0
    print(f"{path}: {schema} (no summary for this kind; `mien validate` checks it)")
    return 0
