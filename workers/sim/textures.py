"""Procedural surface textures for the objects' visuals, so image features have something to hold on to.

The thesis's feature-point proxy (ch. 5.5.2) tracks interest points on printed packaging; plain-coloured
primitives have none. An object file may name a pattern (``texture: {pattern: print, seed: 3}``), drawn here
from its seed in the object's colour:

* ``print``: packaging art, rectangles and bands of shades and a few accent colours;
* ``noise``: multi-scale value noise (fur, a high-texture finish);
* ``grain``: wood grain, wavy stripes along the part's length.
"""

from __future__ import annotations

from typing import Callable

import cv2
import numpy as np

SIZE = 128


def _value_noise(rng: np.random.Generator, size: int) -> np.ndarray:
    total = np.zeros((size, size), np.float32)
    for cells, weight in ((4, 0.5), (8, 0.3), (32, 0.2)):
        coarse = rng.uniform(0, 1, (cells, cells)).astype(np.float32)
        total += weight * cv2.resize(coarse, (size, size), interpolation=cv2.INTER_CUBIC)
    return np.clip(total, 0, 1)


def _noise(rng: np.random.Generator, color: np.ndarray) -> np.ndarray:
    shade = _value_noise(rng, SIZE)
    return color * (0.35 + 0.9 * shade[..., None])


def _print(rng: np.random.Generator, color: np.ndarray) -> np.ndarray:
    image = np.ones((SIZE, SIZE, 3), np.float32) * color
    accents = [color * 0.35, np.minimum(color * 1.6 + 0.2, 1.0), rng.uniform(0.1, 0.95, 3).astype(np.float32)]
    for _ in range(30):
        x0, y0 = rng.integers(0, SIZE - 8, 2)
        w, h = rng.integers(6, SIZE // 3, 2)
        image[y0:y0 + h, x0:x0 + w] = accents[rng.integers(len(accents))]
    for _ in range(60):  # marks, like lettering
        x0, y0 = rng.integers(0, SIZE - 6, 2)
        image[y0:y0 + rng.integers(4, 8), x0:x0 + rng.integers(4, 12)] = accents[rng.integers(2)]
    return image


def _grain(rng: np.random.Generator, color: np.ndarray) -> np.ndarray:
    rows = np.arange(SIZE, dtype=np.float32)[:, None]
    cols = np.arange(SIZE, dtype=np.float32)[None, :]
    wobble = 6.0 * np.sin(cols / rng.uniform(9, 15) + rng.uniform(0, 6)) + 3.0 * _value_noise(rng, SIZE) * 4
    stripes = 0.5 + 0.5 * np.sin((rows + wobble) / rng.uniform(2.5, 4.0))
    return color * (0.7 + 0.35 * stripes[..., None])


PATTERNS: dict[str, Callable[[np.random.Generator, np.ndarray], np.ndarray]] = {
    "print": _print, "noise": _noise, "grain": _grain}


def texture_image(pattern: str, color, seed: int = 0) -> np.ndarray:
    """The (SIZE, SIZE, 4) uint8 RGBA texture of ``pattern`` in ``color`` (3 floats in 0..1), drawn from ``seed``.

    Raises:
        ValueError: an unknown pattern (the message lists the known ones).
    """
    try:
        draw = PATTERNS[pattern]
    except KeyError:
        raise ValueError(f"unknown texture pattern {pattern!r}; known: {', '.join(PATTERNS)}") from None
    rgb = np.clip(draw(np.random.default_rng(seed), np.asarray(color, np.float32)[:3]), 0, 1)
    rgba = np.concatenate([rgb, np.ones((SIZE, SIZE, 1), np.float32)], axis=-1)
    return (rgba * 255 + 0.5).astype(np.uint8)
