"""A headless OpenGL context (EGL, no display), for ``mien render``, the docs pictures, tests and benches.

The studio does not use this: it makes its own context from the hello_imgui window and hands it to
:class:`app.render.renderer.FaceRenderer`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from facecore.errors import MienError

if TYPE_CHECKING:
    import moderngl

#: What to install when no context can be made (TECH_NOTES: the DRI package brings the software renderer).
INSTALL_HINT = ("install the Debian packages libegl1 libgl1 libgl1-mesa-dri "
                "(sudo apt-get install libegl1 libgl1 libgl1-mesa-dri)")

REQUIRED_VERSION = 330

_shared: moderngl.Context | None = None


class NoGLContextError(MienError):
    """No OpenGL 3.3 context could be created; the message names the packages to install."""


def headless_context(*, shared: bool = True) -> moderngl.Context:
    """An OpenGL >= 3.3 core context through EGL, surfaceless, with a 1x1 framebuffer bound (transform
    feedback in a surfaceless context writes zeros without a complete framebuffer, TECH_NOTES).

    ``shared``: return one process-wide context (created on first use) instead of a new one.
    Raises :class:`NoGLContextError` with one line naming what to install.
    """
    global _shared
    if shared and _shared is not None:
        return _shared
    try:
        import moderngl
    except ImportError as e:  # pragma: no cover - moderngl is a hard dependency
        raise NoGLContextError(f"cannot import moderngl ({e}); reinstall mien") from None
    try:
        ctx = moderngl.create_standalone_context(require=REQUIRED_VERSION, backend="egl")  # type: ignore[arg-type]
    except Exception as e:  # glcontext raises plain Exceptions with the EGL error text
        reason = str(e).strip().splitlines()[0] if str(e).strip() else e.__class__.__name__
        raise NoGLContextError(f"no OpenGL context could be created ({reason}); {INSTALL_HINT}") from None
    ctx.simple_framebuffer((1, 1)).use()
    if shared:
        _shared = ctx
    return ctx
