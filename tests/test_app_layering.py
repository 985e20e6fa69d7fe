"""app/'s layers, next to facecore's (tests/test_layering.py): the studio's document side is pure model
code, the panels never reach back into the shell, and the renderer knows nothing of the studio.

The rules, read from the sources' import statements (every import, at module level or inside a function;
``if TYPE_CHECKING:`` blocks are skipped where a rule is about what runs):

- the document and its parts (document, model, history, commands, files) import no GUI or GL module;
- nothing in app/studio but the shell's callers (the docs tool ``guide.py``) imports the shell
  ``app/studio/app.py``: panels, actions, scene and state sit below it;
- the scene (the studio's GL lifecycle) and the state import no ImGui; the state no GL at run time;
- app/render imports neither the studio nor a GUI toolkit.
"""

from __future__ import annotations

import ast
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
STUDIO = ROOT / "app" / "studio"
GUI_GL = ("imgui_bundle", "glfw", "moderngl", "OpenGL")
SHELL = "app.studio.app"
DOCUMENT_SIDE = ("document", "model", "history", "commands", "files")


def _module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or \
        (isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def imports(path: pathlib.Path, *, runtime_only: bool = False) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``path``; ``from X import y`` yields X and X.y
    (y may be a submodule), relative imports are resolved against the file's package."""
    tree = ast.parse(path.read_text(), str(path))
    package = _module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    out: list[tuple[int, str]] = []

    def visit(node: ast.AST) -> None:
        if runtime_only and isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((node.lineno, mod))
            out.extend((node.lineno, f"{mod}.{a.name}") for a in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return out


def _bad(paths: list[pathlib.Path], forbidden: tuple[str, ...], *, runtime_only: bool = False) -> list[str]:
    bad = []
    for path in paths:
        for line, mod in imports(path, runtime_only=runtime_only):
            if any(mod == f or mod.startswith(f + ".") for f in forbidden):
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {mod}")
    return bad


def test_import_resolution_sees_relative_and_function_level_imports() -> None:
    # The rules below are only as good as this: a relative import inside a function must be seen.
    seen = {m for _, m in imports(STUDIO / "guide.py")}
    assert SHELL in seen, "guide.py imports the shell (`from . import app`) inside a function"


def test_document_side_imports_no_gui_or_gl() -> None:
    paths = [STUDIO / f"{name}.py" for name in DOCUMENT_SIDE]
    assert all(p.exists() for p in paths), paths
    assert not _bad(paths, GUI_GL)


def test_panels_document_and_state_never_import_the_shell() -> None:
    below = [p for p in STUDIO.rglob("*.py") if p.name not in ("app.py", "guide.py")]
    assert any(p.parent.name == "panels" for p in below)
    assert not _bad(below, (SHELL,))


def test_scene_and_state_import_no_imgui_and_state_no_gl_at_run_time() -> None:
    assert not _bad([STUDIO / "scene.py", STUDIO / "state.py"], ("imgui_bundle", "glfw"))
    assert not _bad([STUDIO / "state.py"], GUI_GL, runtime_only=True)


def test_renderer_imports_neither_the_studio_nor_a_gui() -> None:
    paths = list((ROOT / "app" / "render").rglob("*.py"))
    assert not _bad(paths, ("app.studio", "imgui_bundle", "glfw"))


def test_importing_the_document_loads_no_gui_or_gl_module() -> None:
    code = ("import sys\n"
            + "".join(f"import app.studio.{m}\n" for m in DOCUMENT_SIDE)
            + f"bad = [m for m in sys.modules if m.split('.')[0] in {GUI_GL!r}]\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
