"""Shading normals for solids: smooth over gentle bends, sharp across creases (as "auto smooth" in
modelling tools), so a scanned face shows no facets and a box keeps its edges."""

from __future__ import annotations

import numpy as np

CREASE_DEGREES = 40.0  # faces meeting at a sharper angle than this are shaded apart


def corner_normals(vertices: np.ndarray, faces: np.ndarray, crease: float = CREASE_DEGREES) -> np.ndarray:
    """One unit normal per face corner (F, 3, 3): the area-weighted mean of the normals of the faces
    around that corner's vertex that bend less than `crease` degrees from the corner's own face."""
    tri = np.asarray(vertices, dtype=np.float64)[faces]
    weighted = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # length: twice the area
    unit = weighted / np.maximum(np.linalg.norm(weighted, axis=1, keepdims=True), 1e-30)
    corner_face = np.repeat(np.arange(len(faces)), 3)
    order = np.argsort(faces.ravel(), kind="stable")  # corners grouped by vertex
    sorted_vertex = faces.ravel()[order]
    starts = np.flatnonzero(np.r_[True, sorted_vertex[1:] != sorted_vertex[:-1]])
    counts = np.diff(np.r_[starts, len(order)])
    group = np.repeat(np.arange(len(starts)), counts)
    pairs = counts[group]  # each corner meets every corner of its vertex, itself included
    a = np.repeat(np.arange(len(order)), pairs)
    b = starts[group[a]] + np.arange(len(a)) - np.repeat(np.cumsum(pairs) - pairs, pairs)
    fa, fb = corner_face[order[a]], corner_face[order[b]]
    keep = np.einsum("ij,ij->i", unit[fa], unit[fb]) > np.cos(np.radians(crease))
    target, source = order[a][keep], weighted[fb[keep]]
    summed = np.stack([np.bincount(target, source[:, k], minlength=3 * len(faces)) for k in range(3)], axis=1)
    lengths = np.linalg.norm(summed, axis=1, keepdims=True)
    summed = np.where(lengths > 0, summed / np.maximum(lengths, 1e-30), np.repeat(unit, 3, axis=0))
    return summed.reshape(-1, 3, 3)
