"""Mask slots: the muscles' and sphincters' windows packed into as few shared masks as their supports allow.

The GPU deformation shader has :data:`MASK_SLOTS` per-vertex mask slots (``app/render/packing.py`` reads
this constant); :func:`pack_windows` places the 26 windows in them.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

# How many distinct masks the muscles and sphincters may use between them: the GPU deformation shader has
# this many per-vertex mask slots (app/render/packing.py, MAX_MASKS, imports it).
MASK_SLOTS = 16

# A muscle may share a mask slot with another whose window reaches into its own field only where that
# stray window adds less than a fraction of the muscle's own largest displacement: the first of these that
# lets every window fit (the built-in head: see tests/test_head_rig.py).
LEAK_LADDER = (0.03, 0.06, 0.1, 0.15, 0.25, 0.4, 0.6, 1.0, float("inf"))


def _mirror_name(name: str) -> str:
    """``x_l`` <-> ``x_r``; a midline name is its own mirror."""
    return name[:-2] + ("_r" if name.endswith("_l") else "_l") if name[-2:] in ("_l", "_r") else name


def pack_windows(windows: Mapping[str, F64], strength: Mapping[str, F64]
                 ) -> tuple[dict[str, F64], dict[str, str]]:
    """Share mask slots between muscles whose windows stay out of each other's fields.

    A muscle's mask matters only where its own field acts (``strength`` > 0), so two muscles can share one
    mask, the sum of their windows, when the windows do not overlap and neither reaches into the other's
    field by more than a trace of that field (``LEAK_LADDER``: left and right brows, chin and forehead):
    each sees its own window.
    Left/right pairs are placed together, both in one slot or in two slots that mirror each other, so a
    symmetric head keeps an exactly symmetric rig; largest field first, ties by name (deterministic).
    A mesh that would need more than ``MASK_SLOTS`` gets the remaining windows merged, by maximum, into the
    slot they disturb least: slightly wider windows there rather than a rig that cannot be drawn.
    Returns the masks (name -> (V,)) and each muscle's / sphincter's mask name.
    """
    own = {n: float((strength[n] * windows[n]).max()) for n in windows}
    names = list(windows)
    sup = {n: windows[n] > 0.0 for n in names}
    # leak[(a, b)]: how much b's window would add to a's field, as a fraction of a's own largest pull.
    leak = {(x, y): float((strength[x] * windows[y]).max()) / max(own[x], 1e-12)
            for x in names for y in names if x != y}
    disjoint = {(x, y): not (sup[x] & sup[y]).any() for x in names for y in names if x != y}

    order = sorted(windows, key=lambda n: (-int((strength[n] > 0).sum()), n))
    items: list[list[str]] = []  # a left/right pair, or one midline muscle
    for name in order:
        partner = _mirror_name(name)
        if any(name in it for it in items):
            continue
        items.append([name, partner] if partner != name and partner in windows else [name])
    compat: dict[tuple[str, str], bool] = {}

    # Depth-first search for a placement in at most MASK_SLOTS slots (the first found, in a fixed order):
    # each item goes into an existing slot that mirrors itself (both of a pair, if they fit each other),
    # or a mirrored pair of slots (one member each), or opens a new slot or pair of slots.
    slots: list[list[str]] = []
    mirror_of: list[int] = []
    budget = [20000]

    def ok(k: int, members: list[str]) -> bool:
        return all(compat[(m, o)] for m in members for o in slots[k])

    def place(i: int) -> bool:
        if i == len(items):
            return True
        budget[0] -= 1
        if budget[0] < 0:
            return False
        it = items[i]
        self_fit = len(it) == 1 or compat[(it[0], it[1])]
        for k in range(len(slots)):
            if mirror_of[k] == k and self_fit and ok(k, it):
                slots[k] += it
                if place(i + 1):
                    return True
                del slots[k][-len(it):]
            elif len(it) == 2 and mirror_of[k] > k and ok(k, it[:1]) and ok(mirror_of[k], it[1:]):
                slots[k].append(it[0])
                slots[mirror_of[k]].append(it[1])
                if place(i + 1):
                    return True
                slots[k].pop()
                slots[mirror_of[k]].pop()
        if self_fit and len(slots) + 1 <= MASK_SLOTS:
            slots.append(list(it))
            mirror_of.append(len(slots) - 1)
            if place(i + 1):
                return True
            slots.pop()
            mirror_of.pop()
        if len(it) == 2 and len(slots) + 2 <= MASK_SLOTS:
            n0 = len(slots)
            slots.extend([[it[0]], [it[1]]])
            mirror_of.extend([n0 + 1, n0])
            if place(i + 1):
                return True
            del slots[-2:]
            del mirror_of[-2:]
        return False

    # The tightest tolerance that still fits: a trace of stray window first, then more, and at worst only
    # windows that do not overlap (what a summed mask needs at the very least).
    found = False
    for tol in LEAK_LADDER:
        compat.clear()
        compat.update({k: disjoint[k] and max(leak[k], leak[(k[1], k[0])]) <= tol for k in leak})
        slots.clear()
        mirror_of.clear()
        budget[0] = 20000
        if place(0):
            found = True
            break
    if not found:
        # No clean placement (a mesh unlike any face we know): one slot per window, then the last ones
        # merged, by maximum, into the slots they disturb least.
        slots = [[n] for it in items for n in it]
        mirror_of = list(range(len(slots)))
    # Too many: merge the last slots into the ones they disturb least (a mesh unlike any face we know).
    while len(slots) > MASK_SLOTS:
        extra = slots.pop()
        best = min(range(len(slots)), key=lambda k: sum(not compat[(a, b)] for a in extra for b in slots[k]))
        slots[best] += extra
    masks: dict[str, F64] = {}
    slot_of: dict[str, int] = {}
    for k, members in enumerate(slots):
        acc = np.zeros_like(next(iter(windows.values())))
        for m in members:
            clash = any(not compat[(m, o)] for o in members if o != m)
            acc = np.maximum(acc, windows[m]) if clash else acc + windows[m]
            slot_of[m] = k
        masks[f"window_{k}"] = np.clip(acc, 0.0, 1.0)
    return masks, {n: f"window_{k}" for n, k in slot_of.items()}
