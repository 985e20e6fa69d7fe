"""`mien render`, `mien sheet` and `mien docs-images` end to end, headless, on a small face file."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import facecore as fc
from app.cli import main
from app.render.output import Progress, parse_size

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def face_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("face") / "small.yaml"
    fc.save_face(fc.synthetic_face(n_lat=24, n_lon=32), path)
    return str(path)


def test_png_is_the_end_state_at_the_asked_size(tmp_path, face_file):
    out = tmp_path / "happy.png"
    assert main(["render", "happy", "-o", str(out), "--size", "96x64", "--face", face_file]) == 0
    img = np.asarray(Image.open(out))
    assert img.shape == (64, 96, 3)
    # The end state differs from rest, and --time 0 is the rest state.
    rest = tmp_path / "rest.png"
    assert main(["render", "happy", "-o", str(rest), "--size", "96x64", "--time", "0", "--face", face_file]) == 0
    assert np.abs(np.asarray(Image.open(rest)).astype(int) - img).max() > 20


def test_gif_has_one_frame_per_sample_and_a_progress_bar(tmp_path, face_file, capsys):
    out = tmp_path / "yawn.gif"
    assert main(["render", "yawn", "-o", str(out), "--size", "48x48", "--fps", "4", "--face", face_file,
                 "--view", "three_quarter"]) == 0
    unit = fc.load_unit(__import__("app.resources", fromlist=["x"]).presets_dir() / "yawn.yaml")
    from facecore.motion import uniform_times

    n = len(uniform_times(unit.start, unit.end, 4.0))
    with Image.open(out) as im:
        assert im.n_frames >= n - 2  # pillow merges identical frames (the held rest at the start)
        assert im.size == (48, 48)
    err = capsys.readouterr().err
    assert f"{n}/{n} frames" in err and "[#" in err


def test_mp4_plays_back(tmp_path, face_file):
    import imageio.v2 as iio

    out = tmp_path / "happy.mp4"
    assert main(["render", "happy", "-o", str(out), "--size", "63x48", "--fps", "5", "--face", face_file]) == 0
    reader = iio.get_reader(str(out), format="FFMPEG")
    try:
        assert reader.get_data(0).shape == (48, 64, 3)  # width rounded up to even for H.264
        assert reader.count_frames() == 6  # 0 .. 1 s at 5 fps
    finally:
        reader.close()


@pytest.mark.parametrize("argv,msg", [
    (["render", "happy", "-o", "x.jpg"], "unknown output type"),
    (["render", "happy", "-o", "x.png", "--size", "big"], "WIDTHxHEIGHT"),
    (["render", "happy", "-o", "x.gif", "--time", "1"], "--time"),
    (["render", "happy", "-o", "x.gif", "--fps", "0"], "--fps"),
    (["render", "no_such_unit", "-o", "x.png"], "no_such_unit"),
    (["sheet", "happy", "-o", "x.gif"], ".png"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, argv, msg):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and len(err.splitlines()) == 1, err
    assert not list(tmp_path.iterdir()), "nothing is written on error"


def test_sheet_is_a_labelled_grid(tmp_path, face_file):
    out = tmp_path / "sheet.png"
    assert main(["sheet", "happy", "sad", "vowel_o", "-o", str(out), "--size", "64x64", "--columns", "2",
                 "--face", face_file]) == 0
    img = np.asarray(Image.open(out)).astype(int)
    h, w = img.shape[:2]
    assert w > 2 * 64 and w < 3 * 64 and h > 2 * 64  # two columns, two rows
    # Each label strip under a cell holds light text pixels.
    assert (img[64 + 4:64 + 4 + 14, :w // 2].min(axis=2) > 180).sum() > 10


def test_docs_images_writes_every_picture(tmp_path, face_file):
    from app.commands.docs_images import EXPERIMENTS, VIEW_FILES

    assert main(["docs-images", str(tmp_path), "--size", "48x48", "--gif-size", "32x32", "--fps", "2",
                 "--face", face_file]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    want = {*VIEW_FILES.values(), *(f"{e}.png" for e in EXPERIMENTS), "experiments.png", "yawn.gif",
            "rig_overlay.png", "head_wireframe.png"}
    assert want <= names
    a = np.asarray(Image.open(tmp_path / "happy.png")).astype(int)
    b = np.asarray(Image.open(tmp_path / "head_front.png")).astype(int)
    assert np.abs(a - b).max() > 10  # happy is not the rest face


def test_helpers():
    assert parse_size("640x480") == (640, 480) and parse_size("32X32") == (32, 32)
    with pytest.raises(fc.MienError):
        parse_size("0x10")

    class Sink:
        def __init__(self):
            self.text = ""

        def write(self, s):
            self.text += s

        def flush(self):
            pass

    s = Sink()
    bar = Progress(20, "x", stream=s)
    for k in range(1, 21):
        bar.step(k)
    lines = s.text.splitlines()
    assert 10 <= len(lines) <= 12 and lines[-1].startswith("x [" + "#" * 30 + "] 20/20")
