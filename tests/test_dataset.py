"""`mien dataset`: deterministic whatever the workers (local pool, one process, Ray), a dying worker costs
only its shard, --resume writes nothing twice, a bad spec is one line naming the field (exit 2)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from facecore.dataset import AU_NUMBERS, draw, parse_spec, shard_items

pa = pytest.importorskip("pyarrow", reason="pyarrow is not installed (pip install 'mien[dataset]')")
pq = pytest.importorskip("pyarrow.parquet")

SPEC = """\
schema: mien/dataset@1
seed: 11
count: {count}
shard_size: 2
image: {{size: [64, 64], supersample: 1}}
faces: [builtin]
states:
  - {{kind: facs, weight: 2, mix: [1, 2], intensity: [0.4, 1.0], extra_aus: [0, 1]}}
  - {{kind: preset, names: [yawn, happy], time: random}}
mirror: 0.5
head_pose: {{yaw: [-15, 15], pitch: [-8, 8], roll: [-4, 4]}}
camera: {{yaw: [-20, 20], pitch: [-8, 8], fov: [22, 28], distance: [1.0, 1.1]}}
lighting: {{yaw: [-30, 30], pitch: [-15, 15], intensity: [0.8, 1.2]}}
"""


def _spec(tmp: Path, count: int = 6) -> Path:
    p = tmp / "spec.yaml"
    p.write_text(SPEC.format(count=count))
    return p


def _content(out: Path) -> dict[str, bytes]:
    """Every image and the table's checksum, by path inside OUT/."""
    import yaml

    files = {str(p.relative_to(out)): p.read_bytes() for p in sorted((out / "shards").glob("*/*.png"))}
    info = yaml.safe_load((out / "dataset.yaml").read_text())
    files["table_sha256"] = info["table_sha256"].encode()
    return files


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, bytes]]:
    """The dataset rendered in this process alone (--workers 1)."""
    d = tmp_path_factory.mktemp("ds")
    assert main(["dataset", str(_spec(d)), "-o", str(d / "one"), "--workers", "1"]) == 0
    return d, _content(d / "one")


def test_draw_depends_on_the_image_number_only() -> None:
    doc = {"schema": "mien/dataset@1", "seed": 5, "count": 40, "shard_size": 7,
           "states": [{"kind": "facs", "mix": [1, 3], "extra_aus": [0, 2]}], "mirror": 0.5,
           "head_pose": {"yaw": [-30, 30]}}
    spec = parse_spec(doc)
    a = [draw(spec, i) for i in range(40)]
    b = [draw(spec, i) for i in reversed(range(40))][::-1]
    assert all(np.array_equal(x.state, y.state) and x.camera == y.camera for x, y in zip(a, b, strict=True))
    assert [i for k in range(spec.n_shards) for i in shard_items(spec, k)] == list(range(40))
    # the draws differ, stay in range, and the AU labels are the ones that made the state
    assert len({tuple(x.state) for x in a}) == 40 and any(x.mirrored for x in a) and not all(x.mirrored for x in a)
    assert all(np.all(np.isfinite(x.au)) and x.au.max() > 0 for x in a)
    other = parse_spec({**doc, "seed": 6})
    assert not np.array_equal(draw(other, 0).state, a[0].state)


def test_local_pool_gives_the_same_dataset_as_one_process(reference, tmp_path: Path) -> None:
    d, ref = reference
    assert main(["dataset", str(d / "spec.yaml"), "-o", str(tmp_path / "two"), "--workers", "2"]) == 0
    assert _content(tmp_path / "two") == ref


def test_labels_describe_the_images(reference) -> None:
    d, _ = reference
    t = pq.read_table(d / "one" / "labels.parquet").to_pydict()
    assert t["index"] == list(range(6)) and all((d / "one" / f).is_file() for f in t["file"])
    for i in range(6):
        # the chin and the nose tip project into the 64x64 frame, the chin below the nose
        for k in ("2.1", "9.3"):
            assert 0 <= t[f"fp2d_{k}_x"][i] < 64 and 0 <= t[f"fp2d_{k}_y"][i] < 64
        assert t["fp2d_2.1_y"][i] > t["fp2d_9.3_y"][i]
        aus = [t[f"au_{n:02d}"][i] for n in AU_NUMBERS]
        if t["source"][i].startswith("facs:"):
            assert all(np.isfinite(aus)) and max(aus) > 0
        else:  # a preset: no AU is known
            assert all(np.isnan(aus))
        assert t["head_yaw"][i] == t["ctrl_head_yaw"][i]


def test_a_dying_worker_costs_only_its_shard(reference, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    d, ref = reference
    monkeypatch.setenv("MIEN_DATASET_FAULT", f"1:{tmp_path / 'died'}")
    assert main(["dataset", str(d / "spec.yaml"), "-o", str(tmp_path / "out"), "--workers", "2"]) == 0
    assert (tmp_path / "died").is_file()  # the worker of shard 1 did die
    assert "1 shard(s) redone" in capsys.readouterr().out
    assert _content(tmp_path / "out") == ref
    assert sorted(p.name for p in (tmp_path / "out" / "shards").iterdir()) == ["000000", "000001", "000002"]


def test_resume_after_an_interruption_writes_nothing_twice(reference, tmp_path: Path) -> None:
    """The run dies while rendering shard 2 (one process: the whole command dies); --resume keeps shards 0
    and 1 as they are and renders the rest."""
    d, ref = reference
    out = tmp_path / "out"
    env = {**os.environ, "MIEN_DATASET_FAULT": f"2:{tmp_path / 'died'}"}
    cmd = [sys.executable, "-m", "app", "dataset", str(d / "spec.yaml"), "-o", str(out), "--workers", "1"]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 17, proc.stderr
    before = {p.name: p.stat() for p in (out / "shards").iterdir()}
    assert sorted(before) == ["000000", "000001"] and not (out / "labels.parquet").exists()
    proc = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "(1 rendered" in proc.stdout and "2 of 3 shards already there" in proc.stderr
    for name, st in before.items():  # untouched: the same folder, never rewritten
        now = (out / "shards" / name).stat()
        assert (now.st_ino, now.st_mtime_ns) == (st.st_ino, st.st_mtime_ns)
    assert _content(out) == ref


def test_ray_gives_the_same_dataset_and_retries_a_dead_worker(reference, tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'mien[dataset]')")
    d, ref = reference
    monkeypatch.setenv("MIEN_DATASET_FAULT", f"0:{tmp_path / 'died'}")  # Ray's workers inherit it
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        assert main(["dataset", str(d / "spec.yaml"), "-o", str(tmp_path / "ray"), "--ray", "auto"]) == 0
    finally:
        ray.shutdown()
    assert (tmp_path / "died").is_file()  # the task of shard 0 did lose its worker, and was retried
    assert _content(tmp_path / "ray") == ref


@pytest.mark.parametrize("edit,field", [
    ("count: 6", "count"), ("kind: facs, weight: 2", "states[0].kind"), ("mix: [1, 2]", "states[0].mix"),
    ("names: [yawn, happy]", "states[1].names"), ("faces: [builtin]", "faces"), ("size: [64, 64]", "image.size"),
    ("mirror: 0.5", "mirror"), ("yaw: [-15, 15]", "head_pose.yaw"), ("fov: [22, 28]", "camera.fov"),
    ("lighting: {yaw", "lighting.colour"),
])
def test_a_bad_spec_is_one_line_naming_the_field(tmp_path: Path, capsys: pytest.CaptureFixture[str], edit: str,
                                                 field: str) -> None:
    bad = {"count": "count: -3", "states[0].kind": "kind: fax, weight: 2", "states[0].mix": "mix: [2, 1]",
           "states[1].names": "names: []", "faces": "faces: [missing.face.yaml]", "image.size": "size: [64]",
           "mirror": "mirror: 2", "head_pose.yaw": "yaw: [-15, oops]", "camera.fov": "fov: [1, 28]",
           "lighting.colour": "lighting: {colour: red, yaw"}[field]
    text = SPEC.format(count=6).replace(edit, bad, 1)
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    assert main(["dataset", str(p), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(p) in err[0], err
    assert field.split("[")[0].split(".")[0] in err[0] or "missing.face.yaml" in err[0], err
    assert not (tmp_path / "out").exists()


def test_a_folder_with_other_things_is_left_alone(reference, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    d, _ = reference
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "mine.txt").write_text("keep me")
    assert main(["dataset", str(d / "spec.yaml"), "-o", str(tmp_path / "out")]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["dataset", str(d / "spec.yaml"), "-o", str(tmp_path / "out"), "--resume"]) == 2
    assert "another dataset" in capsys.readouterr().err
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["mine.txt"]


def test_shard_renderer_leaves_no_files_behind(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The bundled files go into a folder of their own only for a spec that names files, and close()
    removes it: a worker killed outright (as Ray ends its workers) must not leave a folder per run."""
    import tempfile

    import yaml

    from app.dataset.shard import ShardRenderer

    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    doc = yaml.safe_load(SPEC.format(count=2))
    ShardRenderer(doc, str(tmp_path / "spec.yaml"), {}).close()
    assert list(scratch.iterdir()) == []
    unit = Path(__file__).parents[1] / "presets" / "yawn.yaml"
    with_file = {**doc, "states": [{"kind": "unit", "files": ["mine.yaml"], "time": "end"}]}
    r = ShardRenderer(with_file, str(tmp_path / "spec.yaml"), {"mine.yaml": unit.read_bytes()})
    (held,) = scratch.iterdir()
    assert r.files["mine.yaml"].read_bytes() == unit.read_bytes() and r.files["mine.yaml"].is_relative_to(held)
    r.close()
    r.close()  # twice is fine
    assert list(scratch.iterdir()) == []
