"""Two small moderngl helpers the render passes share: a program's uniform by name, typed, and putting
back the caller's framebuffer binding."""

from __future__ import annotations

import moderngl


def uniform(prog: moderngl.Program, name: str) -> moderngl.Uniform:
    """The uniform ``name`` of ``prog`` (a program also holds attributes and blocks under the same
    subscript, hence the check); a name the program does not declare raises KeyError."""
    u = prog[name]
    assert isinstance(u, moderngl.Uniform), f"{name} is a {type(u).__name__}, not a uniform"
    return u


def restore(fbo: moderngl.Framebuffer | None) -> None:
    """Re-bind the caller's framebuffer, unless it has been released meanwhile."""
    if fbo is not None and type(fbo.mglo).__name__ != "InvalidObject":
        fbo.use()


__all__ = ["restore", "uniform"]
