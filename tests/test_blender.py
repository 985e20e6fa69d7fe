"""The exported GLB in a real client: headless Blender imports it (tools/blender_probe.py) and plays it as
facecore.deform does. Skipped with a reason where Blender is not installed (.ci/run installs Debian's
``blender`` and ``python3-numpy``)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pygltflib
import pytest

import facecore as fc
from app.export.gltf import read_accessor
from app.export.skinned import MAX_ERROR, write_skinned
from facecore.deform import LINEAR_NAMES

ROOT = Path(__file__).resolve().parents[1]
PROBE = ROOT / "tools" / "blender_probe.py"
BLENDER = shutil.which("blender")

pytestmark = pytest.mark.skipif(BLENDER is None, reason="blender is not installed (apt-get install blender "
                                                        "python3-numpy); .ci/run installs it")


def _probe(glb: Path, out: Path, frames: list[float]) -> tuple[dict, dict]:
    assert BLENDER is not None
    proc = subprocess.run([BLENDER, "-b", "--factory-startup", "--python-exit-code", "3", "--python", str(PROBE),
                           "--", str(glb), str(out), ",".join(f"{f:g}" for f in frames)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and out.is_file(), proc.stdout[-2000:] + proc.stderr[-2000:]
    data = dict(np.load(out))
    return json.loads(str(data.pop("info"))), data


def _blender_order(glb: Path) -> np.ndarray:
    """glTF vertex of each Blender vertex: Blender's importer takes each primitive's vertices (the sorted
    indices it uses) one primitive after another, so a vertex two materials share is there twice."""
    g = pygltflib.GLTF2().load(str(glb))
    blob = g.binary_blob()
    return np.concatenate([np.unique(read_accessor(g, blob, p.indices)[:, 0].astype(np.int64))
                           for p in g.meshes[0].primitives])


def _to_gltf(b: np.ndarray) -> np.ndarray:
    """Blender's Z-up (x, y, z) back to glTF's Y-up: the importer maps glTF (x, y, z) to (x, -z, y)."""
    return np.stack([b[:, 0], b[:, 2], -b[:, 1]], axis=1)


def test_blender_imports_the_skinned_glb_and_plays_it_as_mien_deforms(tmp_path: Path) -> None:
    face = fc.default_face()
    t = np.linspace(0.0, 1.0, 31)
    v = np.zeros((len(t), fc.N_CONTROLS))
    ramp = np.sin(np.linspace(0, np.pi, len(t)))
    for name, peak in [("jaw_open", 1.0), ("jaw_slide", 0.2), ("tongue_raise", 0.8), ("eyelid_l", 1.0),
                       ("eye_yaw_r", -30.0), ("head_yaw", 35.0), ("head_pitch", -15.0), ("zygomatic_major_l", 0.3),
                       ("orbicularis_oris", 0.8)]:
        v[:, fc.INDEX[name]] = peak * ramp
    glb = tmp_path / "take.glb"
    res = write_skinned(glb, face, t, v, name="take")
    # frames at Blender's 24 fps: the start, a sample (0.5 s, the peak), and one between samples
    frames = [0.0, 12.0, 17.0]
    info, data = _probe(glb, tmp_path / "probe.npz", frames)
    order = _blender_order(glb)
    assert info["n_meshes"] == 1 and info["n_vertices"] == len(order)
    assert info["shape_keys"] == ["Basis", *LINEAR_NAMES]
    assert sorted(info["bones"]) == sorted(res.skeleton.names) and info["armature_modifier"]
    fps = info["fps"]
    assert info["actions"], "no action imported"
    for _name, (start, end) in info["actions"]:
        assert start == pytest.approx(0.0) and end == pytest.approx(t[-1] * fps, abs=1e-3)
    assert np.abs(_to_gltf(data["rest"]) - face.rest[order]).max() < 1e-6
    for f in frames:
        time = f / fps
        state = np.array([np.interp(time, t, v[:, i]) for i in range(fc.N_CONTROLS)])
        got = _to_gltf(data[f"frame_{f:g}"])
        err = np.linalg.norm(got - fc.deform(face, state)[order], axis=1).max()
        # at a sample the skin's own error; between samples both sides interpolate (linear controls in
        # Mien, slerp of the joints in Blender), a few tenths of a millimetre apart at 30 fps
        assert err <= MAX_ERROR * face.height + 0.05e-3, (f, err)


def test_blender_imports_the_arkit_pack_with_apples_names(tmp_path: Path) -> None:
    """The 52 shapes as shape keys named as ARKit names them; at a shape's peak in the preview the
    evaluated mesh is that shape as Mien makes it (the jaw really opens, the lid really closes)."""
    from app.export.arkit import PREVIEW_STEP, write_arkit
    from facecore.arkit import ARKIT_NAMES, arkit_states

    face = fc.default_face()
    glb = tmp_path / "arkit.glb"
    write_arkit(glb, face, normals=False)
    shapes = [ARKIT_NAMES.index(n) for n in ("jawOpen", "eyeBlinkLeft", "mouthSmileRight")]
    frames = [(2 * k + 1) * PREVIEW_STEP / 2 for k in shapes]  # seconds
    fps = 24  # a factory-settings scene's rate, which the importer maps seconds onto
    info, data = _probe(glb, tmp_path / "probe.npz", [t * fps for t in frames])
    assert info["fps"] == fps
    order = _blender_order(glb)
    assert info["n_meshes"] == 1 and info["n_vertices"] == len(order) and not info["bones"]
    assert info["shape_keys"] == ["Basis", *ARKIT_NAMES]
    states = arkit_states()
    for k, t in zip(shapes, frames, strict=True):
        got = _to_gltf(data[f"frame_{t * fps:g}"])
        err = np.linalg.norm(got - fc.deform(face, states[k])[order], axis=1).max()
        assert err < 1e-5, (ARKIT_NAMES[k], err)  # float32 storage only
