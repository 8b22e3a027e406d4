"""Flat objects on the floor, seen by their colour: what the depth image cannot tell from the floor.

An object lower than the floor band (the floor's noise band of :mod:`robonav.perception.pipeline`:
``FLOOR_BAND_MIN_M`` or 3 depth sigmas, 8-15 mm in the workspace) is floor to the depth image: an
L-bracket's base plate, a tray's bottom, a sheet lying flat. The detectors never see it, and the
occupancy map would carve its cells free with the floor's rays. Its colour can tell it:

* the floor's colour is modelled from the band's own pixels (most of them are floor) as
  chromaticity ``(r, g) / (r + g + b)``, which shading and the shadows on the floor leave as it is:
  the median ``m`` and the spread ``s`` (1.4826 x the median distance to ``m``);
* a band pixel at least ``MIN_BRIGHTNESS`` bright whose chromaticity lies further than
  ``max(CHROMA_MIN, K_SPREAD * s)`` from ``m`` is a flat-object pixel, kept when it belongs to a
  patch of at least ``MIN_PATCH_PX`` pixels (at 640 x 480) left by a 3 x 3 opening (stray pixels,
  colour at depth edges).

The occupancy map takes these pixels as obstacle hits in its lowest cell layer above the floor
(:meth:`robonav.perception.occupancy.OccupancyMap.insert`), so that planning avoids them as
occupied boxes, at the margin like any measured surface. Limits: a flat object of the floor's
own chromaticity (grey on a grey floor, white on white) or darker than ``MIN_BRIGHTNESS`` is not
seen, and a floor of many colours widens ``s`` and hides small colour differences.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

CHROMA_MIN = 0.04
K_SPREAD = 6.0
#: Mean of the three channels [0, 1] below which a pixel's chromaticity is not judged (noise).
MIN_BRIGHTNESS = 0.12
MIN_PATCH_PX = 40
#: Band pixels the floor's colour model is taken from at most (a regular subsample).
MODEL_PIXELS = 20000


def chromaticity(rgb: np.ndarray) -> np.ndarray:
    """(..., 2) chromaticity (r, g) / (r + g + b) of colours (..., 3) on any scale."""
    c = np.asarray(rgb, dtype=np.float32)
    return c[..., :2] / np.maximum(c.sum(axis=-1), np.float32(1e-6))[..., None]


def flat_pixels(rgb: np.ndarray, band: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of ``band`` (the depth image's floor-band pixels, (H, W) bool) whose
    colour is not the floor's (see the module docstring). ``rgb``: (H, W, 3) uint8, registered to
    the depth image."""
    h, w = band.shape
    out = np.zeros((h, w), bool)
    idx = np.flatnonzero(band)
    if len(idx) < MIN_PATCH_PX:
        return out
    colours = np.asarray(rgb).reshape(-1, 3)[idx].astype(np.float32)
    if np.asarray(rgb).dtype != np.uint8:
        colours *= np.float32(255.0)
    chroma = chromaticity(colours[:: max(1, len(idx) // MODEL_PIXELS)])
    m = np.median(chroma, axis=0)
    s = 1.4826 * float(np.median(np.linalg.norm(chroma - m, axis=1)))
    thr = np.float32(max(CHROMA_MIN, K_SPREAD * s))
    # |chroma - m| > thr, without dividing every pixel by its total
    total = colours.sum(axis=1)
    dr = colours[:, 0] - np.float32(m[0]) * total
    dg = colours[:, 1] - np.float32(m[1]) * total
    far = (dr * dr + dg * dg > (thr * total) ** 2) & (total >= np.float32(3.0 * 255.0 * MIN_BRIGHTNESS))
    if not far.any():
        return out
    out.ravel()[idx[far]] = True
    # a 3 x 3 opening (separable minimum then maximum filters), then patches by size, on the
    # rows and columns that hold candidates
    rows, cols = np.flatnonzero(out.any(axis=1)), np.flatnonzero(out.any(axis=0))
    r0, r1 = max(rows[0] - 2, 0), min(rows[-1] + 3, h)
    c0, c1 = max(cols[0] - 2, 0), min(cols[-1] + 3, w)
    a = out[r0:r1, c0:c1].view(np.uint8)
    a = ndimage.minimum_filter1d(ndimage.minimum_filter1d(a, 3, axis=0), 3, axis=1)
    a = ndimage.maximum_filter1d(ndimage.maximum_filter1d(a, 3, axis=0), 3, axis=1)
    labels, n = ndimage.label(a)
    out[:] = False
    if n:
        size = np.bincount(labels.ravel())
        keep = size >= MIN_PATCH_PX * (w / 640.0) ** 2
        keep[0] = False
        out[r0:r1, c0:c1] = keep[labels]
    return out
