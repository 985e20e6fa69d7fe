"""GPU rendering of a rigged face: the deformation in GLSL, shading, overlays, cameras, offscreen images.

``context`` makes a headless OpenGL context, ``packing`` turns a face's rig into the shader's inputs,
``renderer.FaceRenderer`` deforms (transform feedback, only when the controls change) and draws on an
existing moderngl context, ``camera`` frames the standard views and does the studio's orbit/pan/zoom.
Only this package imports moderngl; facecore stays pure numpy.
"""

from __future__ import annotations

from .camera import REGIONS, VIEWS, Camera
from .context import NoGLContextError, headless_context
from .image import render_image
from .renderer import FaceRenderer, Pick

__all__ = ["REGIONS", "VIEWS", "Camera", "FaceRenderer", "NoGLContextError", "Pick", "headless_context", "render_image"]
