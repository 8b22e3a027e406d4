"""Space the camera cannot see: behind the robot or behind objects, as seen from the fixed camera.

A single fixed view never sees the space behind what is in front of it. The robot's own arm casts
the largest such shadow over its workspace, and anything standing there is invisible to every
detector. Planning must not treat that space as free: :func:`hidden_columns` finds it and
:func:`unknown_primitives` turns it into box obstacles ("unknown space is occupied", the
conservative reading of an occupancy map).

Method: the floor region of interest is divided into ``CELL_M`` square columns. A column point
(x, y, z) is *hidden* when it projects inside the image onto a valid depth measurement that is
nearer than the point by more than ``DEPTH_TOLERANCE_M`` (+ 3 sigma of the D435 noise at that
range): something measured stands between the camera and the point. An object standing on the
floor at a column is invisible only if the column is hidden from the floor upwards, so a column's
unknown height is the height of its lowest visible point, capped at ``MAX_OBJECT_HEIGHT_M``
(0.32 m: the tallest object that could stand hidden on the table; the scenario objects are at
most 0.30 m). Points outside the camera's field of view are not judged (the scenario generators
keep objects in view; see the README's limits). In the first view, columns within ``ROBOT_EXCLUSION_M`` of the
robot's collision geometry are free: the robot starts in free space (no object within 5 cm of it,
which the scenarios guarantee). In later views only the space the robot occupies
(``ROBOT_VOLUME_M``) is: an object may stand right next to where the arm has moved.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robonav.robot.model import RobotModel, load_robot
from robonav.sensing.noise import D435, DepthNoiseModel
from robonav.world.primitives import Primitive
from robonav.world.workspace import R_MIN_M

CELL_M = 0.03
DZ_M = 0.03
MAX_OBJECT_HEIGHT_M = 0.32
DEPTH_TOLERANCE_M = 0.015
ROBOT_EXCLUSION_M = 0.05
#: Columns closer than this to the base axis are free [m]: the workspace's inner radius
#: (``robonav.world.workspace.R_MIN_M``), the base's keep-clear zone of the cell, where the
#: scenarios never place an object; the base and shoulder hide a wedge of it from the camera
#: behind the robot in every view, so no view could ever clear it.
KEEP_CLEAR_RADIUS_M = R_MIN_M
#: After the start only the robot's own volume is known to be free (it stands there without contact) [m].
ROBOT_VOLUME_M = 0.005
#: Region of interest of the columns (base frame) [m]: the workspace and a margin.
X_RANGE_M = (-0.30, 1.00)
Y_RANGE_M = (-1.00, 1.00)
#: Hidden columns lower than this hide nothing that matters (a 1.5 cm object) [m].
MIN_UNKNOWN_HEIGHT_M = 0.015
#: Unknown heights are rounded up to multiples of this, so neighbouring columns merge into few boxes [m].
HEIGHT_QUANTUM_M = 0.06
UNKNOWN_LABEL = "unknown space (hidden from the camera)"


def is_unknown_space(p) -> bool:
    """``p`` is an unknown-space box made here (not a detected object)."""
    return str(getattr(p, "label", "")).startswith("unknown space")


@dataclass(frozen=True)
class HiddenColumns:
    """``height_m`` (nx, ny): unknown height of each column (0 = its floor is visible); cell
    (i, j) spans x in [x0 + i c, x0 + (i+1) c], y likewise, c = ``cell_m``."""

    origin_xy: np.ndarray
    cell_m: float
    height_m: np.ndarray

    def centers(self) -> tuple[np.ndarray, np.ndarray]:
        nx, ny = self.height_m.shape
        return (self.origin_xy[0] + (np.arange(nx) + 0.5) * self.cell_m,
                self.origin_xy[1] + (np.arange(ny) + 0.5) * self.cell_m)

    def intersect(self, other: "HiddenColumns") -> "HiddenColumns":
        """Unknown in both views (a column seen in either view is known)."""
        if other.height_m.shape != self.height_m.shape or other.cell_m != self.cell_m:
            raise ValueError("hidden-column grids differ")
        return HiddenColumns(self.origin_xy, self.cell_m, np.minimum(self.height_m, other.height_m))

    @property
    def area_m2(self) -> float:
        return float((self.height_m > 0).sum() * self.cell_m**2)


def _robot_distance(robot: RobotModel, q: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance [m] from each point (N, 3) to the robot's collision geometry at ``q`` (<= 0 inside)."""
    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[:7] = q
    mujoco.mj_kinematics(m, d)
    best = np.full(len(points), np.inf)
    for g in robot.collision_geom_ids:
        R = d.geom_xmat[g].reshape(3, 3)
        local = (points - d.geom_xpos[g]) @ R
        size = m.geom_size[g]
        t = m.geom_type[g]
        if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            z = np.clip(local[:, 2], -size[1], size[1])
            dist = np.linalg.norm(local - np.stack([np.zeros_like(z), np.zeros_like(z), z], 1), axis=1) - size[0]
        elif t == mujoco.mjtGeom.mjGEOM_CYLINDER:
            radial = np.hypot(local[:, 0], local[:, 1]) - size[0]
            axial = np.abs(local[:, 2]) - size[1]
            dist = np.hypot(np.maximum(radial, 0), np.maximum(axial, 0)) + np.minimum(np.maximum(radial, axial), 0)
        elif t == mujoco.mjtGeom.mjGEOM_BOX:
            q_ = np.abs(local) - size[:3]
            dist = np.linalg.norm(np.maximum(q_, 0), axis=1) + np.minimum(q_.max(axis=1), 0)
        else:  # sphere
            dist = np.linalg.norm(local, axis=1) - size[0]
        best = np.minimum(best, dist)
    return best


def hidden_columns(depth_m: np.ndarray, intrinsics, T_base_cam: np.ndarray, q: np.ndarray | None = None,
                   robot: RobotModel | None = None, noise: DepthNoiseModel | None = D435,
                   occluder_mask: np.ndarray | None = None,
                   robot_exclusion_m: float = ROBOT_EXCLUSION_M) -> HiddenColumns:
    """The unknown height of every floor column, from a measured depth image (H, W) [m].

    ``occluder_mask`` (H, W) bool: when given, only pixels in it can hide a point (e.g. the
    robot's own pixels: the arm's shadow alone); None: anything measured in front hides it.
    ``robot_exclusion_m``: columns this close to the robot at ``q`` are free (``ROBOT_EXCLUSION_M``
    holds at the start only; later views pass ``ROBOT_VOLUME_M``).
    """
    c = CELL_M
    xs = np.arange(X_RANGE_M[0], X_RANGE_M[1], c) + c / 2
    ys = np.arange(Y_RANGE_M[0], Y_RANGE_M[1], c) + c / 2
    zs = np.arange(0.0, MAX_OBJECT_HEIGHT_M, DZ_M) + DZ_M / 2
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    P = np.stack([X, Y, Z], -1).reshape(-1, 3)
    T = np.linalg.inv(T_base_cam)
    pc = P @ T[:3, :3].T + T[:3, 3]
    h, w = depth_m.shape
    sx, sy = w / intrinsics.width, h / intrinsics.height  # depth may be at another resolution
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.floor((intrinsics.fx * pc[:, 0] / pc[:, 2] + intrinsics.cx + 0.5) * sx).astype(int)
        v = np.floor((intrinsics.fy * pc[:, 1] / pc[:, 2] + intrinsics.cy + 0.5) * sy).astype(int)
    inside = (pc[:, 2] > 0.05) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    hidden = np.zeros(len(P), bool)
    idx = np.nonzero(inside)[0]
    measured = depth_m[v[idx], u[idx]]
    tol = DEPTH_TOLERANCE_M + (3.0 * noise.sigma_m(pc[idx, 2]) if noise is not None else 0.0)
    hidden[idx] = np.isfinite(measured) & (measured > 0) & (measured < pc[idx, 2] - tol)
    if occluder_mask is not None:
        if occluder_mask.shape != depth_m.shape:
            raise ValueError(f"occluder_mask shape {occluder_mask.shape} != depth shape {depth_m.shape}")
        hidden[idx] &= occluder_mask[v[idx], u[idx]]
    H = hidden.reshape(X.shape)
    lowest_visible = np.where(H.all(axis=2), len(zs), np.argmin(H, axis=2))
    height = np.minimum(lowest_visible * DZ_M, MAX_OBJECT_HEIGHT_M)
    height[height < MIN_UNKNOWN_HEIGHT_M] = 0.0
    height = np.minimum(np.ceil(height / HEIGHT_QUANTUM_M - 1e-9) * HEIGHT_QUANTUM_M, MAX_OBJECT_HEIGHT_M)
    # the base's keep-clear zone (inside the workspace's inner radius) holds no object; the base
    # and shoulder hide a wedge there from the camera behind the robot in every view
    Xc, Yc = np.meshgrid(xs, ys, indexing="ij")
    height[np.hypot(Xc, Yc) < KEEP_CLEAR_RADIUS_M] = 0.0
    if q is not None and np.any(height > 0):
        robot = robot or load_robot()
        ii, jj = np.nonzero(height > 0)
        # a column is free when any of its points up to its unknown height is near the robot
        for k in range(len(zs)):
            sel = height[ii, jj] > k * DZ_M
            if not np.any(sel):
                break
            pts = np.stack([xs[ii[sel]], ys[jj[sel]], np.full(sel.sum(), zs[k])], 1)
            near = _robot_distance(robot, np.asarray(q, float), pts) < robot_exclusion_m
            height[ii[sel][near], jj[sel][near]] = 0.0
    return HiddenColumns(np.array([X_RANGE_M[0], Y_RANGE_M[0]]), c, height)


def drop_explained(columns: HiddenColumns, primitives: list[Primitive], tolerance_m: float = 0.03) -> HiddenColumns:
    """Free the columns that lie inside a detected object's footprint and are no taller than it
    (+ ``tolerance_m``): the object itself hides them and is already an obstacle."""
    hgt = columns.height_m.copy()
    xs, ys = columns.centers()
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    half = columns.cell_m / 2
    for p in primitives:
        dx, dy = X - p.position[0], Y - p.position[1]
        if p.shape == "box":
            c, s = np.cos(p.yaw), np.sin(p.yaw)
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            inside = (np.abs(lx) <= p.dims[0] / 2 - half) & (np.abs(ly) <= p.dims[1] / 2 - half)
        else:
            inside = np.hypot(dx, dy) <= p.dims[0] - half * np.sqrt(2)
        top = p.position[2] + p.height
        hgt[inside & (hgt <= top + tolerance_m)] = 0.0
    return HiddenColumns(columns.origin_xy, columns.cell_m, hgt)


def unknown_primitives(columns: HiddenColumns, id_prefix: str = "u") -> list[Primitive]:
    """Box obstacles covering every unknown column. Neighbouring columns merge into one rectangle
    when their heights differ by at most ``HEIGHT_QUANTUM_M``; the box takes the tallest (so the
    boxes only ever over-cover, by at most that much)."""
    hgt = columns.height_m
    nx, ny = hgt.shape
    used = np.zeros_like(hgt, dtype=bool)
    c = columns.cell_m
    out = []

    def fits(block: np.ndarray, lo: float, hi: float) -> bool:
        return bool(np.all(block > 0) and block.min() >= hi - HEIGHT_QUANTUM_M - 1e-9 and block.max() <= lo + HEIGHT_QUANTUM_M + 1e-9)

    for i in range(nx):
        for j in range(ny):
            if hgt[i, j] <= 0 or used[i, j]:
                continue
            lo = hi = hgt[i, j]
            j2 = j
            while j2 + 1 < ny and not used[i, j2 + 1] and fits(hgt[i, j:j2 + 2], min(lo, hgt[i, j2 + 1]), max(hi, hgt[i, j2 + 1])):
                j2 += 1
                lo, hi = min(lo, hgt[i, j2]), max(hi, hgt[i, j2])
            i2 = i
            while i2 + 1 < nx and not used[i2 + 1, j:j2 + 1].any():
                row = hgt[i2 + 1, j:j2 + 1]
                nlo, nhi = min(lo, row.min()), max(hi, row.max())
                if not fits(hgt[i:i2 + 2, j:j2 + 1], nlo, nhi):
                    break
                i2, lo, hi = i2 + 1, nlo, nhi
            used[i:i2 + 1, j:j2 + 1] = True
            x0, y0 = columns.origin_xy + np.array([i, j]) * c
            sx, sy = (i2 - i + 1) * c, (j2 - j + 1) * c
            out.append(Primitive(id=f"{id_prefix}{len(out)}", label=UNKNOWN_LABEL, shape="box",
                                 position=np.array([x0 + sx / 2, y0 + sy / 2, 0.0]), dims=(sx, sy, float(hi)),
                                 zone="inside", uncertainty_m=0.0))
    return out
