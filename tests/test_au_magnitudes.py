"""Issue 13 item 1: each control at its maximum moves its feature point like its FACS action unit.

Reference displacements (mm, x the subject's left, y up, z forward) for a head with a 64 mm eye separation,
measured on scan-based sculpted AU shapes (issue 13). On every head the control must move the point
0.7-1.4x that distance (scaled by the head's own eye separation) with a cosine of at least 0.8 to it: the
built-in head, two differently proportioned, differently meshed variants of it, and ICT-FaceKit's neutral
head (a production mesh, ``../shared/meshes/ict_facekit/``), all rigged by the same template from their
feature points (the ICT head by ``mien rig`` from ``tests/data/ict_facekit.landmarks.yaml``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from facecore.controls import HI, INDEX, from_mapping
from facecore.head import design as D
from facecore.head.generate import build_skin
from facecore.head.parts import eyeball, mirror_part
from facecore.meshio import rig_arrays

ROOT = Path(__file__).resolve().parent.parent
ICT_OBJ = ROOT.parent / "shared" / "meshes" / "ict_facekit" / "generic_neutral_mesh.obj"
ICT_LANDMARKS = ROOT / "tests" / "data" / "ict_facekit.landmarks.yaml"
ICT_KEPT = 24591  # face, head, mouth, eye sockets, gums, tongue, teeth, eyeballs: the README's vertex ranges

_S3, _S2 = 1.0 / np.sqrt(3.0), 1.0 / np.sqrt(2.0)

# (control at its maximum, FACS AU, feature point, reference displacement in mm)
REFERENCE: list[tuple[str, str, str, tuple[float, float, float]]] = [
    ("zygomatic_major_l", "12", "8.3", (7.0, 10.0, -9.0)),
    ("jaw_open", "26/27", "2.1", (0.0, -28.0, -29.0)),
    ("frontalis_inner_l", "1", "4.1", (0.0, 4.5, 0.0)),
    ("frontalis_outer_l", "2", "4.5", (0.0, 6.0, 0.0)),
    ("frontalis_outer_l", "2", "4.3", (0.0, 7.5, 0.0)),
    ("corrugator_l", "4", "4.3", (-6.0 * _S3, -6.0 * _S3, 6.0 * _S3)),  # in, down, forward
    ("levator_labii_nasi_l", "9", "9.1", (0.0, 6.0, 0.0)),
    ("levator_labii_nasi_l", "9", "8.5", (0.0, 9.0, 0.0)),
    ("levator_labii_l", "10", "8.5", (0.0, 8.0, 0.0)),
    ("orbicularis_oculi_l", "6", "5.3", (0.0, 5.0, 0.0)),
    ("orbicularis_oculi_l", "6", "5.1", (0.0, 5.0, 0.0)),
    ("orbicularis_oculi_l", "6", "3.3", (0.0, 2.0, 0.0)),
    ("depressor_anguli_l", "15", "8.3", (0.0, -5.0, 0.0)),
    ("risorius_l", "20", "8.3", (10.0 * _S2, 0.0, -10.0 * _S2)),  # out and back
]

# The variants: the generator's skin on a coarser grid (another triangulation), with eyeballs, scaled
# anisotropically (wider, shorter, deeper; narrower, taller).
VARIANTS = {"wide": (1.8, (1.10, 0.92, 1.05)), "tall": (1.4, (0.94, 1.06, 0.97))}


@pytest.fixture(scope="module")
def heads() -> dict[str, fc.Face]:
    head = fc.default_face()
    out = {"built-in": head}
    for name, (grid, scale) in VARIANTS.items():
        s = np.array(scale)
        skin, f, _ = build_skin(grid)
        ev, ef, _ = eyeball(D.EYE_CENTRE)
        rv, rf = mirror_part(ev, ef)
        verts = np.vstack([skin, ev, rv]) * s * 1000.0
        faces = np.vstack([f, ef + len(skin), rf + len(skin) + len(ev)])
        points = {k: (head.rest[v] * s * 1000.0).tolist() for k, v in head.landmarks.items()}
        out[name] = rig_arrays(verts, faces, points)
    return out


def _ict_ply(path: Path) -> None:
    """The ICT head with its own vertex list, as a PLY. Its OBJ gives each face corner its own vertex
    through trimesh (a triangle soup: 257,701 vertices for the file's 26,719), which cannot be rigged; so
    the test reads the ``v`` / ``f`` lines itself, splits the quads and leaves out the transparent helper
    shells and lashes (vertices from 24591 on), which would hide the eyes from the feature points."""
    import trimesh

    verts, tris = [], []
    for line in ICT_OBJ.read_text(encoding="utf-8").splitlines():
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            idx = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
            tris += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
    v, f = np.array(verts)[:ICT_KEPT], np.array(tris)
    f = f[(f < ICT_KEPT).all(axis=1)]
    trimesh.Trimesh(v, f, process=False).export(path)


@pytest.fixture(scope="module")
def ict(tmp_path_factory: pytest.TempPathFactory) -> fc.Face:
    if not ICT_OBJ.is_file():
        pytest.skip(f"{ICT_OBJ} is not here")
    from app.cli import main

    d = tmp_path_factory.mktemp("ict")
    _ict_ply(d / "ict.ply")
    assert main(["rig", str(d / "ict.ply"), "--landmarks", str(ICT_LANDMARKS), "-o", str(d / "ict.face.yaml")]) == 0
    return fc.load_face(d / "ict.face.yaml")


@pytest.fixture(scope="module")
def all_heads(heads: dict[str, fc.Face], ict: fc.Face) -> dict[str, fc.Face]:
    return {**heads, "ict": ict}


def measured(face: fc.Face, control: str, point: str, ref_mm: tuple[float, float, float]
             ) -> tuple[float, float, float]:
    """(reference distance for this head, measured distance, cosine), mm."""
    es = float(np.linalg.norm(face.rest[face.landmarks["3.5"]] - face.rest[face.landmarks["3.6"]]))
    ref = np.array(ref_mm) * es / 0.064
    d = (fc.deform(face, from_mapping({control: HI[INDEX[control]]})) - face.rest)[face.landmarks[point]] * 1000.0
    nd, nr = float(np.linalg.norm(d)), float(np.linalg.norm(ref))
    return nr, nd, float(d @ ref / max(nd * nr, 1e-12))


HEADS = ["built-in", *VARIANTS, "ict"]


@pytest.mark.parametrize("head_name", HEADS)
@pytest.mark.parametrize("control,au,point,ref_mm", REFERENCE, ids=[f"{c}@{p}" for c, _, p, _ in REFERENCE])
def test_control_at_max_moves_its_point_like_its_action_unit(all_heads: dict[str, fc.Face], head_name: str,
                                                              control: str, au: str, point: str,
                                                              ref_mm: tuple[float, float, float]) -> None:
    ref, got, cos = measured(all_heads[head_name], control, point, ref_mm)
    assert 0.7 * ref <= got <= 1.4 * ref, f"AU{au}: {control} moves {point} {got:.1f} mm, reference {ref:.1f}"
    assert cos >= 0.8, f"AU{au}: {control} moves {point} the wrong way (cosine {cos:.2f})"


@pytest.mark.parametrize("head_name", HEADS)
def test_eyelid_at_max_closes_the_fissure(all_heads: dict[str, fc.Face], head_name: str) -> None:
    """AU45: the upper lid margin (3.1) meets the lower one (3.3)."""
    f = all_heads[head_name]
    gap0 = np.linalg.norm(f.rest[f.landmarks["3.1"]] - f.rest[f.landmarks["3.3"]])
    p = fc.deform(f, from_mapping({"eyelid_l": 1.0}))
    assert np.linalg.norm(p[f.landmarks["3.1"]] - p[f.landmarks["3.3"]]) < 0.15 * gap0
