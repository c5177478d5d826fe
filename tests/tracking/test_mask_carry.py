"""Carrying a frame's mask and P(dynamic) map into the next frame along the flow."""

from __future__ import annotations

import numpy as np

from dy3dgs.tracking.mask_carry import warp_map_forward, warp_mask_forward


def test_a_probability_map_moves_with_the_flow_and_the_largest_value_wins():
    values = np.zeros((20, 30), np.float32)
    values[5:10, 5:10] = 0.7
    values[5:10, 12:14] = 0.9
    flow = np.zeros((20, 30, 2), np.float32)
    flow[..., 0] = 3.0  # everything moves 3 px right
    flow[5:10, 12:14, 0] = -4.0  # the small patch lands on the big one's new place
    out = warp_map_forward(values, flow, close_px=1)
    assert out[7, 9] == np.float32(0.9)  # both landed there: the larger wins
    assert out[7, 12] == np.float32(0.7)
    assert out[7, 5] == 0.0 and out.dtype == np.float32


def test_the_bool_mask_carry_is_the_map_carry_thresholded():
    mask = np.zeros((20, 30), bool)
    mask[4:12, 6:15] = True
    flow = np.full((20, 30, 2), 2.0, np.float32)
    carried = warp_mask_forward(mask, flow)
    assert carried[6:14, 8:17].all() and not carried[:5].any()
