"""The sphere proxy (ch. 3.3): the x, y of a sphere fitted by RANSAC to the cluster's points.

Open3D has no sphere model, so the fit is here: each hypothesis is the sphere through 4 random points (the linear
system of x^2 + y^2 + z^2 + D x + E y + F z + G = 0), scored by the points within ``inlier_m`` of its surface;
the best is refined by linear least squares on its inliers. A partly occluded round object keeps a stable
centre, where the centroid of its visible points would drift. Quality: the inlier share.

The estimate is bounded by the cluster's own extent: the sphere's centre, clamped to the x-y box of the cluster's
points. A ball seen from above has its centre's x, y under its visible cap, so a round object loses nothing; on an
object that is not a ball the best sphere through the points can be far larger than the object and centred beside
it (in the tests, a patch of a large curved surface gives a centre 20 cm off), and the robot would push toward a
point beside the object. Inside the object's extent a sphere on a box stays what the thesis's proxy is there:
noise (measured on main before this bound: up to 7.5 cm off a box).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.tracker.proxies import ProxyEstimate, ProxyFailed, ProxyInput, register_proxy


def _sphere_through(points: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Least-squares sphere (centre, radius) through ``points`` (k >= 4, 3), or None when degenerate."""
    design = np.column_stack([points, np.ones(len(points))])
    rhs = -(points ** 2).sum(axis=1)
    solution, _, rank, _ = np.linalg.lstsq(design, rhs, rcond=None)
    if rank < 4:
        return None
    centre = -solution[:3] / 2
    radius_sq = float(centre @ centre - solution[3])
    return (centre, float(np.sqrt(radius_sq))) if radius_sq > 0 else None


def fit_sphere(points: np.ndarray, inlier_m: float = 0.004, iterations: int = 100, min_radius_m: float = 0.01,
               max_radius_m: float = 0.3, seed: int = 0, score_points: int = 400) -> tuple[np.ndarray, float, float]:
    """RANSAC sphere fit: (centre, radius, inlier share). Raises ProxyFailed when no sphere fits.

    All hypotheses are solved and scored at once (batched 4 x 4 systems, one distance matrix over at most
    ``score_points`` of the points); the best is refined on its inliers among all of them.
    """
    points = np.asarray(points, dtype=float)
    if len(points) < 4:
        raise ProxyFailed(f"a sphere needs 4 points or more, got {len(points)}")
    rng = np.random.default_rng(seed)
    picks = np.array([rng.choice(len(points), 4, replace=False) for _ in range(iterations)])
    quads = points[picks]  # (k, 4, 3)
    design = np.concatenate([quads, np.ones((iterations, 4, 1))], axis=2)
    rhs = -(quads ** 2).sum(axis=2)
    solvable = np.abs(np.linalg.det(design)) > 1e-12
    if not solvable.any():
        raise ProxyFailed("the points are degenerate (coplanar): no sphere through them")
    solution = np.linalg.solve(design[solvable], rhs[solvable][..., None])[..., 0]
    centres = -solution[:, :3] / 2
    radius_sq = np.einsum("ij,ij->i", centres, centres) - solution[:, 3]
    radii = np.sqrt(np.maximum(radius_sq, 0.0))
    plausible = (radius_sq > 0) & (radii >= min_radius_m) & (radii <= max_radius_m)
    if not plausible.any():
        raise ProxyFailed(f"no sphere of radius {min_radius_m:g} to {max_radius_m:g} m fits the points")
    centres, radii = centres[plausible], radii[plausible]
    scored = points if len(points) <= score_points else points[rng.choice(len(points), score_points, replace=False)]
    distances = np.linalg.norm(scored[None, :, :] - centres[:, None, :], axis=2)
    counts = (np.abs(distances - radii[:, None]) < inlier_m).sum(axis=1)
    best = int(np.argmax(counts))
    centre, radius = centres[best], float(radii[best])
    inliers = np.abs(np.linalg.norm(points - centre, axis=1) - radius) < inlier_m
    refined = _sphere_through(points[inliers]) if inliers.sum() >= 4 else None
    if refined is not None and min_radius_m <= refined[1] <= max_radius_m:
        centre, radius = refined
        inliers = np.abs(np.linalg.norm(points - centre, axis=1) - radius) < inlier_m
    return centre, radius, float(inliers.mean())


@register_proxy
class SphereProxy:
    name: ClassVar[str] = "sphere"
    provides_theta: ClassVar[bool] = False
    needs_color: ClassVar[bool] = False

    def __init__(self, inlier_m: float = 0.004, iterations: int = 100, seed: int = 0) -> None:
        self.inlier_m, self.iterations, self.seed = inlier_m, iterations, seed

    def reset(self) -> None:
        pass

    def estimate(self, observation: ProxyInput) -> ProxyEstimate:
        points = np.asarray(observation.cluster.points, dtype=float)
        centre, _, share = fit_sphere(points, self.inlier_m, self.iterations, seed=self.seed)
        x, y = np.clip(centre[:2], points[:, :2].min(axis=0), points[:, :2].max(axis=0))
        return ProxyEstimate(float(x), float(y), quality=share)
