"""Unique rows of small non-negative integer arrays, by one scalar key per row.

``np.unique(a, axis=0)`` sorts the rows as a structured array, several times slower than a
sort of one int64 per row; for the grid cells and index pairs the segmentation deduplicates
(a few columns of bounded integers) a mixed-radix key gives the same rows in the same
(lexicographic) order.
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
    a = a - a.min(axis=0)
    span = a.max(axis=0) + 1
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
