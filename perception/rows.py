"""Row and column helpers for (N, K) arrays of few columns: unique rows, column extremes.

``np.unique(a, axis=0)`` sorts the rows as a structured array, several times slower than a
sort of one int64 per row; for the grid cells and index pairs the segmentation deduplicates
(a few columns of bounded integers) a mixed-radix key gives the same rows in the same
(lexicographic) order. Likewise numpy reduces an (N, K) array along axis 0 (``min``,
``max``, ``all(axis=1)``) in a strided loop many times slower than K reductions of one
column each: :func:`column_min`, :func:`column_max` and :func:`in_box` give the same
results one column at a time. The same holds for a reduction along a short last axis (the
K = 3 components or colour channels of an (…, K) array): :func:`last_sum`, :func:`last_max`
and :func:`last_min` add or compare the K slices one after another, as numpy itself adds
fewer than eight entries, so the results are the same to the bit.
"""

from __future__ import annotations

import numpy as np


def row_keys(rows: np.ndarray) -> np.ndarray:
    """(N,) int64 keys of (N, K) integer ``rows`` that order like the rows (lexicographic).

    Raises:
        ValueError: the columns' ranges do not fit one int64 key.
    """
    a = np.asarray(rows, dtype=np.int64)
    if a.ndim != 2:
        raise ValueError(f"rows must be 2-D, got shape {a.shape}")
    if not len(a):
        return np.zeros(0, dtype=np.int64)
    a = a - column_min(a)
    span = column_max(a) + 1
    if float(np.prod(span.astype(np.float64))) >= 2.0**62:
        raise ValueError(f"rows span {span.tolist()}: too large for one int64 key")
    key = np.zeros(len(a), dtype=np.int64)
    for col, s in zip(a.T, span, strict=True):
        key = key * s + col
    return key


def unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.unique(rows, axis=0, return_inverse=True, return_counts=True)`` for (N, K)
    integer rows: the unique rows (sorted), each row's index into them, and the counts."""
    a = np.asarray(rows, dtype=np.int64)
    _, first, inverse, counts = np.unique(
        row_keys(a), return_index=True, return_inverse=True, return_counts=True
    )
    return a[first], inverse.reshape(-1).astype(np.int64), counts.astype(np.int64)


def column_min(a: np.ndarray) -> np.ndarray:
    """(K,) minimum of every column of (N, K) ``a``, N ≥ 1: ``a.min(axis=0)``, exactly."""
    return np.array([a[:, k].min() for k in range(a.shape[1])], dtype=a.dtype)


def column_max(a: np.ndarray) -> np.ndarray:
    """(K,) maximum of every column of (N, K) ``a``, N ≥ 1: ``a.max(axis=0)``, exactly."""
    return np.array([a[:, k].max() for k in range(a.shape[1])], dtype=a.dtype)


def in_box(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(N,) bool: the rows of (N, K) ``points`` strictly between ``lo`` and ``hi`` (K,) in
    every column, ``np.all((points > lo) & (points < hi), axis=1)``."""
    out = np.ones(len(points), dtype=bool)
    for k in range(points.shape[1]):
        col = points[:, k]
        out &= (col > lo[k]) & (col < hi[k])
    return out


def last_sum(a: np.ndarray) -> np.ndarray:
    """``a.sum(axis=-1)`` of (…, K) ``a``, K ≥ 1, the K slices added in order (bit for bit
    numpy's sum for K < 8, which adds fewer than eight entries one after another)."""
    out = np.array(a[..., 0], copy=True)
    for k in range(1, a.shape[-1]):
        out += a[..., k]
    return out


def last_max(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=-1)`` of (…, K) ``a``, K ≥ 1, one slice at a time."""
    out = np.array(a[..., 0], copy=True)
    for k in range(1, a.shape[-1]):
        np.maximum(out, a[..., k], out=out)
    return out


def last_min(a: np.ndarray) -> np.ndarray:
    """``a.min(axis=-1)`` of (…, K) ``a``, K ≥ 1, one slice at a time."""
    out = np.array(a[..., 0], copy=True)
    for k in range(1, a.shape[-1]):
        np.minimum(out, a[..., k], out=out)
    return out
