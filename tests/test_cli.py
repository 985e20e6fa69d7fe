import json
import subprocess
import sys

import pytest

from app.cli import main
from app.resources import data_dir


def test_help_lists_commands(capsys):
    assert main(["--help"]) == 0  # main returns argparse's exit code (the console script exits with it)
    out = capsys.readouterr().out
    assert "bench" in out


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("mien 0.")


@pytest.mark.parametrize("argv", [["frobnicate"], ["bench", "--nope"], ["bench", "--json"]])
def test_bad_arguments_exit_2_with_one_line(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mien")


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "app", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("mien ")


def test_bench_json(tmp_path):
    path = tmp_path / "b.json"
    assert main(["bench", "--quick", "--only", "deform_cpu", "--json", str(path)]) == 0
    doc = json.loads(path.read_text())
    names = [r["name"] for r in doc["results"]]
    assert any("speed-up" in n for n in names)
    for r in doc["results"]:
        assert set(r) >= {"name", "value", "unit"} and r["value"] > 0


def test_data_dirs_found():
    assert data_dir("shaders").is_dir()
    assert data_dir("presets").is_dir()
