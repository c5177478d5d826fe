"""Rolling-shutter correction of image observations: where a global-shutter camera at the frame's instant would
have seen them.

A rolling-shutter sensor reads its rows top to bottom over `readout_s`. The middle row sees the frame's instant
(its timestamp); row v is read tau(v) = (v / (H - 1) - 1/2) * readout_s later. A camera turning at angular
velocity w therefore bends every frame: the point seen at row v was seen by the camera rotated by exp(w tau(v)).
Over a readout of 20 ms a hand's shake (~0.07 rad/s) turns the camera by about 0.04 degrees, a few tenths of a
pixel at the processing resolution, and the error is different in every frame.

The correction here is rotation-only (a camera's translation over 20 ms moves near points by far less) and
first-order in time: the rotation over the readout is the fraction tau / frame_dt of the frame-to-frame rotation
(the constant-velocity prior of the pose solve). Only the geometry uses corrected positions; LK keeps measuring
raw image positions.
"""

from __future__ import annotations

import numpy as np

from dy3dgs.geometry import so3_log


def correct_rolling_shutter(uv: np.ndarray, K: np.ndarray, height: int, R_c1_c0: np.ndarray, readout_s: float,
                            frame_dt_s: float) -> np.ndarray:
    """(n, 2) pixel positions observed by a rolling shutter -> (n, 2) positions a global shutter at the frame's
    instant would see, float64.

    K: 3x3 intrinsics of those pixels; height: image rows (the readout spans rows 0..height-1); R_c1_c0: the
    camera's rotation over one frame interval (points from the previous camera to this one, X_c1 = R X_c0);
    readout_s: top-to-bottom readout time (s; 0 returns uv unchanged); frame_dt_s: the frame interval (s)."""
    uv = np.asarray(uv, dtype=np.float64)
    if readout_s <= 0 or len(uv) == 0:
        return uv.copy()
    if frame_dt_s <= 0:
        raise ValueError(f"frame_dt_s={frame_dt_s} must be > 0")
    w_per_frame = so3_log(R_c1_c0)  # rotation vector over one frame (rad)
    if not np.isfinite(w_per_frame).all() or float(np.linalg.norm(w_per_frame)) < 1e-12:
        return uv.copy()
    # fraction of a frame interval between the frame's instant and each row's readout
    fraction = (uv[:, 1] / max(height - 1, 1) - 0.5) * (readout_s / frame_dt_s)
    K_inv = np.linalg.inv(K)
    rays = np.concatenate([uv, np.ones((len(uv), 1))], axis=1) @ K_inv.T
    # X_row = R_f X_mid with R_f = exp(f w): the mid-row camera sees R_f^T X_row. For the small angles involved
    # R_f^T x ~ x - f (w x x), one cross product per point instead of one matrix exponential
    corrected = rays - fraction[:, None] * np.cross(w_per_frame[None, :], rays)
    z = np.where(np.abs(corrected[:, 2]) < 1e-12, 1e-12, corrected[:, 2])
    pix = (corrected / z[:, None]) @ K.T
    return pix[:, :2]
