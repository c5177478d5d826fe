"""Synthetic dynamic sequences with full ground truth (poses, depth, dynamic masks), written in the TUM, Bonn and
AirDOS-Shibuya layouts so that every reader and the whole pipeline run on them exactly as on the real datasets.

`write_sequence(out_dir, preset, layout, frames, seed, **knobs) -> Path` writes (or finds cached) one sequence
folder; `PRESETS` names the scenes (walking, balloon, box, static_camera_person, static). Modules: texture
(procedural textures, mip maps), primitives (ray-shape intersections), actors (walkers, balloon, pushed box),
motion (handheld camera, trajectory replay), scene (the room), render (ray casting), sensor (the ideal camera's
noise and exposure, Kinect depth), camera_faults (a real camera's: blur, rolling shutter, auto exposure, white
balance, vignetting, noise, JPEG), photometry (those faults measured on real and generated frames), recording
(one layout's frames and clocks), write (layouts on disk, cache), contact_sheet.
"""

from dy3dgs.data.synthetic.presets import PRESETS, SceneConfig
from dy3dgs.data.synthetic.write import write_sequence

__all__ = ["PRESETS", "SceneConfig", "write_sequence"]
