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
        return 0
    if kind == "rig":
        from facecore.rig import load_rig

        rig = load_rig(str(path))
        print(f"{path}: {schema}\nmuscles: {len(rig.muscles)}")
        return 0
    print(f"{path}: {schema} (no summary for this kind; `mien validate` checks it)")
    return 0
