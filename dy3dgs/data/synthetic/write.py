"""Write a synthetic recording to disk in the TUM, Bonn or AirDOS-Shibuya layout, cached.

TUM / Bonn (`rgbd_dataset_freiburg3_synth_<preset>_<hash>/`, `rgbd_bonn_synth_<preset>_<hash>/`):
  rgb/<stamp>.png (8-bit RGB), depth/<stamp>.png (16-bit, metres x 5000, 0 = no data), rgb.txt and depth.txt
  (3 comment lines, then `timestamp path`), groundtruth.txt (3 comment lines, then `timestamp tx ty tz qx qy qz
  qw`, T_wc of the colour camera at 100 Hz), dynamic_mask/<rgb stamp>.png (255 = dynamic). Stamps are "%.6f".
Shibuya (`shibuya_synth_<preset>_<hash>/`), named as AirDOS-Shibuya's KITTI-style stereo loader reads it:
  image_0/000000.png ..., depth_0/000000.npy (float32 metres), dynamic_mask_0/000000.png, times.txt (one time in
  seconds per line, first frame at 0), gt_pose.txt: one row per image `t tx ty tz qx qy qz qw`, the form of
  the AirDOS-Shibuya data description and of its evaluation script (which reads it as a TUM trajectory; the
  TartanAir tools' 7-column pose_left.txt has no time column: readers accept both). Poses are NED: camera
  body x forward, y right, z down, in a world frame that is NED too (x = our y, y = our x, z down).

Caching: the folder is generated under a temporary name and renamed into place after a completion marker
(`.synthetic_complete.json`, holding the parameters and their hash) is written inside it, so a folder with a
marker is always complete, a crash leaves only a temporary folder, and a second call returns at once.
Every folder also holds `dy3dgs_synthetic.json` (generator, preset, layout, frames, seed): the marker readers
report as `sequence.data_kind == "synthetic"` (dy3dgs.data.marker), so a stand-in under a real name is known.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from dy3dgs.data.marker import SYNTHETIC_MARKER, data_kind_of, write_marker
from dy3dgs.data.synthetic.presets import SceneConfig, as_dict, resolve
from dy3dgs.data.synthetic.recording import LAYOUT_INTRINSICS, TUM_EPOCH_S, Recording
from dy3dgs.errors import ConfigError
from dy3dgs.geometry import rotation_to_quat
from dy3dgs.progress import Progress

GENERATOR_VERSION = 1  # bump when the output of the same parameters changes: it invalidates caches
MARKER = ".synthetic_complete.json"
GROUND_TRUTH_HZ = 100.0

# NED camera axes in OpenCV camera coordinates: ned = P @ cv (x_ned = z_cv, y_ned = x_cv, z_ned = y_cv)
P_NED_FROM_CV = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
# our world (x, y, z up) in a NED world: x_n = y, y_n = x, z_n = -z (a proper rotation)
W_NED_FROM_WORLD = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def pose_to_ned(T_wc: np.ndarray) -> np.ndarray:
    """(..., 4, 4) OpenCV-camera poses in our world -> NED-camera poses in the NED world."""
    out = np.array(T_wc, dtype=np.float64, copy=True)
    out[..., :3, :3] = W_NED_FROM_WORLD @ T_wc[..., :3, :3] @ P_NED_FROM_CV.T
    out[..., :3, 3] = T_wc[..., :3, 3] @ W_NED_FROM_WORLD.T
    return out


def folder_name(preset: str, layout: str, digest: str) -> str:
    prefix = {"tum": "rgbd_dataset_freiburg3_synth", "bonn": "rgbd_bonn_synth", "shibuya": "shibuya_synth"}[layout]
    return f"{prefix}_{preset}_{digest}"


def _parameters(preset: str, layout: str, frames: int, seed: int, config: SceneConfig) -> dict:
    params = {"generator_version": GENERATOR_VERSION, "preset": preset, "layout": layout, "frames": frames,
              "seed": seed, "config": as_dict(config)}
    if config.trajectory:  # the replayed file's content, not just its name, decides the output
        params["trajectory_sha256"] = hashlib.sha256(Path(config.trajectory).expanduser().read_bytes()).hexdigest()
    return params


def _marker_info(params: dict) -> dict:
    """What the data-kind marker (dy3dgs.data.marker) records of a generated sequence."""
    return {key: params[key] for key in ("generator_version", "preset", "layout", "frames", "seed")}


def _digest(params: dict) -> str:
    return hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()[:10]


def _is_complete(folder: Path, digest: str) -> bool:
    try:
        return json.loads((folder / MARKER).read_text()).get("hash") == digest
    except (OSError, ValueError):
        return False


def write_sequence(out_dir: Path, preset: str = "walking", layout: str = "tum", frames: int | None = None,
                   seed: int = 0, name: str | None = None, workers: int | None = None, progress: bool = False,
                   **knobs) -> Path:
    """Generate (or find cached) one sequence folder inside `out_dir` and return its path.

    preset: a key of PRESETS; layout: "tum" | "bonn" | "shibuya"; frames: count (None = the preset's 300);
    knobs: SceneConfig fields (people, object_scale, object_speed, camera_speed, camera_amplitude, noise,
    exposure_drift, trajectory, trajectory_scale, depth_range_m, depth_holes, fps, supersample);
    name: the folder's name (or relative path) instead of the default `<layout prefix>_<preset>_<hash>`, e.g.
    "rgbd_bonn_balloon2" or "TartanAir_shibuya/RoadCrossing03" for a stand-in of a real sequence under a data root; workers: processes rendering frames (None = up to 2 when there are
    many frames; does not change the output); progress: show frames written, rate and time left on a terminal
    (dy3dgs.progress: never in logs or CI).
    """
    if layout not in LAYOUT_INTRINSICS:
        raise ConfigError(f"unknown synthetic layout {layout!r}; layouts are: {', '.join(LAYOUT_INTRINSICS)}")
    config = resolve(preset, **({} if frames is None else {"frames": frames}), **knobs)
    params = _parameters(preset, layout, config.frames, seed, config)
    digest = _digest(params | {"name": name})
    out_dir = Path(out_dir).expanduser()
    final = out_dir / (name or folder_name(preset, layout, digest))
    if _is_complete(final, digest):
        if data_kind_of(final) == "synthetic" and not (final / SYNTHETIC_MARKER).exists():
            write_marker(final, _marker_info(params))  # a cached folder from before the data-kind marker
        return final
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".tmp-{final.name}-{uuid.uuid4().hex[:8]}"  # same file system: rename is atomic
    try:
        with Progress(config.frames, f"writing {final.name}", enabled=progress) as shown:
            _write(tmp, final.name, config, layout, seed, workers, shown)
        write_marker(tmp, _marker_info(params))
        (tmp / MARKER).write_text(json.dumps(params | {"hash": digest}, indent=1, sort_keys=True))
        if final.exists() and not _is_complete(final, digest):
            shutil.rmtree(final)  # a stale folder of other parameters under a fixed `name`
        try:
            os.rename(tmp, final)
        except OSError:
            if not _is_complete(final, digest):  # not a concurrent writer finishing first: a real failure
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final


def _write(folder: Path, name: str, config: SceneConfig, layout: str, seed: int, workers: int | None,
           shown: Progress) -> None:
    recording = Recording(config, layout, config.frames, seed)
    if layout == "shibuya":
        for sub in ("image_0", "depth_0", "dynamic_mask_0"):
            (folder / sub).mkdir(parents=True)
        _write_shibuya_text(folder, recording)
    else:
        for sub in ("rgb", "depth", "dynamic_mask"):
            (folder / sub).mkdir(parents=True)
        _write_tum_text(folder, name, recording)
    n_workers = workers if workers is not None else (min(2, os.cpu_count() or 1) if config.frames >= 30 else 1)
    chunks = [list(range(i, config.frames, n_workers)) for i in range(n_workers)]
    if n_workers <= 1:
        _write_frames(folder, config, layout, seed, chunks[0], shown.update)
    else:
        _write_in_subprocesses(folder, config, layout, seed, chunks, shown)


def _frames_written(folder: Path, layout: str) -> int:
    return sum(1 for _ in (folder / ("image_0" if layout == "shibuya" else "rgb")).iterdir())


def _write_in_subprocesses(folder: Path, config: SceneConfig, layout: str, seed: int,
                           chunks: list[list[int]], shown: Progress) -> None:
    """Render the chunks of frames in parallel `python -m dy3dgs.data.synthetic.worker` processes.

    Plain subprocesses rather than multiprocessing: fork would copy a caller's locked threads (torch, a mapper),
    and spawn re-imports the caller's __main__, which fails for `python -c`, stdin or unguarded scripts."""
    package_root = str(Path(__file__).resolve().parents[3])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [package_root, os.environ.get("PYTHONPATH")])),
               OMP_NUM_THREADS="1")
    jobs, logs = [], []
    for chunk in chunks:
        job = json.dumps({"folder": str(folder), "config": as_dict(config), "layout": layout, "seed": seed,
                          "indices": chunk})
        logs.append(tempfile.TemporaryFile("w+"))  # a file, not a pipe: nobody reads while the workers run
        jobs.append(subprocess.Popen([sys.executable, "-m", "dy3dgs.data.synthetic.worker", job], env=env,
                                     stdout=subprocess.DEVNULL, stderr=logs[-1], text=True))
    while any(process.poll() is None for process in jobs):
        if shown.enabled:
            shown.update(_frames_written(folder, layout))
        time.sleep(0.2)
    shown.update(_frames_written(folder, layout))
    failures = []
    for process, log_file in zip(jobs, logs):
        log_file.seek(0)
        stderr = log_file.read()
        log_file.close()
        if process.returncode != 0:
            failures.append(stderr.strip().splitlines()[-1] if stderr.strip() else f"exit {process.returncode}")
    if failures:
        raise RuntimeError(f"synthetic frame worker failed while writing {folder}: {failures[0]}")


def _write_frames(folder: Path, config: SceneConfig, layout: str, seed: int, indices: list[int],
                  done: Callable[[int], None] | None = None) -> int:
    """Render and write frames `indices` (in a worker process or in-line); returns how many. `done(count)` is
    called after each frame."""
    recording = Recording(config, layout, config.frames, seed)
    for count, i in enumerate(indices, start=1):
        frame = recording.frame(i)
        bgr = np.ascontiguousarray(frame.rgb[..., ::-1])
        mask = frame.mask.astype(np.uint8) * 255
        if layout == "shibuya":
            _imwrite(folder / "image_0" / f"{i:06d}.png", bgr)
            np.save(folder / "depth_0" / f"{i:06d}.npy", frame.depth.astype(np.float32))
            _imwrite(folder / "dynamic_mask_0" / f"{i:06d}.png", mask)
        else:
            rgb_name = f"{TUM_EPOCH_S + recording.times[i]:.6f}.png"
            depth_name = f"{TUM_EPOCH_S + recording.depth_times[i]:.6f}.png"
            _imwrite(folder / "rgb" / rgb_name, bgr)
            _imwrite(folder / "depth" / depth_name, np.rint(frame.depth * 5000.0).astype(np.uint16))
            _imwrite(folder / "dynamic_mask" / rgb_name, mask)
        if done is not None:
            done(count)
    return len(indices)


def _imwrite(path: Path, image: np.ndarray) -> None:
    if not cv2.imwrite(str(path), image):
        raise OSError(f"could not write {path}")


def _tq_rows(poses: np.ndarray) -> np.ndarray:
    """(N, 4, 4) poses -> (N, 7) rows tx ty tz qx qy qz qw."""
    return np.concatenate([poses[:, :3, 3], rotation_to_quat(poses[:, :3, :3])], axis=1)


def _write_tum_text(folder: Path, name: str, recording: Recording) -> None:
    bag = f"'{name}.bag'"  # the header names the recording's bag file, as TUM's do
    rgb_lines = [f"{TUM_EPOCH_S + t:.6f} rgb/{TUM_EPOCH_S + t:.6f}.png" for t in recording.times]
    depth_lines = [f"{TUM_EPOCH_S + t:.6f} depth/{TUM_EPOCH_S + t:.6f}.png" for t in recording.depth_times]
    (folder / "rgb.txt").write_text(f"# color images\n# file: {bag}\n# timestamp filename\n"
                                    + "\n".join(rgb_lines) + "\n")
    (folder / "depth.txt").write_text(f"# depth maps\n# file: {bag}\n# timestamp filename\n"
                                      + "\n".join(depth_lines) + "\n")
    # motion capture runs from a little before the first frame to a little after the last
    step = 1.0 / GROUND_TRUTH_HZ
    gt_times = np.arange(-0.05, recording.times[-1] + 0.05 + 1e-9, step)
    poses = np.stack([recording.pose(t) for t in gt_times])
    rows = _tq_rows(poses)
    lines = [f"{TUM_EPOCH_S + t:.6f} " + " ".join(f"{x:.7f}" for x in row) for t, row in zip(gt_times, rows)]
    (folder / "groundtruth.txt").write_text(f"# ground truth trajectory\n# file: {bag}\n"
                                            "# timestamp tx ty tz qx qy qz qw\n" + "\n".join(lines) + "\n")


def _write_shibuya_text(folder: Path, recording: Recording) -> None:
    (folder / "times.txt").write_text("".join(f"{t:.6f}\n" for t in recording.times))
    poses = pose_to_ned(np.stack([recording.pose(t) for t in recording.times]))
    rows = _tq_rows(poses)
    (folder / "gt_pose.txt").write_text("".join(
        f"{t:.6f} " + " ".join(f"{x:.7f}" for x in row) + "\n" for t, row in zip(recording.times, rows)))
