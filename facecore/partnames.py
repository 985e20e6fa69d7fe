"""Parts from names: which part of a head a material, group or object name means (docs/head.md has the table).

A production head names its pieces (``M_ScleraLeft``, ``EyeOcclusion``, ``teeth_lower``); ``mien rig``
labels each triangle's vertices by the first rule of :data:`NAME_RULES` whose words all occur in the name
(lower case, with ``_ - . :`` and camel-case humps read as word breaks), trying the material first, then the
group, then the object. ``teeth`` (a name that does not say upper or lower) is split by
:mod:`facecore.meshio` into ``upper_teeth`` and ``lower_teeth`` per connected piece, above or below the
mouth's parting line. Helper shells (eye occlusion, tear line, lacrimal fluid, eye blend, cornea-less
"eye wet" meshes) are labelled ``shell``: drawn transparent or hidden, never as skin. A name no rule matches
says nothing (the vertex keeps its label from the feature points: skin, or an eyeball found around 3.5/3.6).
"""

from __future__ import annotations

import re

#: (words that must all occur in the name, part). Order matters: more specific rules first ("eye blend"
#: before "eye", "lower teeth" before "teeth").
NAME_RULES: tuple[tuple[tuple[str, ...], str], ...] = (
    (("occlusion",), "shell"),
    (("tear",), "shell"),
    (("lacrimal",), "shell"),
    (("meniscus",), "shell"),
    (("eye", "blend"), "shell"),
    (("eye", "wet"), "shell"),
    (("eye", "edge"), "shell"),
    (("shell",), "shell"),
    (("lash",), "eyelashes"),
    (("lashes",), "eyelashes"),
    (("eyelash",), "eyelashes"),
    (("eyelashes",), "eyelashes"),
    (("cornea",), "cornea"),
    (("pupil",), "pupil"),
    (("iris",), "iris"),
    (("sclera",), "sclera"),
    (("brow",), "brows"),
    (("brows",), "brows"),
    (("eyebrow",), "brows"),
    (("eyebrows",), "brows"),
    (("lower", "teeth"), "lower_teeth"),
    (("bottom", "teeth"), "lower_teeth"),
    (("upper", "teeth"), "upper_teeth"),
    (("top", "teeth"), "upper_teeth"),
    (("teeth",), "teeth"),
    (("tooth",), "teeth"),
    (("gums", "tongue"), "gums"),
    (("tongue",), "tongue"),
    (("gum",), "gums"),
    (("gums",), "gums"),
    (("gingiva",), "gums"),
    (("eyeball",), "sclera"),
    (("hair",), "hair"),  # a hair cap or scalp: skin for the rig (muscles end on the skin under it)
)

# Camel-case humps (ScleraLeft -> Sclera Left) and separators become spaces.
_HUMP = re.compile(r"(?<=[a-z0-9])(?=[A-Z])")
_SEP = re.compile(r"[^a-z0-9]+")


def name_words(name: str) -> list[str]:
    """The lower-case words of a name: ``"M_ScleraLeft"`` -> ``["m", "sclera", "left"]``."""
    return [w for w in _SEP.split(_HUMP.sub(" ", name).lower()) if w]


def part_for_name(name: str) -> str | None:
    """The part a material / group / object name means, or None (see :data:`NAME_RULES`).

    A rule word matches a word of the name that starts with it (``lash`` matches ``lashes`` and ``lash01``),
    or, for names written without breaks (``eyeocclusion``), any part of the name run together.
    """
    words = name_words(name)
    run = "".join(words)
    for need, part in NAME_RULES:
        if all(any(w.startswith(n) for w in words) or (len(n) >= 4 and n in run) for n in need):
            return part
    return None


__all__ = ["NAME_RULES", "name_words", "part_for_name"]
