"""The simulated fixed RGB-D camera: MuJoCo renders the world, the noise model degrades it.

    camera = SimCamera(world)                      # or sim_camera(world): one per world, reused
    frame = camera.capture(rng, noise=True)        # -> robonav.sensing.frame.Frame

Renders RGB and metric depth of the world's ``rgbd`` camera in its current state (nothing moves),
applies the D435-like noise model (:mod:`robonav.sensing.noise`) with the given generator, and
stamps the frame with the world's joint state and execution clock. The simulator's segmentation
(geom ids, with the scene's object ids and labels) is added only when asked for: it is truth,
for the ``oracle`` ablation.
"""

from __future__ import annotations

import weakref

import numpy as np

from robonav.sensing.frame import Frame
from robonav.sensing.noise import D435, DepthNoiseModel
from robonav.sensing.render import CameraRenderer


class SimCamera:
    """The ``rgbd`` camera of a :class:`robonav.world.simulator.SimWorld` (one renderer; not
    thread-safe: capture from one thread)."""

    def __init__(self, world, noise_model: DepthNoiseModel = D435, renderer: CameraRenderer | None = None):
        self.world = world
        self.noise_model = noise_model
        self.renderer = renderer if renderer is not None else CameraRenderer(world.model)
        self.intrinsics = self.renderer.intrinsics

    def capture(self, rng: np.random.Generator, *, noise: bool = True, segmentation: bool = False,
                q: np.ndarray | None = None, rgb: bool = True) -> Frame:
        """One frame of the world as it is. ``noise``: apply the sensor model (else ideal depth within
        the sensor's range); ``q``: the joint state to report (default: the world's); ``rgb=False``:
        a depth-only frame (its colour image black; the colour pass is most of a render's cost)."""
        view = self.renderer.render(self.world.data, rgb=rgb, depth=True, segmentation=segmentation)
        nm = self.noise_model
        if noise:
            rgb, depth = (nm.apply_rgb(view.rgb, rng) if rgb else view.rgb), nm.apply_depth(view.depth_m, rng)
        else:
            z = view.depth_m
            rgb, depth = view.rgb, np.where((z >= nm.min_range_m) & (z <= nm.max_range_m), z, 0.0).astype(np.float32)
        objects = {}
        if segmentation:
            labels = {o.id: o.label for o in (self.world.scene.objects if self.world.scene is not None else [])}
            objects = {int(g): (oid, labels.get(oid, "")) for oid, g in self.world.object_geom.items()}
        return Frame(rgb=rgb, depth_m=depth, intrinsics=self.intrinsics, T_base_cam=view.T_base_cam,
                     q=self.world.q if q is None else np.asarray(q, dtype=float), stamp_s=float(self.world.t_exec),
                     sensor=nm if noise else None, segmentation=view.segmentation if segmentation else None,
                     segmentation_objects=objects)

    def close(self) -> None:
        self.renderer.close()


#: world -> its renderer. The renderer holds the world's model, never the world, so the entry goes
#: when the world does (a cached SimCamera would hold the world and keep every world alive).
_RENDERERS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def sim_camera(world) -> SimCamera:
    """The world's camera; its renderer is created on first use (about 0.3 s) and reused."""
    r = _RENDERERS.get(world)
    if r is None:
        r = _RENDERERS[world] = CameraRenderer(world.model)
    return SimCamera(world, renderer=r)
