"""What the pushing hand must keep clear of: the scene's obstacles as a height map.

The camera sees the tops of the objects on the table; a point ``h`` above the table means the
column below it is taken (an object stands on the table). :class:`ObstacleMap` keeps, per
x–y cell of the table, the highest such point, leaving out the target being pushed (which the
hand is meant to touch). The planner asks it where the hand may be lowered, whether the hand's
sweep along the push meets another object, and whether the pushed object's path is free.

Pure numpy (and ``scipy.ndimage`` for the dilation), world frame, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter

from bus.errors import InputError


@dataclass(frozen=True)
class ObstacleMap:
    """The tops of the obstacles over the table, on a regular x–y grid, world frame.

    Attributes:
        origin_xy: (2,) float64 x, y of the lower corner of cell (0, 0), metres.
        cell_m: the cells' side, metres.
        top_z: (nx, ny) float64 the highest obstacle point of each cell, metres; the table
            height where a cell holds none.
        table_z_m: the table surface, metres.
    """

    origin_xy: np.ndarray
    cell_m: float
    top_z: np.ndarray
    table_z_m: float

    @staticmethod
    def from_points(
        points_world: np.ndarray,
        min_xy: np.ndarray,
        max_xy: np.ndarray,
        table_z_m: float,
        exclude_min_world: np.ndarray | None = None,
        exclude_max_world: np.ndarray | None = None,
        exclude_margin_m: float = 0.015,
        min_height_m: float = 0.01,
        min_points: int = 2,
        cell_m: float = 0.01,
    ) -> ObstacleMap:
        """The map of the scene points (N, 3) over the table rectangle ``min_xy``–``max_xy``.

        Args:
            points_world: (N, 3) scene points, world frame (non-finite rows are dropped).
            min_xy: (2,) lower x, y corner of the mapped area.
            max_xy: (2,) upper corner.
            table_z_m: the table surface.
            exclude_min_world: optional (3,) lower corner of the target's box; points within
                ``exclude_margin_m`` of its x–y footprint are not obstacles.
            exclude_max_world: optional (3,) upper corner.
            exclude_margin_m: how far around the target's footprint points are left out.
            min_height_m: points lower than this above the table are the table.
            min_points: a cell is taken when it holds at least this many points above
                ``min_height_m`` (single stray depth pixels are not objects).
            cell_m: the cells' side.

        Raises:
            InputError: bad shapes or an empty area.
        """
        pts = np.asarray(points_world, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InputError(f"obstacle points must be (N, 3), got {pts.shape}")
        lo = np.asarray(min_xy, dtype=np.float64)[:2]
        hi = np.asarray(max_xy, dtype=np.float64)[:2]
        if not (cell_m > 0 and np.all(hi > lo)):
            raise InputError(f"obstacle map area {lo.tolist()}–{hi.tolist()} is empty")
        n = np.maximum(np.ceil((hi - lo) / cell_m).astype(int), 1)
        top = np.full((int(n[0]), int(n[1])), float(table_z_m))
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        pts = pts[pts[:, 2] > table_z_m + min_height_m]
        if exclude_min_world is not None and exclude_max_world is not None:
            elo = np.asarray(exclude_min_world, dtype=np.float64)[:2] - exclude_margin_m
            ehi = np.asarray(exclude_max_world, dtype=np.float64)[:2] + exclude_margin_m
            pts = pts[~np.all((pts[:, :2] >= elo) & (pts[:, :2] <= ehi), axis=1)]
        ij = np.floor((pts[:, :2] - lo) / cell_m).astype(int)
        inside = np.all((ij >= 0) & (ij < n), axis=1)
        ij, z = ij[inside], pts[inside, 2]
        if len(z):
            flat = ij[:, 0] * int(n[1]) + ij[:, 1]
            count = np.bincount(flat, minlength=top.size)
            highest = np.full(top.size, -np.inf)
            np.maximum.at(highest, flat, z)
            taken = count >= max(min_points, 1)
            top.reshape(-1)[taken] = highest[taken]
        return ObstacleMap(lo, float(cell_m), top, float(table_z_m))

    def with_points(self, points_world: np.ndarray, radius_m: float = 0.0) -> ObstacleMap:
        """This map with the cells within ``radius_m`` (a square window) of the points (M, 3)
        raised to their heights — e.g. where the hand met something it had not seen."""
        pts = np.atleast_2d(np.asarray(points_world, dtype=np.float64))
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        top = self.top_z.copy()
        base = np.floor((pts[:, :2] - self.origin_xy) / self.cell_m).astype(int)
        r = int(np.ceil(radius_m / self.cell_m))
        for di in range(-r, r + 1):
            for dj in range(-r, r + 1):
                ij = base + np.array([di, dj])
                inside = np.all((ij >= 0) & (ij < np.array(top.shape)), axis=1)
                np.maximum.at(top, (ij[inside, 0], ij[inside, 1]), pts[inside, 2])
        return ObstacleMap(self.origin_xy, self.cell_m, top, self.table_z_m)

    def dilated(self, radius_m: float) -> ObstacleMap:
        """Every cell raised to the highest top within ``radius_m`` (a square window)."""
        k = 2 * int(np.ceil(radius_m / self.cell_m)) + 1
        if k <= 1:
            return self
        top = maximum_filter(self.top_z, size=k, mode="nearest")
        return ObstacleMap(self.origin_xy, self.cell_m, np.asarray(top), self.table_z_m)

    def top_at(self, xy: np.ndarray) -> np.ndarray:
        """(M,) the obstacle top under the points ``xy`` (M, 2); the table outside the map."""
        p = np.atleast_2d(np.asarray(xy, dtype=np.float64))[:, :2]
        ij = np.floor((p - self.origin_xy) / self.cell_m).astype(int)
        n = np.array(self.top_z.shape)
        inside = np.all((ij >= 0) & (ij < n), axis=1)
        out = np.full(len(p), self.table_z_m)
        out[inside] = self.top_z[ij[inside, 0], ij[inside, 1]]
        return out

    def highest_within(self, min_xy: np.ndarray, max_xy: np.ndarray) -> float:
        """The highest obstacle top over the rectangle ``min_xy``–``max_xy`` (2,) each."""
        lo = np.floor((np.asarray(min_xy, dtype=np.float64)[:2] - self.origin_xy) / self.cell_m)
        hi = np.floor((np.asarray(max_xy, dtype=np.float64)[:2] - self.origin_xy) / self.cell_m)
        n = np.array(self.top_z.shape)
        i0, j0 = np.clip(lo.astype(int), 0, n - 1)
        i1, j1 = np.clip(hi.astype(int), 0, n - 1)
        if hi[0] < 0 or hi[1] < 0 or lo[0] >= n[0] or lo[1] >= n[1]:
            return self.table_z_m
        return float(self.top_z[i0 : i1 + 1, j0 : j1 + 1].max())

    @property
    def highest_m(self) -> float:
        """The highest obstacle top in the map."""
        return float(self.top_z.max()) if self.top_z.size else self.table_z_m
