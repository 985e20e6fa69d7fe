import numpy as np
import pytest

import facecore as fc
from facecore.face import load_face, save_face
from facecore.rig import load_rig, rig_from_doc, rig_to_doc, save_rig
from facecore.yamlio import load_yaml_text


def test_rig_round_trip_exact(synth, tmp_path):
    path = tmp_path / "rig.yaml"
    save_rig(synth.rig, str(path))
    text = path.read_text()
    assert text.startswith("schema: mien/rig@1\n")
    rig = load_rig(str(path))
    assert rig_to_doc(rig) == rig_to_doc(synth.rig)
    face = fc.Face(synth.rest, synth.faces, rig, synth.landmarks, synth.labels)
    r = np.random.default_rng(0).uniform(fc.LO, fc.HI)
    np.testing.assert_array_equal(fc.deform(face, r), fc.deform(synth, r))


def test_face_round_trip(synth, tmp_path):
    path = tmp_path / "face.yaml"
    save_face(synth, path)
    f2 = load_face(path)
    np.testing.assert_array_equal(f2.rest, synth.rest)
    np.testing.assert_array_equal(f2.faces, synth.faces)
    np.testing.assert_array_equal(f2.labels, synth.labels)
    assert f2.landmarks == synth.landmarks


@pytest.mark.parametrize(("mutate", "field"), [
    (lambda d: d.update(schema="mien/rig@9"), "schema"),
    (lambda d: d.update(schema="mien/unit@1"), "schema"),
    (lambda d: d["muscles"]["procerus"].update(origin=[0, 1]), "muscles.procerus.origin"),
    (lambda d: d["muscles"]["procerus"].update(zone_deg="wide"), "muscles.procerus.zone_deg"),
    (lambda d: d["muscles"].update(bogus={}), "muscles.bogus"),
    (lambda d: d["jaw"]["weights"].update(index=[10**9], value=[1.0]), "jaw.weights.index"),
    (lambda d: d["muscles"]["procerus"].update(falloff_end=0.0001), "muscles.procerus"),
    (lambda d: d.pop("n_vertices"), "n_vertices"),
])
def test_bad_rig_names_the_field(synth, mutate, field):
    doc = rig_to_doc(synth.rig)
    mutate(doc)
    with pytest.raises(fc.FileFormatError) as e:
        rig_from_doc(doc, "r.yaml")
    msg = str(e.value)
    assert msg.startswith("r.yaml: ") and field in msg and "\n" not in msg


def test_yaml_errors_are_one_line(tmp_path):
    with pytest.raises(fc.FileFormatError, match=r"x.yaml: line \d, column \d+: not valid YAML"):
        load_yaml_text("a: [1, 2\n", "x.yaml")
    with pytest.raises(fc.FileFormatError, match="no such file"):
        load_rig(str(tmp_path / "missing.yaml"))
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(fc.FileFormatError, match="expected a mapping"):
        load_rig(str(tmp_path / "list.yaml"))


@pytest.mark.parametrize(("mutate", "field"), [
    (lambda d: d["jaw"]["weights"].update(index=[1e308], value=[1.0]), "jaw.weights.index"),
    (lambda d: d["jaw"]["weights"].update(index=[1.5], value=[1.0]), "jaw.weights.index"),
    (lambda d: d.update(n_vertices=10**15), "n_vertices"),
])
def test_rig_numbers_that_overflow_or_are_not_indices(synth, mutate, field):
    doc = rig_to_doc(synth.rig)
    mutate(doc)
    with pytest.raises(fc.FileFormatError, match=field):
        rig_from_doc(doc, "r.yaml")


@pytest.mark.parametrize(("edit", "field"), [
    (lambda d: d["mesh"].update(faces=[1e308] * 3), "mesh.faces"),
    (lambda d: d["mesh"].update(faces=[0.5, 1, 2]), "mesh.faces"),
    (lambda d: d["labels"].update(per_vertex=[1e308] * len(d["labels"]["per_vertex"])), "labels.per_vertex"),
    (lambda d: d["mesh"].update(vertices=[1e300] * len(d["mesh"]["vertices"])), "mesh.vertices"),
    (lambda d: d["landmarks"].update({"8.3": 10**9}), "landmarks"),
])
def test_bad_face_file_is_one_line(synth, tmp_path, edit, field):
    from facecore.face import face_to_doc
    from facecore.yamlio import atomic_write_text, dump_yaml

    doc = face_to_doc(synth)
    edit(doc)
    path = tmp_path / "f.yaml"
    atomic_write_text(path, dump_yaml(doc))
    with pytest.raises(fc.FileFormatError) as e:
        load_face(path)
    assert field in str(e.value) and "\n" not in str(e.value) and str(path) in str(e.value)
