"""PoseSpace: the poses a target may have given the live constraints, and its sampler.

A pose space knows which pose components are fixed (roll = pitch = 0 for anything on
a wall; z at the height_above value; yaw and the wall plane once the wall is bound)
and which are free, and the convex domain of the free ones: the relations intersected
with what the camera can see (image frustum, in front of the camera, range limits),
as linear and second-order-cone constraints (bounds, feasibility, an interior point).
The two shapes the ontology produces are solved in closed form -- an interval of the
offset along a bound wall, a polygon cut by the range circle on the plane -- and any
other by cvxpy, which the property tests also use as the reference.  An empty domain is
an answer with its reason, not an exception.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import math
import threading
from collections import OrderedDict

import numpy as np

from ..errors import InputError
from ..engine import BoundLine
from ..geometry import Camera, Pose, PoseArray
from ..model import ObjectModel
from ..units import INCH
from ._checks import (CheckResult, Constraint, ConstraintSet, FacesCamera, HeightAbove,
                      RangeLimit, Upright)

__all__ = ["PoseSpace", "OnPlane", "InView", "visibility_halfspaces"]



@dataclass(frozen=True)
class OnPlane(Constraint):
    """The target lies in a bound plane (its front at ``offset`` along the plane normal)
    with the plane's orientation: ``on(wall)`` once the wall is known.
    """

    plane: Pose
    offset: float = 0.0
    distance_tol: float = 0.03
    angle_tol: float = np.radians(5.0)
    name: str = "on(wall)"

    def residual(self, poses, camera_in_base=None):
        n = self.plane.rotation.apply([1.0, 0.0, 0.0])
        d = (poses.xyz - self.plane.xyz) @ n - self.offset
        yaw_p = self.plane.euler[0]
        dy = np.angle(np.exp(1j * (poses.euler[:, 0] - yaw_p)))
        return np.c_[d, dy]

    def violation(self, poses, camera_in_base=None, relax=1.0):
        r = self.residual(poses)
        return np.maximum(np.abs(r[:, 0]) - self.distance_tol * relax,
                          (np.abs(r[:, 1]) - self.angle_tol) * (self.distance_tol / self.angle_tol))

    def describe(self, value):
        return (f"{self.name}: {value + self.distance_tol:.3f} m off the wall plane or turned "
                f"from it (tolerance {self.distance_tol:.2f} m, "
                f"{np.degrees(self.angle_tol):.0f}°)")


@dataclass(frozen=True)
class InView(Constraint):
    """The target's centre projects into the image (with ``margin_px``)."""

    camera: Camera
    margin_px: float = 20.0
    name: str = "in_view(camera)"

    def residual(self, poses, camera_in_base=None):
        # R^T (p - t): the camera frame of base_link points without building the inverse
        cam_pts = (poses.xyz - camera_in_base.xyz) @ camera_in_base.rotation.as_matrix()
        uv = self.camera.project_points(cam_pts)
        return uv

    def violation(self, poses, camera_in_base=None, relax=1.0):
        uv = self.residual(poses, camera_in_base)
        m = self.margin_px
        w, h = self.camera.width, self.camera.height
        out = np.stack([-m - uv[:, 0], uv[:, 0] - (w - 1 + m), -m - uv[:, 1],
                        uv[:, 1] - (h - 1 + m)], 1)
        return np.where(np.isfinite(out), out, 1e6).max(axis=1)   # behind: far outside

    def describe(self, value):
        return f"{self.name}: {value:.0f} px outside the image"


def visibility_halfspaces(camera: Camera, camera_in_base: Pose, *, margin_px: float = 0.0,
                          near: float = 0.3):
    """Half-spaces ``n . p >= c`` (base_link) of the points the camera sees.

    Four planes through the camera centre and the image borders (widened by
    ``margin_px``), and the near plane ``depth >= near``.

    Returns
    -------
    normals : (5, 3), offsets : (5,)
    """
    w, h = camera.width, camera.height
    m = margin_px
    corners = np.array([[-m, -m], [w - 1 + m, -m], [w - 1 + m, h - 1 + m], [-m, h - 1 + m]])
    rays = camera_in_base.rotation.apply(camera.rays(corners))
    centre_ray = camera_in_base.rotation.apply([0.0, 0.0, 1.0])
    c = camera_in_base.xyz
    normals, offsets = [], []
    for i in range(4):
        n = np.cross(rays[i], rays[(i + 1) % 4])
        if n @ centre_ray < 0:
            n = -n
        n /= np.linalg.norm(n)
        normals.append(n)
        offsets.append(n @ c)
    normals.append(centre_ray)
    offsets.append(centre_ray @ c + near)
    return np.array(normals), np.array(offsets)


#: visibility_halfspaces of the last few (camera, camera pose, margin, near): a pose
#: space is built per bound wall, i.e. per frame, for a camera pose that a batch from one
#: tripod or a robot standing still shares across frames.
_VISIBILITY: "OrderedDict[tuple, tuple]" = OrderedDict()
_VISIBILITY_SIZE = 32
_VISIBILITY_LOCK = threading.Lock()


def _visibility_cached(camera: Camera, camera_in_base: Pose, margin_px: float, near: float):
    """:func:`visibility_halfspaces`, reused for an equal camera and pose (the same
    numbers exactly: the arrays are read-only)."""
    arr = lambda a: None if a is None else np.asarray(a, float).tobytes()  # noqa: E731
    key = (int(camera.width), int(camera.height), arr(camera.K), arr(camera.dist),
           str(camera.distortion_model), arr(camera_in_base.xyz),
           arr(camera_in_base.quat_xyzw), float(margin_px), float(near))
    with _VISIBILITY_LOCK:
        hit = _VISIBILITY.get(key)
        if hit is not None:
            _VISIBILITY.move_to_end(key)
            return hit
    normals, offsets = visibility_halfspaces(camera, camera_in_base, margin_px=margin_px,
                                             near=near)
    normals.setflags(write=False)
    offsets.setflags(write=False)
    with _VISIBILITY_LOCK:
        _VISIBILITY[key] = (normals, offsets)
        while len(_VISIBILITY) > _VISIBILITY_SIZE:
            _VISIBILITY.popitem(last=False)
    return normals, offsets


class _Programs:
    """The pose space's convex programs for one (dimension, number of half-spaces),
    built once with cvxpy Parameters (DPP) so that a new camera pose or wall only
    re-stuffs the numbers instead of recompiling: the Chebyshev centre of
    {v : A v <= b, |a + d v - c| <= far} and the bounds of each component."""

    def __init__(self, k: int, n: int):
        import cvxpy as cp      # here, not at import: ~1 s, and only other shapes need it

        self.params = {"A": cp.Parameter((n, k)), "b": cp.Parameter(n),
                       "norms": cp.Parameter(n, nonneg=True), "a": cp.Parameter(2),
                       "d": cp.Parameter((2, k)), "c": cp.Parameter(2),
                       "far": cp.Parameter(nonneg=True)}
        p = self.params
        self.v = cp.Variable(k)
        self.r = cp.Variable()
        xy = p["a"] + p["d"] @ self.v
        centre = cp.Problem(cp.Maximize(self.r),
                            [p["A"] @ self.v + cp.multiply(self.r, p["norms"]) <= p["b"],
                             self.r >= 0, cp.norm(xy - p["c"]) + self.r <= p["far"]])
        base = [p["A"] @ self.v <= p["b"], cp.norm(xy - p["c"]) <= p["far"]]
        self.problems = {"centre": centre}
        for i in range(k):
            self.problems[("min", i)] = cp.Problem(cp.Minimize(self.v[i]), base)
            self.problems[("max", i)] = cp.Problem(cp.Maximize(self.v[i]), base)

    def set(self, **values):
        for name, value in values.items():
            self.params[name].value = np.asarray(value, float).reshape(self.params[name].shape)

    def solve(self, which):
        """(v, r) at the optimum of one program, or None when it has none."""
        import cvxpy as cp

        prob = self.problems[which]
        try:
            # no warm start: the answer must not depend on what was solved before
            prob.solve(solver=cp.CLARABEL, warm_start=False)
        except cp.SolverError:
            try:
                prob.solve()
            except cp.SolverError:
                return None
        if prob.status not in ("optimal", "optimal_inaccurate") or self.v.value is None:
            return None
        r = self.r.value if which == "centre" else 0.0
        return np.array(self.v.value, float), float(0.0 if r is None else r)


def _chebyshev_radius(A, b, v, xy, c, far):
    """Radius of the largest ball about v (..., k) inside {A v <= b} (each half-space in
    its own norm) and inside the range circle |xy - c| <= far, xy (..., 2) the floor
    position of v: negative outside.  The objective of the Chebyshev centre."""
    lin = np.min((b - v @ A.T) / np.maximum(np.linalg.norm(A, axis=1), 1e-300), axis=-1)
    return np.minimum(lin, far - np.hypot(xy[..., 0] - c[0], xy[..., 1] - c[1]))


class _Interval:
    """The same programs for a one-dimensional space (the line along a bound wall), in
    closed form: {s : A s <= b} is an interval, |a + d s - c| <= far a quadratic
    inequality in s, so the bounds are the ends of their intersection and the Chebyshev
    centre maximises a concave function of one variable.  No solver, ~50 us instead of
    three cvxpy solves (~7 ms) per bound wall."""

    def set(self, **values):
        v = {k: np.asarray(x, float) for k, x in values.items()}
        self.A, self.b = v["A"].reshape(-1), v["b"].reshape(-1)
        self.a, self.d, self.c = v["a"].reshape(2), v["d"].reshape(2), v["c"].reshape(2)
        self.far = float(v["far"])

    def _interval(self):
        """(lo, hi) of the feasible s, or None when empty; +-inf where unbounded."""
        A, b = self.A, self.b
        eps = 1e-12
        if np.any((np.abs(A) <= eps) & (b < 0)):
            return None
        with np.errstate(divide="ignore"):
            ratio = b / np.where(np.abs(A) > eps, A, np.nan)
        lo = float(np.max(ratio[A < -eps], initial=-np.inf))
        hi = float(np.min(ratio[A > eps], initial=np.inf))
        e = self.a - self.c
        dd, ed, ee = float(self.d @ self.d), float(e @ self.d), float(e @ e)
        if dd > eps:
            disc = ed * ed - dd * (ee - self.far ** 2)
            if disc < 0:
                return None
            root = np.sqrt(disc)
            lo, hi = max(lo, (-ed - root) / dd), min(hi, (-ed + root) / dd)
        elif ee > self.far ** 2:
            return None
        return (lo, hi) if lo <= hi else None

    def _radius(self, s):
        """Chebyshev radius at offsets s (...) along the line."""
        s = np.asarray(s, float)[..., None]
        return _chebyshev_radius(self.A[:, None], self.b, s, self.a + self.d * s, self.c,
                                 self.far)

    def solve(self, which):
        iv = self._interval()
        if iv is None:
            return None
        lo, hi = iv
        if which == ("min", 0):
            return (np.array([lo]), 0.0) if np.isfinite(lo) else None
        if which == ("max", 0):
            return (np.array([hi]), 0.0) if np.isfinite(hi) else None
        if not (np.isfinite(lo) and np.isfinite(hi)):
            return None                   # unbounded: as the solver reports it
        # the radius is concave in s: a grid, then a finer grid around its best point
        s = np.linspace(lo, hi, 201)
        for _ in range(3):
            r = self._radius(s)
            j = int(np.argmax(r))
            step = s[1] - s[0]
            best = (float(s[j]), float(r[j]))
            s = np.linspace(max(lo, s[j] - step), min(hi, s[j] + step), 201)
        if best[1] < 0:
            return None
        return np.array([best[0]]), best[1]


class _Polygon:
    """The same programs for the plane (x, y free, xy = v), in closed form: the
    half-planes clip a polygon, the range circle cuts it, and a component's bounds are
    the extremes of the vertices inside the circle, the edges' crossings of the circle
    and the circle's own extremes inside the polygon; the Chebyshev centre maximises a
    concave function of two variables on a grid refined three times.  No solver,
    ~0.3 ms instead of five cvxpy solves (~6 ms) per camera pose.  Other shapes of the
    domain (a, d not the identity) go to the convex programs."""

    def __init__(self, n: int):
        self._n = n
        self._general = None

    def set(self, **values):
        v = {k: np.asarray(x, float) for k, x in values.items()}
        self.A, self.b = v["A"].reshape(-1, 2), v["b"].reshape(-1)
        self.c, self.far = v["c"].reshape(2), float(v["far"])
        self.direct = bool(np.allclose(v["d"].reshape(2, 2), np.eye(2))
                           and np.allclose(v["a"].reshape(2), 0.0))
        if not self.direct:
            if self._general is None:
                self._general = _Programs(2, self._n)
            self._general.set(**values)
        self._poly = self._extremes = None

    def _polygon(self):
        """Vertices (V, 2) of {A v <= b} within the circle's bounding box (convex, in
        order), possibly empty."""
        if self._poly is None:
            c, r = self.c, self.far
            poly = np.array([[c[0] - r, c[1] - r], [c[0] + r, c[1] - r],
                             [c[0] + r, c[1] + r], [c[0] - r, c[1] + r]])
            for a_i, b_i in zip(self.A, self.b):        # Sutherland-Hodgman, one plane
                if len(poly) == 0:
                    break
                f = poly @ a_i - b_i                        # <= 0 inside
                nxt = np.roll(poly, -1, axis=0)
                fn = np.roll(f, -1)
                out = []
                for p, q, fp, fq in zip(poly, nxt, f, fn):
                    if fp <= 0:
                        out.append(p)
                    if (fp <= 0) != (fq <= 0):
                        out.append(p + (q - p) * (fp / (fp - fq)))
                poly = np.array(out).reshape(-1, 2)
            self._poly = poly
        return self._poly

    def _radius(self, v):
        """Chebyshev radius at points v (..., 2) of the plane."""
        return _chebyshev_radius(self.A, self.b, v, v, self.c, self.far)

    def _centre(self):
        """The Chebyshev centre exactly: the optimum of max r s.t. n_i v + r <= h_i,
        |v - c| + r <= far has its active set among {circle}, {circle, i},
        {circle, i, j} and {i, j, k}; every such point is a candidate and the one with
        the largest radius wins."""
        nrm = np.maximum(np.linalg.norm(self.A, axis=1), 1e-300)
        n, h = self.A / nrm[:, None], self.b / nrm
        c, far = self.c, self.far
        cands = [c]
        m = len(n)
        for i in range(m):
            t = 0.5 * (far - (h[i] - n[i] @ c))
            cands.append(c - t * n[i])
            for j in range(i + 1, m):
                dn = n[i] - n[j]
                if dn @ dn < 1e-18:
                    continue
                # the line (n_i - n_j) v = h_i - h_j, and the circle term on it
                p0 = dn * (h[i] - h[j]) / (dn @ dn)
                u = np.array([-dn[1], dn[0]]) / np.sqrt(dn @ dn)
                r0, k = h[i] - n[i] @ p0, n[i] @ u
                w, f = p0 - c, far - r0
                qa, qb, qc = 1.0 - k * k, 2.0 * (w @ u - f * k), w @ w - f * f
                if abs(qa) > 1e-12:
                    disc = qb * qb - 4 * qa * qc
                    if disc >= 0:
                        for sg in (-1.0, 1.0):
                            cands.append(p0 + ((-qb + sg * np.sqrt(disc)) / (2 * qa)) * u)
                for kk in range(j + 1, m):
                    mat = np.array([[n[i][0], n[i][1], 1.0], [n[j][0], n[j][1], 1.0],
                                    [n[kk][0], n[kk][1], 1.0]])
                    if abs(np.linalg.det(mat)) > 1e-12:
                        cands.append(np.linalg.solve(mat, np.array([h[i], h[j], h[kk]]))[:2])
        pts = np.array(cands)
        rad = self._radius(pts)
        j = int(np.argmax(rad))
        return pts[j].copy(), float(rad[j])

    def solve(self, which):
        if not self.direct:
            return self._general.solve(which)
        poly = self._polygon()
        if len(poly) < 3:
            return None
        if which == "centre":
            v, rad = self._centre()
            return (v, rad) if rad >= 0 else None
        kind, i = which
        pts = self._boundary_points()
        if len(pts) == 0:
            return None
        j = int(np.argmin(pts[:, i]) if kind == "min" else np.argmax(pts[:, i]))
        return pts[j].copy(), 0.0

    def _boundary_points(self):
        """Points of the region among which every component's extremes are: polygon
        vertices inside the circle, the polygon edges' crossings of the circle, and the
        circle's own extremes inside the polygon (computed once per program)."""
        if self._extremes is None:
            poly, c, r = self._polygon(), self.c, self.far
            inside = np.hypot(*(poly - c).T) <= r * (1 + 1e-12)
            cands = [poly[inside]]
            dv = np.roll(poly, -1, axis=0) - poly
            e = poly - c
            aa = np.einsum("ij,ij->i", dv, dv)
            bb = 2 * np.einsum("ij,ij->i", e, dv)
            cc = np.einsum("ij,ij->i", e, e) - r * r
            disc = bb * bb - 4 * aa * cc
            ok = (disc >= 0) & (aa > 0)
            for sgn in (-1.0, 1.0):
                t = np.where(ok, (-bb + sgn * np.sqrt(np.maximum(disc, 0)))
                             / (2 * np.where(aa > 0, aa, 1)), np.nan)
                hit = ok & (t >= 0) & (t <= 1)
                cands.append(poly[hit] + t[hit, None] * dv[hit])
            ext = c + r * np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])
            cands.append(ext[np.all(ext @ self.A.T <= self.b + 1e-12, axis=1)])
            self._extremes = np.concatenate(cands)
        return self._extremes


_PROGRAMS = threading.local()


def _programs(k: int, n: int) -> _Programs:
    """Compiled programs per thread (cvxpy problems are not thread-safe)."""
    cache = getattr(_PROGRAMS, "cache", None)
    if cache is None:
        cache = _PROGRAMS.cache = {}
    if (k, n) not in cache:
        cache[(k, n)] = _Interval() if k == 1 else _Polygon(n) if k == 2 else _Programs(k, n)
    return cache[(k, n)]


@dataclass(eq=False)
class PoseSpace:
    """The pose space of one target.

    Attributes
    ----------
    target : str
    model : ObjectModel
    camera, camera_in_base
    fixed : dict
        Fixed components and values (``roll``, ``pitch``, ``z``, and ``yaw`` when a
        wall is bound).
    free : tuple of str
        ``("x", "y", "yaw")`` on an unknown wall, ``("s",)`` (offset along a bound wall).
    A, b : arrays
        Linear domain ``A @ v <= b`` of the free position components.
    far : float
        Range limit (horizontal distance from the camera).
    bounds : dict
        Per free position component (min, max); None when empty.
    interior : ndarray or None
        A point well inside the domain (Chebyshev centre).
    reason : str
        Why the space is empty ('' otherwise).
    constraints : ConstraintSet
        The post-validator (``check``).
    """

    target: str
    model: ObjectModel
    camera: Camera
    camera_in_base: Pose
    fixed: dict
    free: tuple
    A: np.ndarray
    b: np.ndarray
    far: float
    constraints: ConstraintSet
    wall: Pose | None = None
    height: float = 0.0
    height_tol: float = 0.0
    max_yaw: float = np.radians(85.0)
    bounds: dict | None = None
    interior: np.ndarray | None = None
    reason: str = ""
    relations: tuple = ()
    _solved: bool = field(default=False, repr=False)

    # -- solving ---------------------------------------------------------------
    @property
    def position_vars(self) -> tuple:
        return ("s",) if self.wall is not None else ("x", "y")

    def _line(self):
        """p(s) = a + s * d on the bound wall at the target's height."""
        r = self.wall.rotation.as_matrix()
        a = self.wall.xyz + r @ np.array([self.model.thickness, 0.0, self.height])
        return a, r[:, 1]

    def bound_line(self) -> BoundLine | None:
        """The line along the bound wall at the target's height and the wall's yaw
        (:class:`~bpcsp.engine.Validator`); None when no wall is bound."""
        if self.wall is None:
            return None
        a, d = self._line()
        return BoundLine(a, d, float(self.wall.euler[0]))

    def solve(self) -> "PoseSpace":
        """Bounds, feasibility and an interior point (Chebyshev centre) of the free position
        domain."""
        if self._solved:
            return self
        k = len(self.position_vars)
        c = self.camera_in_base.xyz[:2]
        if self.wall is None:
            a, d = np.zeros(2), np.eye(2)
        else:
            a3, d3 = self._line()
            a, d = a3[:2], d3[:2].reshape(2, 1)
        progs = _programs(k, len(self.b))
        progs.set(A=self.A, b=self.b, norms=np.linalg.norm(self.A, axis=1), a=a, d=d, c=c,
                  far=self.far)
        r = progs.solve("centre")
        if r is None or r[1] < 1e-6:
            self.bounds = None
            self.interior = None
            if not self.reason:
                what = f"a wall at {self.height / INCH:.0f} in" if self.wall is not None else \
                    f"the plane {self.height / INCH:.0f} in above the floor"
                self.reason = f"the camera sees no point of {what} for {self.target}"
        else:
            self.interior = np.array(r[0], float).reshape(k)
            bounds = {}
            for i, name in enumerate(self.position_vars):
                lo, hi = progs.solve(("min", i)), progs.solve(("max", i))
                if lo is None or hi is None:       # numerically marginal: the centre only
                    lo = hi = (self.interior, 0.0)
                bounds[name] = (float(lo[0][i]), float(hi[0][i]))
            self.bounds = bounds
        self._solved = True
        return self

    @property
    def empty(self) -> bool:
        self.solve()
        return self.bounds is None

    def __bool__(self) -> bool:
        return not self.empty

    # -- checking ---------------------------------------------------------------
    @property
    def nominal_height(self) -> float | None:
        """Where refinement holds z (None when no height_above relation)."""
        return self.constraints.nominal_height

    def check(self, poses: PoseArray, camera_in_base: Pose | None = None, *,
              relax: float = 1.0) -> CheckResult:
        """Per pose: ok, or which constraint failed and by how much (the post-validator)."""
        return self.constraints.check(poses, camera_in_base or self.camera_in_base,
                                      relax=relax)

    def contains_xy(self, xy: np.ndarray) -> np.ndarray:
        """(N,) whether (x, y) positions (plane case) lie in the linear + range domain."""
        xy = np.atleast_2d(xy)
        lin = np.all(xy @ self.A.T <= self.b + 1e-9, axis=1)
        rng = np.linalg.norm(xy - self.camera_in_base.xyz[:2], axis=1) <= self.far + 1e-9
        return lin & rng

    # -- sampling -----------------------------------------------------------------
    def sample(self, *, fraction: float = 0.5, position_tol: float = 0.20,
               length_tol: float = 0.50, max_samples: int = 20000,
               line_density: float = 4.0) -> PoseArray:
        """Samples at a density set in image space.

        Neighbouring back-projections are ``fraction`` of the wave-1 tolerances apart:
        centres ``fraction * position_tol`` image widths apart on an image grid (each
        pixel of the plane's image is one depth, so the grid covers range too), and
        yaws (relative to the line of sight) whose apparent widths differ by a factor
        ``1 + fraction * length_tol``.  With a wall bound, the samples lie on the line
        along the wall at the target's height, yaw fixed to the wall's.

        Every sample passes :meth:`check`.
        """
        for name, v in (("fraction", fraction), ("position_tol", position_tol),
                        ("length_tol", length_tol), ("line_density", line_density)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= 1e3):
                raise InputError(f"expected a positive number (at most 1000), got {v!r}",
                                 field=name)
        if self.empty:
            return PoseArray.empty()
        step_px = max(2.0, fraction * position_tol * self.camera.width)
        if self.wall is None:
            return self._sample_plane(step_px, 1.0 + fraction * length_tol, max_samples)
        # a line is one-dimensional: sample it `line_density` times denser, which
        # costs a few back-projections and keeps one close to the object's perspective
        # (2x instead of 4x found 7 instead of 11 of 20 taped white covers at 45°)
        return self._sample_line(step_px / line_density,
                                 1.0 + fraction * length_tol / line_density)

    def _yaw_offsets(self, ratio: float) -> np.ndarray:
        cos_min = np.cos(self.max_yaw)
        k = int(np.floor(np.log(1.0 / cos_min) / np.log(ratio)))
        cs = ratio ** -np.arange(k + 1)
        ang = np.arccos(np.clip(cs, cos_min, 1.0))
        ang = np.unique(np.concatenate([ang, [self.max_yaw]]))
        return np.concatenate([-ang[::-1], ang[1:]]) if ang[0] == 0 else \
            np.concatenate([-ang[::-1], ang])

    def _sample_plane(self, step_px, ratio, max_samples):
        """Rows of constant range from the camera, neighbouring rows at most ``ratio``
        apart in scale and ``step_px`` apart in the image; along each row, samples
        ``step_px`` apart in the image.
        """
        cam = self.camera_in_base
        c = cam.xyz
        fwd = cam.rotation.apply([0.0, 0.0, 1.0])
        heading = np.arctan2(fwd[1], fwd[0])
        h_axis = np.array([np.cos(heading), np.sin(heading)])
        lat_axis = np.array([-h_axis[1], h_axis[0]])
        base2cam = cam.inverse()
        lo = max(0.05, float(self.constraints_range()[0]))
        hi = float(self.far)
        # candidate ranges on a fine geometric grid; walk outward keeping rows apart by
        # at most `ratio` in scale and `step_px` in image rows
        fine = lo * np.exp(np.arange(0, np.log(hi / lo) + 1e-9, 0.005))
        centre_pts = np.c_[c[0] + fine * h_axis[0], c[1] + fine * h_axis[1],
                           np.full(len(fine), self.height)]
        v = self.camera.project_points(base2cam.apply(centre_pts))[:, 1]
        # the walk in Python floats (the same IEEE doubles as numpy's scalars, a tenth
        # of their cost: ~560 steps per camera pose)
        fl, vl = fine.tolist(), v.tolist()
        isfinite = math.isfinite
        rows = [0]
        for k in range(1, len(fl)):
            r0 = rows[-1]
            if fl[k] / fl[r0] >= ratio or (isfinite(vl[k]) and isfinite(vl[r0])
                                           and abs(vl[k] - vl[r0]) >= step_px):
                rows.append(k)
        # every row at once (per element the per-row expressions: the same values)
        f = self.camera.fx
        d = fine[rows]
        lat_step = step_px * np.hypot(d, c[2] - self.height) / f
        n = (d * 2.0 / lat_step).astype(np.int64)
        size = 2 * n + 1
        row = np.repeat(np.arange(len(rows)), size)
        start = np.cumsum(size) - size
        lat = (np.arange(int(size.sum())) - start[row] - n[row]) * lat_step[row]
        xy = (c[:2][None] + d[row][:, None] * h_axis[None]) + lat[:, None] * lat_axis[None]
        xy = xy[self.contains_xy(xy)] if len(xy) else xy
        if len(xy) == 0:
            return PoseArray.empty()
        face = np.arctan2(c[1] - xy[:, 1], c[0] - xy[:, 0])
        rel = self._yaw_offsets(ratio)
        yaw = (face[:, None] + rel[None, :]).ravel()
        pos = np.repeat(np.c_[xy, np.full(len(xy), self.height)], len(rel), axis=0)
        if len(pos) > max_samples:
            idx = np.linspace(0, len(pos) - 1, max_samples).astype(int)
            pos, yaw = pos[idx], yaw[idx]
        samples = PoseArray.from_euler(pos, yaw)
        return samples[self.check(samples).ok]

    def constraints_range(self):
        for c in self.constraints:
            if isinstance(c, RangeLimit):
                return c.near, c.far
        return 0.3, self.far

    def _sample_line(self, step_px, ratio):
        lo, hi = self.bounds["s"]
        a, d = self._line()
        dense = np.linspace(lo, hi, 2000)
        pts = a[None] + dense[:, None] * d[None]
        uv = self.camera.project_points(self.camera_in_base.inverse().apply(pts))
        ok = np.all(np.isfinite(uv), 1)
        if not ok.any():
            return PoseArray.empty()
        dense, uv = dense[ok], uv[ok]
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(uv, axis=0), axis=1))])
        rng = np.linalg.norm(a[None] + dense[:, None] * d[None] - self.camera_in_base.xyz,
                             axis=1)
        # walk along the line: a new sample once the image moved step_px or the range
        # (scale) changed by the ratio -- a jump per kept sample, not a Python step per
        # dense point (the arc length only grows: the first index past step_px is a
        # searchsorted; the range is not monotone along a line: the first index whose
        # log-range left the band)
        log_r, log_q = np.log(rng), float(np.log(ratio))
        # every point's first successor step_px further along the arc, at once
        k_arcs = np.searchsorted(arc, arc + step_px, side="left")
        if _WALK_COMPILED and step_px > 0:
            from ._walk_kernel import walk_line

            keep = walk_line(k_arcs, log_r, log_q)
        else:
            keep = _walk_line(k_arcs.tolist(), log_r.tolist(), log_q)
        s = dense[keep]
        pos = a[None] + s[:, None] * d[None]
        yaw = np.full(len(s), self.wall.euler[0])
        samples = PoseArray.from_euler(pos, yaw)
        return samples[self.check(samples).ok]

    def __repr__(self):
        state = "empty: " + self.reason if self.empty else f"bounds {self.bounds}"
        return (f"PoseSpace({self.target}, free={self.free}, fixed="
                f"{ {k: round(v, 4) for k, v in self.fixed.items()} }, {state})")


#: the walk of PoseSpace._sample_line compiled (._walk_kernel) instead of in Python
_WALK_COMPILED = True


def _walk_line(k_arcs: list, lr: list, log_q: float) -> list:
    """The walk in Python floats (the same IEEE doubles; the compiled walk's oracle):
    a few numpy calls per kept sample cost more than the scan of the 2000 points."""
    keep = [0]
    n = len(lr)
    while True:
        j = keep[-1]
        k_arc = k_arcs[j]
        r_j = lr[j]
        k = k_arc
        for i in range(j + 1, min(k_arc, n)):
            if abs(lr[i] - r_j) >= log_q:
                k = i
                break
        if k >= n:
            break
        keep.append(k)
    if keep[-1] != n - 1:
        keep.append(n - 1)
    return keep


def build_pose_space(target: str, model: ObjectModel, relations, camera: Camera,
                     camera_in_base: Pose, *, wall: Pose | None = None, far: float = 5.0,
                     near: float = 0.3, margin_px: float = 10.0,
                     max_yaw: float = np.radians(85.0), wall_distance_tol: float = 0.03
                     ) -> PoseSpace:
    """Derive the pose space of ``target`` from its relations and what is bound."""
    height_rel = next((r for r in relations if r.name == "height_above"), None)
    on_rel = next((r for r in relations if r.name == "on"), None)
    upright = on_rel is not None or any(r.name in ("perpendicular_to", "stands_on")
                                        for r in relations)
    height = height_rel.value if height_rel else 0.0
    tol = height_rel.tolerance if height_rel else 0.0
    cons: list[Constraint] = []
    if height_rel:
        cons.append(HeightAbove(height, tol, name=f"height_above({height_rel.other})"))
    if upright:
        cons.append(Upright(np.radians(5.0)))
    if any(r.name == "faces" for r in relations):
        cons.append(FacesCamera(max_angle=np.radians(89.0)))
    cons.append(RangeLimit(near=near, far=far))
    cons.append(InView(camera, margin_px=max(margin_px, 20.0)))
    normals, offsets = _visibility_cached(camera, camera_in_base, margin_px, near)
    fixed = {"roll": 0.0, "pitch": 0.0} if upright else {}
    if height_rel:
        fixed["z"] = height
    if wall is not None and on_rel is not None:
        cons.append(OnPlane(wall, offset=model.thickness, distance_tol=wall_distance_tol))
        fixed["yaw"] = float(wall.euler[0])
        r = wall.rotation.as_matrix()
        a = wall.xyz + r @ np.array([model.thickness, 0.0, height])
        d = r[:, 1]
        # n . (a + s d) >= c   ->   -(n . d) s <= n . a - c
        A = -(normals @ d)[:, None]
        b = normals @ a - offsets
        free = ("s",)
    else:
        # n . (x, y, h) >= c   ->   -(n_x x + n_y y) <= n_z h - c
        A = -normals[:, :2]
        b = normals[:, 2] * height - offsets
        free = ("x", "y", "yaw")
        wall = None
    space = PoseSpace(target=target, model=model, camera=camera, camera_in_base=camera_in_base,
                      fixed=fixed, free=free, A=A, b=b, far=far,
                      constraints=ConstraintSet(cons, nominal_height=height if height_rel
                                                else None),
                      wall=wall, height=height, height_tol=tol, max_yaw=max_yaw,
                      relations=tuple(relations))
    return space.solve()
