"""Moving obstacles from the fixed camera during execution (the default tracker).

At its rate (``rate_hz``, 10 Hz of simulated time by default) the tracker takes a depth-only frame
from the fixed camera at a decimated resolution (``DECIMATION`` = 4: 160 x 120; the D435 noise
model keeps its full-resolution metric noise per pixel, no averaging credit) and:

1. **removes the robot** with perception's self filter (``robonav.perception.selffilter``, its
   public ``self_filter(intrinsics).mask(q, depth, T)``); within ``ROBOT_PAD_PX`` more pixels of
   the robot only what is clearly in front of it is kept (edge and mixed pixels are not movers);
2. **finds change against the static scene**: a pixel is foreground when its point is above the
   floor, outside every *static* perceived primitive (inflated by ``STATIC_TOL_M`` + its
   uncertainty) and nearer than the background depth by more than the sensor's noise allows
   (``max(BG_MIN_M, BG_K_SIGMA x sigma(z))``). The background depth is the first frame's, raised
   wherever a later frame sees farther (something moved away), never lowered; where it is unknown
   (the robot covered it, or a static primitive was found to move) the static-scene test decides;
3. **clusters** the foreground (8-connected components of at least ``MIN_CLUSTER_PX`` pixels);
4. **associates** clusters with tracks (nearest predicted measurement, gate ``GATE_M`` + 3 sigma);
   a cluster within ``LINK_DIST_M`` of a static perceived object (grown by its uncertainty for a
   cluster that would start a new track; never a box of the belief: unknown or occupied space
   does not move) makes that primitive a moving one (it leaves the static scene, its background
   pixels are forgotten and the frame is segmented again, so the cluster is the whole visible
   object); a cluster no track gates goes to a held track that could have gone there since it
   was lost (a mover leaving the arm's shadow); clusters next to nothing
   start one new track per group within ``GATE_M`` of each other, reported once it has been seen
   ``CONFIRM_HITS`` times, as one of the ``N_SLOTS`` reserved vertical cylinders (parked far away
   until used: the planning scene's obstacles are those of its build; a slot takes its track's
   size, which the scene's cylinders may change);
5. **measures** a track that moves a perceived primitive by fitting that primitive's shape to its
   cluster (:func:`fit_translation`: robust to the arm hiding part of it), a new object by its
   visible points' centroid;
6. **filters** each track on the floor plane (state x, y, vx, vy [m, m/s]; measurement noise
   ``MEAS_STD_M``) with two constant-velocity Kalman filters, an interacting multiple model: a
   manoeuvring one (white-acceleration process noise ``ACCEL_STD`` m/s^2: it follows starts, stops
   and reversals; its prediction gates and associates) and a quiet one (``QUIET_ACCEL_STD``: an
   object at rest or gliding steadily, whose velocity it knows far better), switching at
   ``MODEL_SWITCH_RATE`` each way, the models weighted by how well each predicted the measurements.
   The output is their mixture: position, velocity and covariance (the models' spread included).
   At rest the manoeuvring filter alone keeps a 1-sigma velocity uncertainty of about 3 cm/s (4 cm
   of position predicted a second ahead); the mixture's is about 1.7 cm, and a start is followed
   within 0.3-0.6 s, as the manoeuvring filter follows it. An unseen track coasts for
   ``MAX_COAST_S``, then is held at rest: the models collapse into their mixture (a still object
   the arm hides keeps the quiet model's small uncertainty), the covariance is frozen and the
   predicted uncertainty is that of its position alone (no velocity carried over the horizon for
   an object asserted at rest). Seen again, a held track is re-acquired (``Track.reacquire``): the
   filter restarts at the measurement with the mean velocity since it was lost, not a filter step
   across the gap. A linked track's measurement noise adds the shape fit's own covariance, so the
   few top-face pixels the arm leaves of an object barely move it;
7. **releases** a track whose object has settled (at rest for ``SETTLED_S``, measured lately) when
   the next TPEM call perceives that object: it is a static object again, inflated as perception
   inflates it and watched for change like every static one (it moves again: a new track).

Output (``update()``): every tracked primitive at the centre of its predicted sweep over the
margins' horizon H (position + v H / 2) with ``track_std_m`` = the mixture's 1-sigma position
uncertainty predicted at H (largest eigenvalue), so :class:`robonav.planning.margins.SafetyMargins`
inflates it by v H / 2 + k track_std_m: the predicted swept volume plus the uncertainty.

Evaluation only (never fed back): after each update the estimates are compared with the
simulator's truth (``errors``: position / velocity error of each confirmed track against the
nearest true moving object) and the processing CPU time is recorded (``processing_s``).
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import ndimage

from robonav.perception.cloud import organised_points, project
from robonav.perception.decimate import decimated_intrinsics
from robonav.perception.scene_map import is_kept
from robonav.perception.selffilter import self_filter
from robonav.sensing.camera import CameraIntrinsics
from robonav.sensing.noise import D435
from robonav.sensing.render import CameraRenderer
from robonav.sensing.sim_camera import SimCamera
from robonav.world.primitives import Primitive, primitive_sdf

DECIMATION = 4
FLOOR_Z_M = 0.03
ROI_RADIUS_M = 1.6
ROI_TOP_M = 2.2
STATIC_TOL_M = 0.03
BG_MIN_M = 0.03
BG_K_SIGMA = 4.0
MIN_CLUSTER_PX = 5
GATE_M = 0.20
#: a free cluster is tied to a static perceived object it comes within this distance [m] of; a
#: cluster of at least ``NEW_TRACK_PX`` points (one that would start a new track) measured from the
#: object grown by its ``uncertainty_m`` (the foreground leaves out ``STATIC_TOL_M`` + that, so an
#: object 3 cm uncertain or more could never be tied: moving, it became a new object)
LINK_DIST_M = 0.06
#: points a free cluster needs to start a new track
NEW_TRACK_PX = 2 * MIN_CLUSTER_PX
#: points within this distance [m] of a linked primitive's surface are fitted to it
FIT_INLIER_M = 0.06
#: least RMS distance [m] of a fit's points to the surface in its covariance (depth noise, pixels
#: mixing edges at 160 x 120) ...
FIT_POINT_STD_M = 0.005
#: ... and the information (in points' worth) a fit has in every direction (keeps the
#: covariance of a direction no point constrains finite: about 0.5 m 1-sigma at ``FIT_POINT_STD_M``)
FIT_PRIOR_INFO = 1e-4
#: a start's minimum whose truncated cost is within this many point variances of the best one is
#: as good an explanation: their spread joins the fit's covariance
FIT_AMBIGUOUS_CHI2 = 9.0
#: ... and so is the fit moved by these steps [m] along each of 8 directions while the cost stays
#: within it: the longest such step is uncertainty of the fit in that direction
FIT_PROBE_STEPS_M = (0.01, 0.02, 0.04, 0.08)
#: a linked track faster than this [m/s] is fitted from its prediction alone (``_fit_starts``)
FIT_FOLLOW_SPEED_MPS = 0.02
CONFIRM_HITS = 2
MEAS_STD_M = 0.01
ACCEL_STD = 0.25
#: the quiet model's white-acceleration process noise [m/s^2]: an object at rest or gliding steadily
QUIET_ACCEL_STD = 0.02
#: rate [1/s] of a switch between the quiet and the manoeuvring model, each way (mean stay 1 / rate)
MODEL_SWITCH_RATE = 0.2
#: probability of the quiet model for a new or re-acquired track
QUIET_PRIOR = 0.5
#: an unseen track coasts this long [s], then is held at rest
MAX_COAST_S = 1.0
#: fg pixels within this many pixels of the robot are dropped unless clearly in front of it
ROBOT_PAD_PX = 3
VEL0_STD = 0.15
#: least 1-sigma velocity uncertainty [m/s] of a held track measured again (``Track.reacquire``)
REACQUIRE_VEL_STD = 0.03
#: position std [m] of a track started from a perceived primitive (the object moved before it was seen to)
LINK_POS_STD_M = 0.10
#: a track not seen for this long whose prediction left the region of interest is dropped [s]
DROP_AFTER_S = 0.5
#: a track whose predicted volume the camera sees through (depth beyond its inside) in this many
#: consecutive frames is dropped: the object is not where the filter says (lost, not hidden)
ABSENT_FRAMES = 3
#: a track whose object has settled -- seen lately, the quiet model at least ``SETTLED_QUIET``
#: likely, the estimated speed below ``SETTLED_SPEED_MPS`` [m/s], for ``SETTLED_S`` [s] on end -- is
#: released when a new view perceives its object: the object is static again (watched for change
#: like every static one: if it moves again, a new track takes it)
SETTLED_SPEED_MPS = 0.01
SETTLED_QUIET = 0.9
SETTLED_S = 1.5
#: ... and measured within this long [s] (a track the arm hides is not known to stay put)
SETTLED_SEEN_S = 0.3
#: a kept track is tied to a newly perceived object within this distance of its estimate [m]
RELINK_M = 0.15
#: ... or its 3-sigma radius plus how far it may have gone unseen, at most this [m] -- beyond
#: ``RELINK_M``, never to an object within ``STOOD_STILL_M`` [m] of one the last call's frames saw
#: standing still (it was there all along: not the lost object turning up elsewhere)
RELINK_MAX_M = 0.5
STOOD_STILL_M = 0.06
#: ... and of a footprint radius and top height within this factor of the track's object
SIZE_RATIO = 2.0
#: ... judged on at least this many of its inside points with a depth (robot pixels included) ...
ABSENT_MIN_POINTS = 5
#: ... of which at least this share see through it
ABSENT_SHARE = 0.8
#: reserved primitives for objects perception never reported: vertical cylinders, parked far away
#: at (radius [m], height [m]) ``SLOT_PARK_DIMS`` until a track takes one; it then has the track's
#: size (``Track.radius_m``, ``Track.height_m``: its fitted cylinder plus 2 cm)
N_SLOTS = 4
SLOT_PARK_DIMS = (0.15, 0.5)
PARK_M = np.array([50.0, 50.0, 0.0])
#: a cluster with a point in the image's top rows [px] may go on above the view
TOP_ROWS_PX = 2.0
SLOT_PREFIX = "track:new"


def slot_id(i: int) -> str:
    """The planning id of reserved slot ``i`` (0-based)."""
    return f"{SLOT_PREFIX}{i + 1}"


def fit_translation(prim: Primitive, points: np.ndarray, starts: np.ndarray, iters: int = 8,
                    inlier_m: float = FIT_INLIER_M) -> tuple[np.ndarray, np.ndarray] | None:
    """Support point (x, y) [m] that puts ``prim``'s surface through ``points`` (N, 3) [m] best, and
    its 2 x 2 covariance [m^2]; None with fewer than ``MIN_CLUSTER_PX`` inliers. Unlike the visible
    points' centroid, it does not move when part of the object is hidden.

    Least squares on the signed distance (points farther than ``inlier_m`` from the surface ignored),
    Gauss-Newton from each of ``starts`` ((2,) or (K, 2) [m]: the prediction, guesses from the
    points); the result with the least truncated cost (sum of min(d^2, inlier_m^2) over every
    point) wins. One start alone can settle in a wrong minimum -- the box's faces matched to other
    faces of its points, the fit drifting with the prediction it started from. Other minima within
    ``FIT_AMBIGUOUS_CHI2`` point variances of the best add their spread to the covariance.

    The covariance is the fit's own, s^2 (J^T J)^-1 (s: the inliers' RMS distance to the surface,
    at least ``FIT_POINT_STD_M``), plus the steps along 8 directions (``FIT_PROBE_STEPS_M``) the
    fit can be moved without its cost rising by the same bound: points that do not constrain a
    direction, or only on one side, leave it uncertain.
    Points on a box's top face or a cylinder's top disc say nothing of where it stands; a few of
    them, all the arm leaves in view, give a measurement the filter should barely move for."""
    z0 = float(prim.position[2])
    eps = 1e-3

    def sdf(xy):
        return primitive_sdf(points, prim.shape, np.array([xy[0], xy[1], z0]), prim.dims, prim.yaw)

    def truncated_cost(xy):
        return float(np.sum(np.minimum(sdf(xy) ** 2, inlier_m ** 2)))

    def linearised(xy):
        pos = np.array([xy[0], xy[1], z0])
        d = sdf(xy)
        keep = np.abs(d) < inlier_m
        if int(keep.sum()) < MIN_CLUSTER_PX:
            return None
        Pk, dk = points[keep], d[keep]
        gx = (primitive_sdf(Pk, prim.shape, pos + [eps, 0, 0], prim.dims, prim.yaw) - dk) / eps
        gy = (primitive_sdf(Pk, prim.shape, pos + [0, eps, 0], prim.dims, prim.yaw) - dk) / eps
        return np.stack([gx, gy], axis=1), dk

    results = []
    for xy0 in np.asarray(starts, dtype=float).reshape(-1, 2):
        xy = xy0.copy()
        for _ in range(iters):
            lin = linearised(xy)
            if lin is None:
                break
            J, dk = lin
            step = np.linalg.solve(J.T @ J + 1e-4 * np.eye(2), -J.T @ dk)
            n = float(np.linalg.norm(step))
            if n > 0.05:
                step *= 0.05 / n
            xy = xy + step
            if n < 1e-4:
                break
        results.append((truncated_cost(xy), xy))
    best_cost, best = min(results, key=lambda r: r[0])
    lin = linearised(best)
    if lin is None:
        return None
    J, dk = lin
    s2 = max(float(np.mean(dk ** 2)), FIT_POINT_STD_M ** 2)
    cov = s2 * np.linalg.inv(J.T @ J + FIT_PRIOR_INFO * np.eye(2))
    flat = FIT_AMBIGUOUS_CHI2 * s2
    # another start's minimum that explains the points about as well: the fit cannot tell them apart
    for cost, xy in results:
        if cost - best_cost < flat:
            cov = cov + np.outer(xy - best, xy - best)
    # a direction the points do not pin down at a step's scale (top-face points slide freely inside
    # the footprint, up to its edge): the longest such step joins the covariance
    for u in _PROBE_DIRECTIONS:
        reach = 0.0
        for step in FIT_PROBE_STEPS_M:
            if truncated_cost(best + step * u) - best_cost >= flat:
                break
            reach = step
        if reach > 0.0:
            cov = cov + reach ** 2 * np.outer(u, u)
    return best, 0.5 * (cov + cov.T)


_PROBE_DIRECTIONS = np.array([[np.cos(a), np.sin(a)] for a in np.arange(8) * np.pi / 4])


def _merge_near(clusters: list[np.ndarray], gate_m: float = GATE_M) -> list[np.ndarray]:
    """Clusters of one frame whose floor-plane centroids lie within ``gate_m`` [m] of each other, as
    one (an object the arm cuts in two in the image is one new object, not two tracks)."""
    groups: list[list[np.ndarray]] = []
    for c in clusters:
        z = c[:, :2].mean(axis=0)
        for g in groups:
            if any(float(np.linalg.norm(z - o[:, :2].mean(axis=0))) < gate_m for o in g):
                g.append(c)
                break
        else:
            groups.append([c])
    return [np.concatenate(g) for g in groups]


def _F(dt: float) -> np.ndarray:
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    return F


def _Q(dt: float, accel_std: float) -> np.ndarray:
    q = accel_std ** 2
    a, b, c = dt ** 4 / 4, dt ** 3 / 2, dt ** 2
    return q * np.array([[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]])


def _kf_update(x: np.ndarray, P: np.ndarray, z: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Kalman update of a (x, y, vx, vy) state with a measured position ``z``; the updated state and
    covariance, and the measurement's log-likelihood under the prediction."""
    r = z - x[:2]
    S = P[:2, :2] + R
    Si = np.linalg.inv(S)
    K = P[:, :2] @ Si
    P = P - K @ P[:2, :]
    loglik = -0.5 * float(r @ Si @ r) - 0.5 * float(np.log(np.linalg.det(S)))
    return x + K @ r, 0.5 * (P + P.T), loglik


def _footprint(p: Primitive) -> tuple[float, float]:
    """(footprint radius, top height) [m] of a primitive standing at its support point."""
    r = float(np.hypot(p.dims[0], p.dims[1])) / 2 if p.shape == "box" else float(p.dims[0])
    return r, float(p.position[2]) + p.height


def _take_size(tr: "Track", p: Primitive) -> None:
    """The track keeps the largest size of the objects it moved (so a lost link keeps a true size)."""
    r, top = _footprint(p)
    tr.radius_m = max(tr.radius_m, r + 0.02)
    tr.height_m = max(tr.height_m, top + 0.02)


def _size_matches(tr: "Track", p: Primitive) -> bool:
    """``p`` is within a factor ``SIZE_RATIO`` of the track's object in footprint radius and top
    height (any size when the track has none yet)."""
    if tr.radius_m <= 0.02 or tr.height_m <= 0.02:
        return True
    r, top = _footprint(p)
    rr, tt = r / (tr.radius_m - 0.02 + 1e-9), top / (tr.height_m - 0.02 + 1e-9)
    return 1 / SIZE_RATIO <= rr <= SIZE_RATIO and 1 / SIZE_RATIO <= tt <= SIZE_RATIO


@dataclass(eq=False)
class Track:
    """One tracked object. ``x`` (4,): position (x, y) [m] and velocity [m/s] on the floor plane at
    ``t`` [s] -- of the support point of the perceived primitive it moves (``link``, its id; measured
    by fitting that primitive's shape to the cluster), or of the visible points' centroid (a slot,
    ``link`` None); ``P`` (4, 4) its covariance."""

    tid: int
    x: np.ndarray
    P: np.ndarray
    t: float
    hits: int = 1
    last_seen: float = 0.0
    link: str | None = None
    slot: int | None = None
    radius_m: float = 0.0
    height_m: float = 0.0
    #: consecutive frames that saw through the track's predicted volume
    absent: int = 0
    #: speed [m/s] the track had when it was held at rest (unseen): how far the object may have gone
    lost_speed: float = 0.0
    #: the quiet model (``QUIET_ACCEL_STD``): state, covariance and probability (the interacting
    #: multiple model's second filter; ``x``, ``P`` are the manoeuvring one, ``ACCEL_STD``)
    xq: np.ndarray | None = None
    Pq: np.ndarray | None = None
    mu_quiet: float = QUIET_PRIOR
    #: since when [s] the estimate has been settled (None: it is not; see ``SETTLED_SPEED_MPS``)
    rest_since: float | None = None

    def __post_init__(self):
        if self.xq is None:
            self.xq, self.Pq = self.x.copy(), self.P.copy()

    @property
    def planning_id(self) -> str | None:
        """The id planning knows the track's object by: its linked primitive's, or its slot's (None: neither)."""
        if self.link is not None:
            return self.link
        return slot_id(self.slot) if self.slot is not None else None

    @property
    def cylinder_dims(self) -> tuple[float, float]:
        """(radius, height) [m] of the track's fitted vertical cylinder (its kept size, unpadded)."""
        return max(self.radius_m - 0.02, 0.02), max(self.height_m - 0.02, 0.02)

    def relink_gate_m(self, t: float) -> float:
        """How far [m] from the estimate a newly perceived object may be to be this track's: ``RELINK_M``,
        its 3-sigma radius, or (held at rest, unseen) how far it could have gone since -- at its speed
        when lost plus its 1-sigma velocity uncertainty then (a mover the arm hides is seen less and
        less: its last velocities are too low) -- at most ``RELINK_MAX_M``."""
        reach = 0.0
        if self.lost_speed > 0.0:
            reach = (self.lost_speed + float(np.sqrt(max(self.P[2, 2], self.P[3, 3])))) * max(0.0, t - self.last_seen)
        return min(RELINK_MAX_M, max(RELINK_M, 3.0 * float(np.sqrt(max(self.P[0, 0], self.P[1, 1]))) + reach))

    def predict(self, t: float, accel_std: float = ACCEL_STD) -> None:
        """Constant-velocity prediction to ``t`` [s]; a track unseen for ``MAX_COAST_S`` is held at
        rest where it was predicted, its uncertainty no longer growing (else it grows without bound)."""
        dt = t - self.t
        if dt > 0 and t - self.last_seen > MAX_COAST_S:
            if self.x[2:].any():        # held from now on: the models' mixture, then at rest
                self.x, self.P = self._mixture(0.0)
                self.lost_speed = float(np.hypot(self.x[2], self.x[3]))
            self.x[2:] = 0.0
            self.t = t
            return
        if dt > 0:
            F = _F(dt)
            self._mix_quiet(dt)
            self.xq = F @ self.xq
            self.Pq = F @ self.Pq @ F.T + _Q(dt, QUIET_ACCEL_STD)
            self.x = F @ self.x
            self.P = F @ self.P @ F.T + _Q(dt, accel_std)
            self.t = t

    def _mix_quiet(self, dt: float) -> None:
        """The interacting-multiple-model mixing, for the quiet filter: its prior is its own estimate
        and the manoeuvring one's, weighted by the chance that each model held before a switch in
        ``dt`` (``MODEL_SWITCH_RATE``), their spread included; the model probability is predicted.
        The manoeuvring filter is not mixed: it follows every manoeuvre on its own (its gate and its
        association stay those of a plain constant-velocity filter)."""
        p_switch = 1.0 - float(np.exp(-MODEL_SWITCH_RATE * dt))
        stay, come = self.mu_quiet * (1.0 - p_switch), (1.0 - self.mu_quiet) * p_switch
        c = stay + come
        w_q, w_a = stay / c, come / c
        x0 = w_q * self.xq + w_a * self.x
        dq, da = self.xq - x0, self.x - x0
        self.Pq = w_q * (self.Pq + np.outer(dq, dq)) + w_a * (self.P + np.outer(da, da))
        self.xq = x0
        self.mu_quiet = c

    @property
    def held(self) -> bool:
        """Unseen for more than ``MAX_COAST_S`` at its last prediction: held at rest where it was lost."""
        return self.t - self.last_seen > MAX_COAST_S

    def update(self, z: np.ndarray, meas_std: float = MEAS_STD_M, fit_cov: np.ndarray | None = None) -> None:
        """Kalman update with the measured position ``z`` (2,) [m]; its noise is ``meas_std`` [m] per
        axis plus ``fit_cov`` (2 x 2 [m^2], the shape fit's own covariance, :func:`fit_translation`).
        A held track is re-acquired instead (:meth:`reacquire`): its state is the one it had when it
        was lost, and a filter update across the gap would turn the distance gone unseen into one
        step's velocity."""
        R = meas_std ** 2 * np.eye(2) + (0.0 if fit_cov is None else np.asarray(fit_cov, dtype=float))
        if self.held:
            self.reacquire(z, R)
            return
        self.x, self.P, la = _kf_update(self.x, self.P, z, R)
        self.xq, self.Pq, lq = _kf_update(self.xq, self.Pq, z, R)
        # the models' probabilities by how well each predicted z (log-likelihoods, kept off 0 and 1)
        q = self.mu_quiet * np.exp(min(lq - la, 50.0))
        self.mu_quiet = float(np.clip(q / (q + 1.0 - self.mu_quiet), 1e-4, 1.0 - 1e-4))
        self.hits += 1
        self.last_seen = self.t
        still = self.mu_quiet >= SETTLED_QUIET and float(np.hypot(*self.velocity)) < SETTLED_SPEED_MPS
        self.rest_since = (self.t if self.rest_since is None else self.rest_since) if still else None

    def settled(self, t: float) -> bool:
        """The object has stood still for ``SETTLED_S`` and a frame measured it lately (see
        ``SETTLED_SPEED_MPS``): it may rejoin the static scene."""
        return (self.rest_since is not None and t - self.rest_since >= SETTLED_S
                and t - self.last_seen <= SETTLED_SEEN_S)

    def reacquire(self, z: np.ndarray, R: np.ndarray | None = None) -> None:
        """Start the filter again at the measured position ``z`` (2,) [m] with its noise ``R`` (2 x 2
        [m^2], default ``MEAS_STD_M`` per axis) as the position covariance, each principal variance
        at most the track's footprint radius squared (a fit that constrains a direction poorly still
        has its points on the object). The velocity is the mean one since the track was lost
        (distance / time unseen); its 1-sigma uncertainty is that speed (the object may have stopped,
        or be going twice as fast), at least ``REACQUIRE_VEL_STD`` and at most the new-track
        ``VEL0_STD``."""
        z = np.asarray(z, dtype=float)
        R = MEAS_STD_M ** 2 * np.eye(2) if R is None else np.asarray(R, dtype=float)
        w, V = np.linalg.eigh(R)
        R = (V * np.minimum(w, max(self.radius_m, MEAS_STD_M) ** 2)) @ V.T
        gap = max(self.t - self.last_seen, 1e-6)
        v = (z - self.x[:2]) / gap
        sv = float(np.clip(np.hypot(*v), REACQUIRE_VEL_STD, VEL0_STD))
        self.x = np.array([z[0], z[1], v[0], v[1]])
        self.P = np.zeros((4, 4))
        self.P[:2, :2] = R
        self.P[2, 2] = self.P[3, 3] = sv ** 2
        self.xq, self.Pq, self.mu_quiet = self.x.copy(), self.P.copy(), QUIET_PRIOR
        self.rest_since = None
        self.hits += 1
        self.last_seen = self.t

    def gate_m(self) -> float:
        return GATE_M + 3.0 * float(np.sqrt(max(self.P[0, 0], self.P[1, 1])))

    def std_at(self, horizon_s: float) -> float:
        """1-sigma horizontal position uncertainty [m] of the constant-velocity prediction
        ``horizon_s`` ahead (largest axis): the two models' mixture carried forward (:meth:`estimate`).
        Manoeuvres within the horizon are not in it: the filters' process noise absorbs them update
        by update and the executor re-checks the remaining motion at every update."""
        return self.estimate(horizon_s)[2]

    @property
    def position(self) -> np.ndarray:
        """(x, y) [m] now: the models' estimates weighted by their probabilities."""
        return self._now()[:2]

    @property
    def velocity(self) -> np.ndarray:
        """(vx, vy) [m/s] now (0 held at rest): the models' velocities weighted by their probabilities."""
        return self._now()[2:]

    def estimate(self, horizon_s: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Position (2,) [m] and velocity (2,) [m/s] now, and the 1-sigma position uncertainty [m]
        (largest axis) of the prediction ``horizon_s`` ahead: the two models' mixture (means weighted
        by the model probabilities, covariance with their spread). Held at rest: the manoeuvring
        filter's position alone, its uncertainty not carried forward."""
        now = self._now()
        P = self.P if self.held else self._mixture(horizon_s)[1]
        return now[:2], now[2:], float(np.sqrt(max(np.linalg.eigvalsh(P[:2, :2]).max(), 0.0)))

    def _now(self) -> np.ndarray:
        """The state (4,) now: the models' mixture; held at rest, the held position with no velocity
        (the covariance is not needed for it: :meth:`estimate` computes that only when asked)."""
        if self.held:
            return np.array([self.x[0], self.x[1], 0.0, 0.0])
        return self.mu_quiet * self.xq + (1.0 - self.mu_quiet) * self.x

    def _mixture(self, horizon_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The two models' mixture predicted ``horizon_s`` [s] ahead: state (4,) and covariance (4, 4)."""
        F = _F(horizon_s)
        models = ((self.mu_quiet, self.xq, self.Pq), (1.0 - self.mu_quiet, self.x, self.P))
        ahead = [(w, F @ x, F @ P @ F.T) for w, x, P in models]
        m = sum(w * x for w, x, _ in ahead)
        return m, sum(w * (P + np.outer(x - m, x - m)) for w, x, P in ahead)


@dataclass
class TrackerState:
    """What the perception tracker keeps between TPEM calls of one world: the background depth,
    the tracks, the camera's random generator, the evaluation log."""

    rng: np.random.Generator
    background: np.ndarray | None = None
    tracks: list[Track] = field(default_factory=list)
    next_id: int = 1
    processing_s: list[float] = field(default_factory=list)
    errors: list[dict] = field(default_factory=list)
    first_seen: dict[str, float] = field(default_factory=dict)
    slot_overflow: int = 0
    #: tracks dropped as absent (seen through): time [s], track id
    dropped: list[dict] = field(default_factory=list)
    #: (N, 2) [m] centres of the perceived objects the last frame held static (none linked to a track)
    static_xy: np.ndarray | None = None
    #: tracks ended because their object settled and a new view perceived it (``Track.settled``)
    released: int = 0


def unseen_tracks(state: TrackerState, t: float, min_unseen_s: float = MAX_COAST_S) -> list[Primitive]:
    """The confirmed tracks no frame has measured for ``min_unseen_s`` [s] at time ``t`` (held at
    rest: the arm, or another object, hides where they were), each as a vertical cylinder of the
    track's size at its estimate, with the id planning knows it by (its linked primitive's, or its
    slot's)."""
    out = []
    for tr in state.tracks:
        if tr.hits < CONFIRM_HITS or t - tr.last_seen < min_unseen_s:
            continue
        if tr.planning_id is None:
            continue
        out.append(Primitive(id=tr.planning_id, label="tracked object (unseen)", shape="cylinder",
                             position=np.array([tr.x[0], tr.x[1], 0.0]), dims=tr.cylinder_dims))
    return out


_RENDERERS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _camera(world, intr: CameraIntrinsics) -> SimCamera:
    r = _RENDERERS.get(world)
    if r is None:
        r = _RENDERERS[world] = CameraRenderer(world.model, intr)
    f = DECIMATION
    noise = replace(D435, max_shadow_px=max(1, D435.max_shadow_px // f), correlation_px=D435.correlation_px / f)
    return SimCamera(world, noise_model=noise, renderer=r)


class PerceptionTracker:
    """Moving obstacles of a primitive list from the fixed camera (see the module docstring).

    ``primitives``: the perceived scene; ``horizon_s``: the margins' moving horizon H [s];
    ``state``: carried over from the previous call on the same world (None: a new one, seeded with
    ``seed``)."""

    kind = "perception"

    def __init__(self, world, primitives: list[Primitive], rate_hz: float = 10.0, horizon_s: float = 1.0,
                 state: TrackerState | None = None, seed: int = 0, noise: bool = True):
        self.world = world
        self.rate_hz = float(rate_hz)
        self.horizon_s = float(horizon_s)
        self.noise = bool(noise)
        self.state = state if state is not None else TrackerState(rng=np.random.default_rng([14, int(seed)]))
        self.intr = decimated_intrinsics(CameraIntrinsics(), DECIMATION)
        self.camera = _camera(world, self.intr)
        self.sigma = self.camera.noise_model.sigma_m
        self._T = self.camera.renderer.T_base_cam(world.data)
        self.camera_position = self._T[:3, 3].copy()
        self._since = (len(self.state.processing_s), len(self.state.errors))
        self.base = {p.id: p for p in primitives}
        self.slot_ids = [slot_id(i) for i in range(N_SLOTS)]
        slots = [Primitive(id=sid, label="tracked object", shape="cylinder", position=PARK_M.copy(), dims=SLOT_PARK_DIMS,
                           track_std_m=0.0) for sid in self.slot_ids]
        self.base.update({s.id: s for s in slots})
        self.order = [p.id for p in primitives] + self.slot_ids
        #: ids of this call's primitives whose track was lost and whose perceived place is seen empty
        self.lost: set[str] = set()
        self._relink(primitives)
        # a frame now: the first (the background), or one that brings the kept tracks up to date
        # before this call plans (a refusal runs no motion, so no update, otherwise)
        self._process()
        self.primitives = self._output()

    # ------------------------------------------------------------------ interface
    @property
    def has_moving(self) -> bool:
        """Always: the camera is watched for movers whatever the scene looked like."""
        return True

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def links(self) -> dict[str, int]:
        """Ids of the primitives the tracker moves (linked perceived ones, the slots, the lost ones) -> track id
        (0: parked)."""
        out = {sid: 0 for sid in [*self.slot_ids, *self.lost]}
        for tr in self.state.tracks:
            if tr.planning_id is not None:
                out[tr.planning_id] = tr.tid
        return out

    def tracked(self) -> list[Primitive]:
        """The primitives the tracker moves, as of the last update."""
        ids = self.links
        return [p for p in self.primitives if p.id in ids]

    def update(self) -> list[Primitive]:
        """Capture, segment, associate, filter at the world's execution time; the moved primitives."""
        before = set(self.links)
        self._process()
        self.primitives = self._output()
        ids = before | set(self.links)
        return [p for p in self.primitives if p.id in ids]

    def summary(self) -> dict:
        """This call's frames: processing CPU time [ms] per frame, the errors against truth."""
        st = self.state
        i, j = self._since
        return {"kind": self.kind, "frames": len(st.processing_s) - i, "tracks": len(st.tracks),
                "processing_ms": [round(1e3 * v, 2) for v in st.processing_s[i:]],
                "errors": list(st.errors[j:]), "first_seen_s": dict(st.first_seen), "slot_overflow": st.slot_overflow,
                "dropped_absent": len(st.dropped), "released_settled": st.released}

    # ------------------------------------------------------------------ internals
    def _relink(self, primitives: list[Primitive]) -> None:
        """Tie the kept tracks to this call's perceived objects: nearest pairs first, each within the
        track's gate (:meth:`Track.relink_gate_m`) of its estimate, and of a
        size like the track's object (:func:`_size_matches`: a fragment or a bigger object is
        another object). One measured in this call's view updates the track -- or, when the track has
        settled (:meth:`Track.settled`), ends it: the object stays in the static scene."""
        tracks = self.state.tracks
        t = float(self.world.t_exec)
        for tr in tracks:
            tr.link = None
        pairs = []
        for tr in tracks:
            est = self._estimate_xy(tr)
            gate = tr.relink_gate_m(float(self.world.t_exec))
            for p in primitives:
                if p.kind != "object" or not _size_matches(tr, p):   # a belief box is no object to move
                    continue
                d = float(np.linalg.norm(p.centroid[:2] - est))
                if d < gate and not (d > RELINK_M and self._stood_still(p)):
                    pairs.append((d, tr.tid, tr, p))
        taken: set[str] = set()
        done: set[int] = set()
        released: set[int] = set()
        for _, tid, tr, p in sorted(pairs, key=lambda x: (x[0], x[1])):
            if tid in done or p.id in taken:
                continue
            done.add(tid)
            taken.add(p.id)
            if p.points > 0 and not is_kept(p) and tr.settled(t):
                released.add(tid)
                continue
            tr.link, tr.slot = p.id, None
            _take_size(tr, p)
            if p.points > 0 and not is_kept(p):
                # measured in this call's view: a measurement of the track (the arm may have hidden
                # it from the tracker's frames; the fresh fit ends the coasting)
                tr.predict(t)
                tr.update(np.asarray(p.position, dtype=float)[:2], meas_std=max(MEAS_STD_M, p.uncertainty_m))
        if released:
            self.state.tracks = [tr for tr in tracks if tr.tid not in released]
            self.state.released += len(released)
        self._assign_slots()

    def _stood_still(self, p: Primitive) -> bool:
        """``p`` stands where the last call's frames held a perceived object static."""
        prev = self.state.static_xy
        return prev is not None and len(prev) > 0 and \
            float(np.min(np.linalg.norm(prev - np.asarray(p.centroid[:2]), axis=1))) < STOOD_STILL_M

    def _static(self) -> list[Primitive]:
        moving = {tr.link for tr in self.state.tracks if tr.link is not None} | self.lost
        return [p for pid, p in self.base.items() if pid not in moving and not pid.startswith(SLOT_PREFIX)]

    def _foreground(self, pts: np.ndarray, depth: np.ndarray, valid: np.ndarray, static: list[Primitive]):
        bg = self.state.background
        thr = np.maximum(BG_MIN_M, BG_K_SIGMA * self.sigma(np.where(bg > 0, bg, depth))).astype(np.float32)
        r = np.hypot(pts[..., 0], pts[..., 1])
        cand = valid & (pts[..., 2] > FLOOR_Z_M) & (pts[..., 2] < ROI_TOP_M) & (r < ROI_RADIUS_M)
        cand &= (bg <= 0) | (depth < bg - thr)
        vv, uu = np.nonzero(cand)
        if len(vv) and static:
            P = pts[vv, uu].astype(float)
            d = np.min(np.stack([p.signed_distance(P) - STATIC_TOL_M - p.uncertainty_m for p in static]), axis=0)
            keep = d > 0
            cand[vv[~keep], uu[~keep]] = False
        return cand, thr

    def _clusters(self, fg: np.ndarray, pts: np.ndarray) -> list[np.ndarray]:
        lab, n = ndimage.label(fg, structure=np.ones((3, 3), bool))
        out = []
        if n == 0:
            return out
        sizes = ndimage.sum_labels(np.ones_like(lab), lab, index=np.arange(1, n + 1))
        for k in np.flatnonzero(sizes >= MIN_CLUSTER_PX):
            out.append(pts[lab == k + 1].astype(float))
        return out

    def _process(self) -> None:
        t0 = time.process_time()
        world, st = self.world, self.state
        frame = self.camera.capture(st.rng, noise=self.noise, rgb=False)
        depth = frame.depth_m
        sm = self_filter(self.intr).mask(frame.q, depth, frame.T_base_cam)
        # beyond the self filter's padding: near the robot, only what is clearly in front of it counts
        zr = np.where(sm.robot, sm.robot_depth_m, np.inf)
        near = ndimage.minimum_filter(zr, size=2 * ROBOT_PAD_PX + 1, mode="nearest")
        removed = sm.removed | (np.isfinite(near) & ~(depth < near - BG_MIN_M))
        valid = (depth > 0) & ~removed
        pts = organised_points(depth, self.intr, frame.T_base_cam)
        self._T = frame.T_base_cam
        if st.background is None:
            st.background = np.where(valid, depth, 0.0).astype(np.float32)
            st.processing_s.append(time.process_time() - t0)
            return
        t = float(world.t_exec)
        for tr in st.tracks:
            tr.predict(t)
        fg, thr = self._foreground(pts, depth, valid, self._static())
        clusters = self._clusters(fg, pts)
        assigned, free = self._associate(clusters)
        if self._link_new(free, pts):
            fg, thr = self._foreground(pts, depth, valid, self._static())
            clusters = self._clusters(fg, pts)
            assigned, free = self._associate(clusters)
        for tr, pieces in assigned.items():
            P = np.concatenate(pieces)
            if tr.link is not None:
                # a held track may be picked up far from where it was lost: fit from the points
                fit = fit_translation(self.base[tr.link], P, self._fit_starts(tr, P))
                if fit is not None:
                    tr.update(fit[0], fit_cov=fit[1])
            else:
                tr.update(P[:, :2].mean(axis=0))
                self._fit_slot(tr, P)
        self._drop_absent(set(assigned), depth, t)
        for c in _merge_near(free):
            if len(c) >= NEW_TRACK_PX:
                z = c[:, :2].mean(axis=0)
                tr = Track(st.next_id, np.array([z[0], z[1], 0.0, 0.0]),
                           np.diag([MEAS_STD_M ** 2] * 2 + [VEL0_STD ** 2] * 2), t, last_seen=t)
                st.next_id += 1
                self._fit_slot(tr, c)
                st.tracks.append(tr)
        st.tracks = [tr for tr in st.tracks
                     if not (t - tr.last_seen > DROP_AFTER_S and np.hypot(*tr.x[:2]) > ROI_RADIUS_M)
                     and not (tr.link is None and tr.hits < CONFIRM_HITS and t - tr.last_seen > 0)]
        self._assign_slots()
        st.static_xy = np.array([p.centroid[:2] for p in self._static() if p.kind == "object"]).reshape(-1, 2)
        # background: raise it wherever this frame sees farther (what was there moved away)
        bg = st.background
        up = valid & ~fg & ((bg <= 0) | (depth > bg + thr))
        bg[up] = depth[up]
        st.processing_s.append(time.process_time() - t0)
        self._score(t)

    def _volume(self, tr: Track) -> Primitive:
        """The track's object at its filtered position now (a slot track: its fitted cylinder)."""
        if tr.link is not None:
            base = self.base[tr.link]
            xy = tr.position
            return replace(base, position=np.array([xy[0], xy[1], float(base.position[2])]))
        xy = self._estimate_xy(tr)
        return Primitive(id="track", label="tracked object", shape="cylinder", position=np.array([xy[0], xy[1], 0.0]),
                         dims=tr.cylinder_dims)

    def _seen_through(self, prim: Primitive, depth: np.ndarray) -> bool:
        """The camera sees beyond ``ABSENT_SHARE`` of ``prim``'s inside points (27 points well inside
        it; at least ``ABSENT_MIN_POINTS`` of them with a depth): nothing is there. Robot pixels count
        (a ray that passed the point and hit the arm behind it saw through; the arm in front of it
        hides it: not beyond)."""
        c = prim.centroid
        if prim.shape == "box":
            e = np.array([0.3 * min(prim.dims[0], prim.dims[1])] * 2 + [0.3 * prim.dims[2]])
        elif prim.shape == "cylinder":
            e = np.array([0.35 * prim.dims[0]] * 2 + [0.3 * prim.dims[1]])
        else:
            e = np.full(3, 0.35 * prim.dims[0])
        g = np.array([(a, b, d) for a in (-1, 0, 1) for b in (-1, 0, 1) for d in (-1, 0, 1)], dtype=float)
        u, v, z = project(c + g * e, self.intr, self._T)
        h, w = depth.shape
        ok = (z > 0.05) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        zm = depth[v[ok].astype(int), u[ok].astype(int)]
        seen = zm > 0
        if int(seen.sum()) < ABSENT_MIN_POINTS:
            return False
        zm, z = zm[seen], z[ok][seen]
        beyond = zm > z + np.maximum(BG_MIN_M, 3.0 * self.sigma(z))
        return float(beyond.mean()) >= ABSENT_SHARE

    def _drop_absent(self, assigned: set, depth: np.ndarray, t: float) -> None:
        """Count, for each confirmed track no cluster measured now, the frames that saw through its
        volume; drop it after ``ABSENT_FRAMES``. A dropped linked track's object leaves planning
        (parked) only if its place in this call's perception is seen empty too; else it is back
        where it was perceived (static)."""
        st = self.state
        keep = []
        for tr in st.tracks:
            if tr in assigned or tr.hits < CONFIRM_HITS:
                tr.absent = 0
            elif self._seen_through(self._volume(tr), depth):
                tr.absent += 1
            else:
                tr.absent = 0
            # a track already held at rest (unseen for MAX_COAST_S) goes at the first such frame
            if tr.absent < (1 if t - tr.last_seen > MAX_COAST_S else ABSENT_FRAMES):
                keep.append(tr)
                continue
            st.dropped.append({"t": round(t, 3), "track": tr.tid})
            if tr.link is not None and self._seen_through(self.base[tr.link], depth):
                self.lost.add(tr.link)
        st.tracks = keep

    def _associate(self, clusters: list[np.ndarray]):
        """Each cluster to the nearest track gating it (``Track.gate_m``); only when none does, to the
        nearest track held at rest unseen that could have gone there since (``Track.relink_gate_m``,
        from its estimate): a mover the arm hid coming out of its shadow is that mover, not a new one."""
        tracks = self.state.tracks
        t = float(self.world.t_exec)
        assigned: dict = {}
        free = []
        for c in clusters:
            z = c[:, :2].mean(axis=0)
            best, best_d = None, np.inf
            for tr in tracks:
                d = float(np.linalg.norm(z - tr.x[:2]))
                if d < tr.gate_m() and d < best_d:
                    best, best_d = tr, d
            if best is None:
                for tr in tracks:
                    if not tr.held or tr.lost_speed <= 0.0 or tr.hits < CONFIRM_HITS:
                        continue
                    d = float(np.linalg.norm(z - self._estimate_xy(tr)))
                    if d < tr.relink_gate_m(t) and d < best_d:
                        best, best_d = tr, d
            if best is None:
                free.append(c)
            else:
                assigned.setdefault(best, []).append(c)
        return assigned, free

    def _link_new(self, free: list[np.ndarray], pts: np.ndarray) -> bool:
        """Clusters touching a static perceived primitive: that primitive moves. True if any did."""
        st = self.state
        linked = False
        for c in free:
            best, best_d = None, LINK_DIST_M
            for p in self._static():
                if p.kind != "object":      # unknown / occupied space does not move: the cluster is a new object
                    continue
                d = float(np.min(p.signed_distance(c)))
                if len(c) >= NEW_TRACK_PX:
                    # a cluster that would start a new track: from the object grown by its
                    # uncertainty, as the foreground is (no foreground point lies within
                    # STATIC_TOL_M + uncertainty of it)
                    d -= p.uncertainty_m
                if d < best_d:
                    best, best_d = p, d
            if best is None:
                continue
            # the primitive leaves the static scene; forget the background it covered
            bg = st.background
            known = bg > 0
            bpts = organised_points(np.where(known, bg, 0.0), self.intr, self._T)
            vv, uu = np.nonzero(known)
            inside = best.signed_distance(bpts[vv, uu].astype(float)) < STATIC_TOL_M + best.uncertainty_m
            bg[vv[inside], uu[inside]] = 0.0
            t = float(self.world.t_exec)
            z = np.asarray(best.position, dtype=float)[:2]
            tr = Track(st.next_id, np.array([z[0], z[1], 0.0, 0.0]),
                       np.diag([LINK_POS_STD_M ** 2] * 2 + [VEL0_STD ** 2] * 2), t, hits=CONFIRM_HITS, last_seen=t,
                       link=best.id)
            _take_size(tr, best)
            st.next_id += 1
            st.tracks.append(tr)
            linked = True
        return linked

    def _fit_starts(self, tr: Track, P: np.ndarray) -> np.ndarray:
        """Starts of a linked track's shape fit (:func:`fit_translation`). A track followed while it
        moves (faster than ``FIT_FOLLOW_SPEED_MPS``) starts from its prediction alone: the fit stays
        with the object it has followed (the points of a moving box partly hidden by the arm can be
        fitted better a few cm off, where it is not: S5 seed 4 #29's tote, picked up 5 cm off and
        followed there). A slow one also starts from the visible points' centroid and from that
        centroid pushed away from the camera by the object's footprint radius (the visible side of
        a convex object is the near one): a fit started only from a drifting prediction settled in
        a wrong minimum beside a box at rest (S5 seed 2 #28). A held track, which may be picked up
        far from where it was lost, starts from these two alone."""
        if not tr.held and float(np.hypot(*tr.velocity)) > FIT_FOLLOW_SPEED_MPS:
            return tr.x[:2].reshape(1, 2)
        c = P[:, :2].mean(axis=0)
        behind = self._pushed_from_camera(c, _footprint(self.base[tr.link])[0])
        return np.array([c, behind] if tr.held else [tr.x[:2], c, behind])

    def _pushed_from_camera(self, xy: np.ndarray, dist_m: float) -> np.ndarray:
        """(x, y) [m] moved ``dist_m`` away from the camera on the floor plane (the visible side of
        a convex object is the near one: its centre lies beyond its visible points)."""
        away = xy - self.camera_position[:2]
        away /= max(float(np.linalg.norm(away)), 1e-9)
        return xy + dist_m * away

    def _fit_slot(self, tr: Track, P: np.ndarray) -> None:
        """A vertical cylinder around the visible points: the centre pushed away from the camera
        (a convex object's visible side is the near one), radius and height from the points -- the
        height up to ``ROI_TOP_M`` when the points reach the top of the image (the object goes on
        above the view: a person)."""
        c = P[:, :2].mean(axis=0)
        r = float(np.max(np.linalg.norm(P[:, :2] - c, axis=1)))
        centre = self._pushed_from_camera(c, 0.64 * r)
        tr.radius_m = max(tr.radius_m, float(np.max(np.linalg.norm(P[:, :2] - centre, axis=1))) + 0.02)
        tr.height_m = max(tr.height_m, float(P[:, 2].max()) + 0.02)
        _, v, _ = project(P, self.intr, self._T)
        if len(v) and float(np.min(v)) < TOP_ROWS_PX:
            tr.height_m = max(tr.height_m, ROI_TOP_M)

    def _assign_slots(self) -> None:
        """Confirmed unlinked tracks get a slot: the one they have, else the first free one (a slot
        takes its track's size, :meth:`_output`)."""
        tracks = self.state.tracks
        for tr in tracks:
            if tr.link is not None or tr.hits < CONFIRM_HITS:
                tr.slot = None
        used = {tr.slot for tr in tracks if tr.slot is not None}
        for tr in tracks:
            if tr.link is not None or tr.hits < CONFIRM_HITS or tr.slot is not None:
                continue
            free = [i for i in range(N_SLOTS) if i not in used]
            if free:
                tr.slot = free[0]
                used.add(free[0])
            else:
                self.state.slot_overflow += 1

    def _estimate_xy(self, tr: Track) -> np.ndarray:
        """The tracked object's centre (x, y) [m] now."""
        xy = tr.position
        if tr.link is not None:
            return xy
        return self._pushed_from_camera(xy, 0.64 * max(tr.radius_m - 0.02, 0.0))

    def _output(self) -> list[Primitive]:
        H = self.horizon_s
        by_id = dict(self.base)
        for sid in [*self.slot_ids, *self.lost]:
            by_id[sid] = replace(by_id[sid], position=PARK_M.copy(), velocity=np.zeros(3), track_std_m=0.0)
        for tr in self.state.tracks:
            tr.predict(float(self.world.t_exec))
            pid = tr.planning_id
            if pid is None or pid not in by_id:
                continue
            v = np.array([*tr.velocity, 0.0])
            xy = self._estimate_xy(tr) + 0.5 * H * v[:2]
            base = by_id[pid]
            if tr.link is None:     # a slot: the size of its track's object
                base = replace(base, dims=(round(tr.radius_m, 4), round(tr.height_m, 4)))
            by_id[pid] = replace(base, position=np.array([xy[0], xy[1], float(base.position[2]) if tr.link else 0.0]),
                                 velocity=v, track_std_m=tr.std_at(H))
        return [by_id[i] for i in self.order]

    def _score(self, t: float) -> None:
        """Evaluation only: each confirmed track against the nearest true moving object (truth)."""
        scene = self.world.scene
        movers = list(scene.moving_objects) if scene is not None else []
        if not movers:
            return
        for tr in self.state.tracks:
            if tr.hits < CONFIRM_HITS:
                continue
            est = self._estimate_xy(tr)
            truth = [(float(np.linalg.norm(o.position_at(t)[:2] - est)), o) for o in movers]
            d, obj = min(truth, key=lambda x: x[0])
            if d > 0.5:
                self.state.errors.append({"t": round(t, 3), "track": tr.tid, "matched": None})
                continue
            ve = float(np.linalg.norm(obj.velocity_at(t)[:2] - tr.velocity))
            self.state.first_seen.setdefault(obj.id, round(t, 3))
            self.state.errors.append({"t": round(t, 3), "track": tr.tid, "object": obj.id, "pos_err_m": round(d, 4),
                                      "vel_err_mps": round(ve, 4), "std_m": round(tr.std_at(0.0), 4)})
