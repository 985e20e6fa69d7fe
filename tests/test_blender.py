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
