"""``minigrid-fourrooms``'s reward features, in a module of their own: sealed workers import
this one and never the environment's (docs/architecture.md, "Sealed mode")."""

from __future__ import annotations

import numpy as np


class CompactStateFeatures:
    """Features of a step's next compact state (x, y, direction, goal x, goal y) on a
    ``size``×``size`` grid: at goal, x, y, goal x, goal y, goal − agent (x, y), their L1
    distance (scaled to [0, 1] or [-1, 1]), then the one-hot direction: (..., 12) float32."""

    def __init__(self, size: int):
        self.size = size

    def __call__(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        s = np.asarray(next_obs, dtype=np.float32)
        x, y, gx, gy = s[..., 0], s[..., 1], s[..., 3], s[..., 4]
        scale = self.size - 1
        at_goal = ((x == gx) & (y == gy)).astype(np.float32)
        facing = np.eye(4, dtype=np.float32)[s[..., 2].astype(int)]
        columns = [at_goal, x / scale, y / scale, gx / scale, gy / scale, (gx - x) / scale, (gy - y) / scale,
                   (np.abs(gx - x) + np.abs(gy - y)) / (2 * scale)]
        return np.concatenate([np.stack(columns, axis=-1), facing], axis=-1)
