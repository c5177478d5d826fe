"""Fixtures of the mask tests: frames 10 -> 11 of the ray-cast box room (tests/tracking/box_room_scene.py), whose
module the test files here import too (this file puts its folder on the path first)."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tracking"))
from box_room_scene import BoxRoomScene  # noqa: E402

from dy3dgs.geometry import invert  # noqa: E402
from dy3dgs.registry import build  # noqa: E402
from dy3dgs.types import Frame  # noqa: E402


@dataclass(frozen=True)
class BoxRoomPair:
    """Two consecutive box-room frames: frame0/frame1 (with sensor depth), the true dynamic mask of frame 0, the
    3x3 K, the true 4x4 T_c1_c0 and the HxWx2 DIS flow 0 -> 1."""

    frame0: Frame
    frame1: Frame
    truth: np.ndarray
    K: np.ndarray
    T_c1_c0: np.ndarray
    flow: np.ndarray


@pytest.fixture(scope="session")
def box_room_pair() -> BoxRoomPair:
    scene = BoxRoomScene()
    (f0, truth, T0), (f1, _, T1) = scene.frames(12)[10:12]
    flow = build("flow", "dis")(f0.rgb, f1.rgb)
    return BoxRoomPair(f0, f1, truth, scene.intrinsics.K, invert(T1) @ T0, flow)
