"""Occlusion-aware completion of box footprints by free-space carving.

A nearer occluder (the arm, in this setup mostly; or another object) can hide part of a box, and
the rectangle fitted to the visible points is then too small on the hidden side. Each side of the
fitted rectangle is pushed outwards in ``STEP_M`` = 1 cm steps while the new edge is *hidden*, and
stops at the first step where it is *seen free* or *seen occupied*:

* sample the new edge at the box's top height (every 1 cm along it), project each sample into the
  camera and read the measured depth at its pixel;
* **hidden**: something is measured clearly in front of the sample (``z_meas < z_sample - tol``) -
  the sample could belong to the box;
* **free**: the measured surface lies clearly behind the sample (``z_meas > z_sample + tol``): the
  camera sees through that point, so the box cannot extend there (this is what stops a side that
  faces the camera, the floor beside the box, or the unseen back side: rays to points at top height
  behind the box pass above it and reach the floor);
* **occupied**: a surface is measured at the sample (another object, or the box itself);
* no depth: inside the stereo shadow of a nearer occluder (the first valid pixel to its right,
  within ``SHADOW_SCAN_PX``, is clearly nearer than the sample; the D435's second imager sits to the
  right) it is hidden; otherwise (random dropouts, an object's own shadow) there is no evidence.

* **blocked** (optional ``blocked`` test, from the occupancy map): the edge sample, at the box's
  top or half height, lies in a cell a ray has seen free or inside the robot's own volume: the box
  cannot extend there (counted as contradicting, whatever the image says).

A step is accepted when at least ``MIN_HIDDEN_FRACTION`` of the samples with evidence are hidden
and none of them is seen free or occupied beyond ``MAX_CONTRA_FRACTION``. Growth is capped at
``MAX_GROWTH_M`` per side and ``MAX_EXTENT_M`` overall (the largest objects of the catalogue are
about 0.24 m long). The completion is conservative for planning (it covers what may be hidden) and
the object is reported as ``occluded``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from robonav.perception.cloud import project
from robonav.perception.fitting import ShapeFit

STEP_M = 0.01
MAX_GROWTH_M = 0.20
MAX_EXTENT_M = 0.30
MIN_HIDDEN_FRACTION = 0.6
MAX_CONTRA_FRACTION = 0.2
TOL_MIN_M = 0.02
SHADOW_SCAN_PX = 32
SHADOW_TOL_M = 0.03


def _edge_status(samples_base: np.ndarray, depth: np.ndarray, intr, T_base_cam, sigma_fn,
                 blocked: np.ndarray | None = None) -> tuple[int, int, int]:
    """(hidden, contradicting, with-evidence) counts of edge samples; -1 hidden when off-image.
    ``blocked`` (N,) bool: samples known not to be the box (seen free, or the robot)."""
    u, v, z = project(samples_base, intr, T_base_cam)
    ui, vi = np.round(u).astype(int), np.round(v).astype(int)
    inimg = (z > 0) & (ui >= 0) & (ui < intr.width) & (vi >= 0) & (vi < intr.height)
    if not inimg.all():
        return 0, len(samples_base), len(samples_base)  # leaving the image: no completion there
    d = depth[vi, ui].astype(float)
    tol = np.maximum(TOL_MIN_M, 3.0 * sigma_fn(z))
    valid = d > 0
    hidden = valid & (d < z - tol)
    contra = valid & ~hidden
    shadowed = np.zeros(len(d), bool)
    scan = max(2, int(round(SHADOW_SCAN_PX * intr.width / 640)))  # SHADOW_SCAN_PX is given at 640 px
    for k in np.flatnonzero(~valid):
        row = depth[vi[k], ui[k] + 1: ui[k] + 1 + scan]
        nz = np.flatnonzero(row > 0)
        if len(nz) and row[nz[0]] < z[k] - max(SHADOW_TOL_M, 3.0 * float(sigma_fn(z[k]))):
            shadowed[k] = True
    hidden |= shadowed
    known = valid | shadowed
    if blocked is not None:
        hidden &= ~blocked
        contra |= blocked
        known |= blocked
    return int(hidden.sum()), int(contra.sum()), int(known.sum())


def complete_box(fit: ShapeFit, floor, depth: np.ndarray, intr, T_base_cam, sigma_fn,
                 blocked=None) -> tuple[ShapeFit, float]:
    """The box ``fit`` grown into the hidden space around it; returns (fit, total growth [m]).
    ``blocked(points (N, 3)) -> (N,) bool``: base-frame points the box cannot extend into (seen
    free or the robot's volume), or None."""
    if fit.shape != "box":
        return fit, 0.0
    sx, sy, sz = fit.dims
    c, s = math.cos(fit.yaw), math.sin(fit.yaw)
    ax = np.array([[c, s], [-s, c]])  # rows: box x axis, box y axis (in the base XY plane)
    lo = np.array([-sx / 2, -sy / 2])
    hi = np.array([sx / 2, sy / 2])
    top_h = fit.bottom_h + sz
    grown = 0.0

    def step_ok(axis: int, sign: float) -> bool:
        other = 1 - axis
        edge = (hi[axis] if sign > 0 else lo[axis]) + sign * STEP_M
        if (max(edge, hi[axis]) - min(edge, lo[axis])) > MAX_EXTENT_M:
            return False
        n = max(3, int(math.ceil((hi[other] - lo[other]) / 0.01)) + 1)
        local = np.zeros((n, 2))
        local[:, axis] = edge
        local[:, other] = np.linspace(lo[other] + 0.005, hi[other] - 0.005, n)
        xy = fit.center_xy + local @ ax
        zf = floor.z_at(xy[:, 0], xy[:, 1])
        samples = np.column_stack([xy, zf + top_h])
        block = None
        if blocked is not None:
            mid = np.column_stack([xy, zf + fit.bottom_h + 0.5 * sz])
            block = blocked(samples) | blocked(mid)
        hid, contra, known = _edge_status(samples, depth, intr, T_base_cam, sigma_fn, block)
        return known > 0 and hid >= MIN_HIDDEN_FRACTION * known and contra <= MAX_CONTRA_FRACTION * known

    # a rectangle's side is straight: a side seen to end (free or occupied beyond it) is final;
    # only the sides that start out hidden are grown
    open_sides = [(axis, sign) for axis in (0, 1) for sign in (-1.0, 1.0) if step_ok(axis, sign)]
    for axis, sign in open_sides:
        moved = 0.0
        while moved + STEP_M <= MAX_GROWTH_M + 1e-9 and step_ok(axis, sign):
            edge = (hi[axis] if sign > 0 else lo[axis]) + sign * STEP_M
            if sign > 0:
                hi[axis] = edge
            else:
                lo[axis] = edge
            moved += STEP_M
        grown += moved
    if grown <= 0:
        return fit, 0.0
    mid_local = (lo + hi) / 2
    centre = fit.center_xy + mid_local @ ax
    ext = hi - lo
    return replace(fit, center_xy=centre, dims=(float(ext[0]), float(ext[1]), float(sz))), grown
