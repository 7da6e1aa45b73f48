"""The outline the camera sees of a model: what the edge refinement fits.

A wall plate is not its nominal rectangle.  Its outline at the wall is the rectangle;
its flat front face stands ``thickness`` out of the wall, inset by the ``bevel`` of its
rim; light from above makes the top rim shine and casts a shadow below it.  The model
declares these (``bevel``, ``outline_band``: :mod:`bpcsp.model`), and
:func:`visible_outline` turns them into the segments the refinement fits for each
candidate pose:

* each outline edge moved by the model's ``outline_band`` (light and shade), and
* seen obliquely, past ``atan(bevel / thickness)`` from square on, the front face's far
  edge projects outside the outline at the wall (the plate's side face is then hidden
  behind it): that edge is the silhouette, and is fitted instead.

A model that declares neither fits its own points and edges, exactly as before.
"""

from __future__ import annotations

import numpy as np

from ..geometry import Pose
from ._manifold import project_params

__all__ = ["visible_outline", "front_face_points"]


def front_face_points(model) -> np.ndarray:
    """(P, 3) the outline of the flat front face: the outline at the wall inset by the
    model's ``bevel`` (each edge moved inward in the model's plane) and ``thickness``
    out along +X.  For a rectangle (edges meeting at right angles)."""
    pts = np.array(model.points, float)
    centre = pts.mean(0)
    out = pts.copy()
    for i, j in model.edges:
        d = pts[j, 1:] - pts[i, 1:]
        n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
        if np.dot(0.5 * (pts[i, 1:] + pts[j, 1:]) - centre[1:], n) > 0:
            n = -n                                        # inward
        out[[i, j], 1:] += model.bevel * n
    out[:, 0] += model.thickness
    return out


def visible_outline(model, camera, camera_in_base: Pose, theta: np.ndarray, *,
                    silhouette: bool = True):
    """The segments the refinement fits for upright poses ``theta`` (C, 4).

    ``silhouette=False`` leaves out the front face's edge (the band still applies): the
    unbound search does, where a candidate's yaw is what is being estimated -- an
    edge-on candidate's silhouette is a sliver between two parallel lines ~2 px apart,
    which any pair of parallel image lines fits (on the 600 protocol images the unbound
    false positives went from 0.7% to 2.2% with it, for no gain in range).  On a bound
    wall the yaw is the wall's and the silhouette is known.

    Returns
    -------
    points : (P, 3) shared, or (C, 2E, 3) one set per pose
        Model-frame points: with no ``bevel`` the model's ``outline_points`` (its
        points moved by ``outline_band``; the points themselves when there is none);
        with a ``bevel``, per pose and edge the two ends of whichever is outermost in
        the image of the banded edge at the wall and the front face's edge.
    edges : (E, 2) int
        Point index pairs, in the model's edge order.
    """
    base = model.outline_points
    if not silhouette or model.bevel <= 0 or model.thickness <= 0:
        return base, model.edges
    theta = np.atleast_2d(np.asarray(theta, float))
    e = np.asarray(model.edges, int)
    n_p = len(base)
    front = front_face_points(model)
    uv = project_params(camera, camera_in_base, np.concatenate([base, front]), theta)
    ub, uf = uv[:, :n_p], uv[:, n_p:]
    mb = 0.5 * (ub[:, e[:, 0]] + ub[:, e[:, 1]])                     # (C, E, 2)
    mf = 0.5 * (uf[:, e[:, 0]] + uf[:, e[:, 1]])
    d = ub[:, e[:, 1]] - ub[:, e[:, 0]]
    nrm = np.stack([-d[..., 1], d[..., 0]], -1)
    centre = ub.mean(1)[:, None]
    outward = np.sign(np.einsum("cek,cek->ce", mb - centre, nrm))[..., None] * nrm
    use_front = np.einsum("cek,cek->ce", mf - mb, outward) > 0           # (C, E)
    use_front &= np.all(np.isfinite(mf), -1) & np.all(np.isfinite(mb), -1)
    ends = np.stack([e[:, 0], e[:, 1]], 1)                             # (E, 2)
    pts = np.where(use_front[..., None, None], front[ends][None], base[ends][None])
    return pts.reshape(len(theta), 2 * len(e), 3), np.arange(2 * len(e)).reshape(-1, 2)
