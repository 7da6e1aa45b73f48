"""Step 6b of sense(): fit clusters (thesis 4.3.6).

Fits sharing an image feature, transitively, are one cluster; the strongest fit stands
for it.  Among a cluster's members a few of clearly different yaw are kept as
alternatives for refinement, which alone tells a wrong-yaw back-projection from the
right one.
"""

from __future__ import annotations

import numpy as np

__all__ = ["fit_clusters", "cluster_step", "yaw_alternatives"]


def fit_clusters(best: np.ndarray, strength: np.ndarray, mask: np.ndarray
                 ) -> tuple[list, dict]:
    """Clusters among the fits in ``mask``: (winner indices strongest first,
    {winner: member indices})."""
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return [], {}
    lab = shared_feature_components(best[idx])
    winners, members = [], {}
    for c in np.unique(lab):
        group = idx[lab == c]
        winners.append(group[np.argmax(strength[group])])
        members[winners[-1]] = group
    return sorted(winners, key=lambda i: -strength[i]), members


def cluster_step(best, strength, valid, *, validate_first: bool = True):
    """Winners among valid fits and the rejected clusters' winners.

    ``validate_first`` (DESIGN.md 8.4) clusters the valid and the invalid fits apart, so
    that a strong invalid fit cannot suppress a true one; False is the thesis's order
    (cluster, then validate the winners).  Returns (winners, rejected, members).
    """
    if validate_first:
        winners, members = fit_clusters(best, strength, valid)
        rejected, more = fit_clusters(best, strength, ~valid)
        members.update(more)
        return winners, rejected, members
    all_w, members = fit_clusters(best, strength, np.ones(len(valid), bool))
    return ([i for i in all_w if valid[i]], [i for i in all_w if not valid[i]], members)


def yaw_alternatives(winners, members: dict, strength, yaw, max_alternatives: int,
                     min_yaw_diff: float = np.radians(10)) -> list:
    """Per winner: itself and up to ``max_alternatives`` members (by strength) whose yaw
    differs from every chosen one by more than ``min_yaw_diff``."""
    groups = []
    for w in winners:
        group = members.get(w, np.array([w]))
        order = group[np.argsort(-strength[group], kind="stable")]
        chosen, rest = [w], order
        while len(chosen) <= max_alternatives and len(rest):
            # members skipped here stay too close, as the chosen set only grows
            dyaw = np.abs(np.angle(np.exp(1j * (yaw[rest][:, None] - yaw[chosen][None, :]))))
            far = np.flatnonzero(np.all(dyaw > min_yaw_diff, axis=1))
            if len(far) == 0:
                break
            chosen.append(int(rest[far[0]]))
            rest = rest[far[0] + 1:]
        groups.append(chosen)
    return groups


def shared_feature_components(best: np.ndarray) -> np.ndarray:
    """Connected components of fits (rows of ``best``, image feature per model edge,
    -1 for none) linked by a shared image feature: each fit's label is the smallest fit
    index of its component (min-label propagation over the fit-feature graph, a few
    array passes; a scipy sparse graph costs more to build for a few hundred fits)."""
    n = len(best)
    lab = np.arange(n)
    rows, cols = np.nonzero(best >= 0)
    if len(rows) == 0:
        return lab
    _, feat = np.unique(best[rows, cols], return_inverse=True)
    n_feat = int(feat.max()) + 1
    while True:
        flab = np.full(n_feat, n)
        np.minimum.at(flab, feat, lab[rows])
        new = lab.copy()
        np.minimum.at(new, rows, flab[feat])
        if np.array_equal(new, lab):
            return lab
        lab = new
