"""features.edge_extensions: a plate's outline edges end at its corners; a rectangle cut
from a table leg and a shadow continues past them (issue 16)."""

from __future__ import annotations

import cv2
import numpy as np
from hypothesis import given, settings, strategies as st

from bpcsp.features import edge_extensions


def _frame(seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(170, 1.5, (240, 320)).astype(np.float32)


def _rect(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)


@settings(max_examples=25, deadline=None)
@given(x0=st.floats(60, 200), y0=st.floats(40, 120), w=st.floats(14, 40),
       h=st.floats(24, 60), dark=st.floats(30, 90), seed=st.integers(0, 1000))
def test_a_plate_s_edges_end_at_its_corners(x0, y0, w, h, dark, seed):
    img = _frame(seed)
    cv2.rectangle(img, (int(x0), int(y0)), (int(x0 + w), int(y0 + h)), 170 - dark, -1)
    img = np.clip(cv2.GaussianBlur(img, (0, 0), 0.8), 0, 255).astype(np.uint8)
    corners = _rect(int(x0), int(y0), int(x0 + w), int(y0 + h))
    sup = edge_extensions(img, corners)
    assert sup.shape == (1, 4)
    assert (sup >= 0.8).sum() == 0, sup


def test_a_leg_s_edges_continue_past_the_fitted_corners():
    # a dark leg 20 px wide from the top of the frame to the bottom; a "plate" fitted
    # on its two sides and two shadow lines across: its vertical edges continue
    img = _frame()
    cv2.rectangle(img, (150, 0), (170, 239), 60, -1)
    img[100:102, :] -= 25                                     # a shadow line across
    img[140:142, :] -= 25
    img = np.clip(cv2.GaussianBlur(img, (0, 0), 0.8), 0, 255).astype(np.uint8)
    sup = edge_extensions(img, _rect(150, 100, 170, 140))[0]
    assert (sup >= 0.8).sum() >= 2, sup
    # many outlines at once, and nothing for an empty list
    both = edge_extensions(img, np.stack([_rect(150, 100, 170, 140), _rect(40, 60, 60, 90)]))
    assert both.shape == (2, 4)
    assert edge_extensions(img, np.zeros((0, 4, 2))).shape == (0, 4)
