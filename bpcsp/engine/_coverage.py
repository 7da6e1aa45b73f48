"""Outline coverage: how much of a projected model's outline image edges lie on.

The final score of a detection and the "edges seen" test (sense step 7) use it; so does
the choice between a refined pose and its mirror image.
"""

from __future__ import annotations

import numpy as np

from ._manifold import associate_edges

__all__ = ["outline_coverage", "outline_coverages"]


def outline_coverage(uv, edges, imf, *, max_dist_px: float = 1.5,
                max_angle: float = np.radians(6.0)):
    """Outline coverage of one projected model (see :func:`outline_coverages`).

    Returns (mean coverage in 0..1, supporting image feature indices, (E,) coverage
    per model edge).
    """
    score, support, cover = outline_coverages(np.asarray(uv, float)[None], edges, imf,
                                         max_dist_px=max_dist_px, max_angle=max_angle)
    return float(score[0]), support[0], cover[0]


def outline_coverages(uvs, edges, imf, *, max_dist_px: float = 1.5,
                 max_angle: float = np.radians(6.0)):
    """Outline coverage of C projected models (C, P, 2) at once: the fraction of each
    model edge's length that image edges lie on (within ``max_dist_px`` and
    ``max_angle``), averaged over the model's edges; each image edge supports one model
    edge only (the nearest), so an outline collapsed edge-on onto one image edge cannot
    score.

    Partial (occluded) edges count for the part that is seen, unlike wave-2
    similarity, which penalises their length.

    Returns (scores (C,), list of C supporting image feature index arrays, (C, E)
    coverage per model edge).
    """
    uvs = np.asarray(uvs, float)
    n_c, n_e = len(uvs), len(edges)
    cover = np.zeros((n_c, n_e))
    supports = [np.zeros(0, int) for _ in range(n_c)]
    finite = np.flatnonzero(np.all(np.isfinite(uvs), axis=(1, 2))) if n_c else np.zeros(0, int)
    if len(imf) == 0 or len(finite) == 0:
        return cover.mean(1) if n_e else np.zeros(n_c), supports, cover
    cc, seg, edge = associate_edges(uvs[finite], edges, imf.p1, imf.p2,
                                     max_dist_px=max_dist_px, max_angle=max_angle,
                                     min_overlap=0.0)
    if len(cc) == 0:
        return cover.mean(1), supports, cover
    cc = finite[cc]
    a = uvs[cc, edges[edge, 0]]
    d = uvs[cc, edges[edge, 1]] - a
    le = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
    u = d / le[:, None]
    mid = 0.5 * (imf.p1[seg] + imf.p2[seg])
    perp = np.abs((mid[:, 0] - a[:, 0]) * -u[:, 1] + (mid[:, 1] - a[:, 1]) * u[:, 0])
    # each image edge supports the nearest model edge of its candidate only
    order = np.lexsort((perp, seg, cc))
    key_c, key_s = cc[order], seg[order]
    first = np.ones(len(order), bool)
    first[1:] = (key_c[1:] != key_c[:-1]) | (key_s[1:] != key_s[:-1])
    sel = order[first]
    cc, seg, edge, a, u, le = cc[sel], seg[sel], edge[sel], a[sel], u[sel], le[sel]
    t1 = np.einsum("qi,qi->q", imf.p1[seg] - a, u)
    t2 = np.einsum("qi,qi->q", imf.p2[seg] - a, u)
    lo = np.clip(np.minimum(t1, t2), 0, le)
    hi = np.clip(np.maximum(t1, t2), 0, le)
    # union length of the intervals of each (candidate, edge): sorted by start, each
    # interval adds what reaches beyond the furthest end before it in its group
    g = cc * n_e + edge
    order = np.lexsort((lo, g))
    g, lo, hi = g[order], lo[order], hi[order]
    big = float(np.max(le)) * 4.0 + 1.0
    run = np.maximum.accumulate(hi + g * big) - g * big
    prev = np.empty_like(run)
    prev[0] = -np.inf
    prev[1:] = run[:-1]
    prev[np.r_[True, g[1:] != g[:-1]]] = -np.inf
    total = np.bincount(g, weights=np.clip(hi - np.maximum(lo, prev), 0, None),
                        minlength=n_c * n_e).reshape(n_c, n_e)
    edge_len = np.linalg.norm(uvs[:, edges[:, 1]] - uvs[:, edges[:, 0]], axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        cover = np.where(np.isfinite(edge_len), np.minimum(1.0, total / np.maximum(edge_len, 1e-9)), 0.0)
    seg_sorted = np.lexsort((seg, cc))
    cs, ss = cc[seg_sorted], seg[seg_sorted]
    bounds = np.searchsorted(cs, np.arange(n_c + 1))
    for c in np.unique(cs):
        supports[c] = np.unique(ss[bounds[c]:bounds[c + 1]])
    return cover.mean(1), supports, cover
