"""The feature-point proxy (ch. 5.5.2): interest points on the object's image region, matched to a model.

First frame (or after `reset`): the pose comes from the ellipse proxy; good features to track (Shi-Tomasi) are
found in the colour image inside the cluster's pixels, ORB descriptors computed at them, and each keypoint given
the 3D point of its nearest cluster pixel. That is the model. Each later frame: the same extraction, ORB matches
to the model (Hamming distance, Lowe's ratio test ``ratio``), and a rigid transform between the matched points by
RANSAC (OpenCV's, ``ransac_iterations``, inlier distance ``inlier_m``), planar since objects slide on the table:
x, y and the rotation about the vertical, refitted without scale (Kabsch) on the inliers.

When a frame's features do not match (the hand covers the object, it turned too far, a plain surface), the proxy
falls back on the ellipse for that frame, with theta the ellipse axis nearest its last heading, and starts a new
model there, unless the robot may hide part of the object in that frame (the cluster touches the ring around the
self-mask: ``robot_adjacent_fraction`` above ``occluded_fraction``): a model made from what the hand leaves visible,
posed at that part's ellipse, would put every later frame off by the hidden part (measured: 3.7 cm and 21 degrees
off after the hand left), so the model from before stays and is matched again once the hand goes. The quality
says so (``fallback_quality``). Tracking goes on instead of stopping the behaviour. The object's pose is the model pose moved by that transform; theta is a full
heading (no 180-degree ambiguity). Quality: the share of matches that are inliers.

Defaults are the original implementation's (ratio 0.85, 100 RANSAC iterations), except the inlier distance:
0.005 m instead of 0.0025, for the Kinect-like depth noise.
"""

from __future__ import annotations

from typing import ClassVar

import cv2
import numpy as np
from scipy.spatial import cKDTree

from workers.geometry import rigid_2d
from workers.tracker.proxies import ProxyEstimate, ProxyFailed, ProxyInput, register_proxy
from workers.tracker.proxies.ellipse import EllipseProxy


@register_proxy
class FeaturePointsProxy:
    name: ClassVar[str] = "feature_points"
    provides_theta: ClassVar[bool] = True
    needs_color: ClassVar[bool] = True

    def __init__(self, max_features: int = 120, ratio: float = 0.85, ransac_iterations: int = 100,
                 inlier_m: float = 0.005, min_inliers: int = 5, seed: int = 0, fallback_quality: float = 0.1,
                 occluded_fraction: float = 0.0) -> None:
        self.max_features, self.ratio = max_features, ratio
        self.ransac_iterations, self.inlier_m, self.min_inliers, self.seed = ransac_iterations, inlier_m, min_inliers, seed
        self.fallback_quality, self.occluded_fraction = fallback_quality, occluded_fraction
        self._orb = cv2.ORB_create()
        self._matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
        self.reset()

    def reset(self) -> None:
        self._model: tuple[np.ndarray, np.ndarray] | None = None  # descriptors, (k, 2) x-y of the keypoints
        self._model_pose: tuple[float, float, float] | None = None
        self._last_theta: float | None = None

    def _features(self, observation: ProxyInput) -> tuple[np.ndarray, np.ndarray]:
        if observation.color is None:
            raise ProxyFailed("the feature-point proxy needs the colour image")
        cluster = observation.cluster
        color = np.asarray(observation.color, dtype=np.uint8)
        # Work in the cluster's image box, with room for ORB's 31-pixel patches.
        margin = 20
        (u0, v0), (u1, v1) = cluster.pixels.min(axis=0).astype(int), cluster.pixels.max(axis=0).astype(int)
        u0, v0 = max(u0 - margin, 0), max(v0 - margin, 0)
        u1, v1 = min(u1 + margin + 1, color.shape[1]), min(v1 + margin + 1, color.shape[0])
        gray = cv2.cvtColor(color[v0:v1, u0:u1], cv2.COLOR_RGB2GRAY)
        mask = np.zeros(gray.shape, np.uint8)
        mask[cluster.pixels[:, 1] - v0, cluster.pixels[:, 0] - u0] = 255
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
        mask = cv2.erode(mask, np.ones((3, 3), np.uint8))  # corners on the silhouette move with the background
        corners = cv2.goodFeaturesToTrack(gray, self.max_features, 0.01, 3, mask=mask)
        if corners is None:
            raise ProxyFailed("no interest points on the object")
        keypoints = [cv2.KeyPoint(float(x), float(y), 31) for x, y in corners.reshape(-1, 2)]
        keypoints, descriptors = self._orb.compute(gray, keypoints)
        if descriptors is None or len(keypoints) == 0:
            raise ProxyFailed("no ORB descriptors at the interest points")
        uv = np.array([k.pt for k in keypoints], dtype=float) + (u0, v0)
        _, nearest = cKDTree(cluster.pixels.astype(float)).query(uv)
        return descriptors, cluster.points[nearest, :2].astype(float)

    def estimate(self, observation: ProxyInput) -> ProxyEstimate:
        try:
            descriptors, xy = self._features(observation)
        except ProxyFailed:
            return self._fallback(observation, None)
        if self._model is None:
            return self._fallback(observation, (descriptors, xy), quality=1.0)
        try:
            x, y, theta, quality = self._match(descriptors, xy)
        except ProxyFailed:
            return self._fallback(observation, (descriptors, xy))
        self._last_theta = theta
        return ProxyEstimate(x, y, theta, quality=quality)

    def _fallback(self, observation: ProxyInput, features, quality: float | None = None) -> ProxyEstimate:
        """The ellipse's pose, theta its axis nearest the last heading; a new model there when features exist and
        the robot hides none of the object (or there is no model yet)."""
        start = EllipseProxy().estimate(observation)
        theta = start.theta_rad
        if self._last_theta is not None:
            theta += np.pi * round((self._last_theta - theta) / np.pi)
        self._last_theta = theta
        occluded = observation.cluster.robot_adjacent_fraction > self.occluded_fraction
        if features is not None and (self._model is None or not occluded):
            self._model, self._model_pose = features, (start.x_m, start.y_m, theta)
        return ProxyEstimate(start.x_m, start.y_m, theta,
                             quality=self.fallback_quality if quality is None else quality)

    def _match(self, descriptors: np.ndarray, xy: np.ndarray) -> tuple[float, float, float, float]:
        """The pose moved by the rigid transform from the model's features to this frame's, and the inlier share."""
        model_descriptors, model_xy = self._model
        pairs = self._matcher.knnMatch(descriptors, model_descriptors, k=2)
        good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < self.ratio * p[1].distance]
        if len(good) < self.min_inliers:
            raise ProxyFailed(f"{len(good)} feature matches to the model; {self.min_inliers} needed")
        source = model_xy[[m.trainIdx for m in good]]
        target = xy[[m.queryIdx for m in good]]
        cv2.setRNGSeed(self.seed)
        _, mask = cv2.estimateAffinePartial2D(source.astype(np.float32), target.astype(np.float32), method=cv2.RANSAC,
                                              ransacReprojThreshold=self.inlier_m, maxIters=self.ransac_iterations)
        best = np.zeros(len(good), dtype=bool) if mask is None else mask.ravel().astype(bool)
        if best.sum() < self.min_inliers:
            raise ProxyFailed(f"{int(best.sum())} of {len(good)} matches agree on a motion; {self.min_inliers} needed")
        rotation, translation = rigid_2d(source[best], target[best])
        x0, y0, theta0 = self._model_pose
        x, y = rotation @ np.array([x0, y0]) + translation
        return float(x), float(y), theta0 + float(np.arctan2(rotation[1, 0], rotation[0, 0])), float(best.mean())
