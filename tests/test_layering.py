"""facecore is the model: it must never import GL, GUI or app code (STYLE.md rule 5)."""

import ast
import pathlib
import subprocess
import sys

FORBIDDEN = ("moderngl", "glfw", "imgui_bundle", "app", "OpenGL")
ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_facecore_sources_do_not_import_gl_gui_or_app():
    bad = []
    for path in (ROOT / "facecore").rglob("*.py"):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for n in names:
                if n.split(".")[0] in FORBIDDEN:
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {n}")
    assert not bad, bad


def test_importing_facecore_loads_no_gl_or_gui_module():
    code = ("import sys, facecore, facecore.deform, facecore.face, facecore.rig\n"
            "import importlib, pkgutil\n"
            "for m in pkgutil.walk_packages(facecore.__path__, 'facecore.'):\n"
            "    importlib.import_module(m.name)\n"
            f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
            "print(bad)\nassert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_facecore_lazy_names_are_explicit_and_complete():
    """facecore re-exports its later layers from an explicit table (no module search mypy cannot see):
    every name in the table resolves, and every public name of those modules is in the table."""
    import importlib

    import facecore

    for module, names in facecore.LAZY.items():
        mod = importlib.import_module(f"facecore.{module}")
        missing = sorted(set(mod.__all__) - set(names))
        assert not missing, f"add {missing} to facecore.LAZY[{module!r}] (and the TYPE_CHECKING imports)"
        for name in names:
            if name in facecore.LAZY:  # facecore.segment is the module once imported (Python's own rule)
                continue
            assert getattr(facecore, name) is getattr(mod, name), name
