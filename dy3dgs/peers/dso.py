"""DSO (Direct Sparse Odometry, Engel, Koltun and Cremers, TPAMI 2018) as a peer: `method=dso`.

DSO is the classic static-world monocular odometry: no dynamic mask at all. This module runs its `dso_dataset`
program (built by `make dso`, see scripts/build_dso.sh) on any sequence our readers read:

1. the frames, read through our reader (so undistortion, stride, resize are ours), go into a scratch folder as
   `images/000000.png ...` (links to the stored files where those are the frames, else PNGs written from
   `Frame.rgb`), with `times.txt` beside `images/` (`index timestamp`) and a distortion-free pinhole `calib.txt`
   from our intrinsics;
2. `dso_dataset files=... calib=... preset=P mode=1 nogui=1 quiet=1 nolog=1` runs in that folder, under a
   timeout; its wall time, CPU time and peak RSS are those of its own process (os.wait4);
3. `result_all.txt` (every tracked frame, written by the compat patch; upstream's `result.txt` holds only the
   keyframes that left the window) is read, its timestamps (printed to 15 significant digits) are mapped back to
   our frame timestamps, and the trajectory of the tracked frames is scored by our evaluation.

DSO is not deterministic (threads): a sweep runs its cells as repeats (`repeat=`), and the tables take medians.
"""

from __future__ import annotations

import logging
import os
import shutil
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from omegaconf import DictConfig

from dy3dgs.data.base import readable_frames
from dy3dgs.errors import ConfigError, DatasetError, Dy3dgsError
from dy3dgs.peers import PeerError
from dy3dgs.peers.record import PeerRun, write_peer_record
from dy3dgs.types import Intrinsics, Trajectory

log = logging.getLogger(__name__)

#: where `make dso` puts the program, under the cache folder (DY3DGS_CACHE, default ~/.cache/dy3dgs)
DEFAULT_BUILD = Path("dso") / "build" / "bin" / "dso_dataset"
#: image files DSO (OpenCV imread) reads in place; others are written as PNG
LINKABLE_SUFFIXES = (".png", ".jpg", ".jpeg")
#: what DSO prints when it gives up on the sequence, and when it starts over (failed initialisation)
LOST_LINE, RESET_LINE = "LOST!!", "RESETTING!"
BUILD_HINT = "build it with `make dso` (or set DY3DGS_DSO / method.binary to a dso_dataset program)"


class DsoNotBuilt(PeerError):
    """The dso_dataset program is not where the config, DY3DGS_DSO or the default build location says."""


# --- the program ---------------------------------------------------------------------------------------------
def find_binary(configured: str | None, cache_dir: str | Path) -> Path:
    """The dso_dataset program: `configured` (method.binary, which defaults to $DY3DGS_DSO), else $DY3DGS_DSO,
    else `cache_dir`/dso/build/bin/dso_dataset (where `make dso` builds it). Raises DsoNotBuilt, one line."""
    chosen = configured or os.environ.get("DY3DGS_DSO")
    if chosen:
        path = Path(str(chosen)).expanduser()
        if not (path.is_file() and os.access(path, os.X_OK)):
            raise DsoNotBuilt(f"method.binary={path} is not an executable dso_dataset; {BUILD_HINT}")
        return path
    path = Path(str(cache_dir)).expanduser() / DEFAULT_BUILD
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise DsoNotBuilt(f"DSO is not built (no dso_dataset at {path}); {BUILD_HINT}")
    return path


# --- input folder --------------------------------------------------------------------------------------------
def calib_text(intrinsics: Intrinsics) -> str:
    """DSO's calibration file for undistorted frames: pinhole fx fy cx cy in absolute pixels (DSO's convention for
    absolute values is OpenCV's, pixel (0, 0) centred on the first pixel), input size, no rectification ("none"),
    output size = input size."""
    K = intrinsics
    if K.has_distortion:
        raise ConfigError(f"the sequence's frames carry lens distortion {K.distortion}; DSO is given an undistorted "
                          f"pinhole camera: set seq.undistort=true (or give undistorted images)")
    if K.cx < 1 and K.cy < 1:
        # DSO reads cx, cy < 1 as a calibration relative to the image size
        raise ConfigError(f"principal point ({K.cx}, {K.cy}) px would be read by DSO as relative; check the "
                          f"sequence's intrinsics")
    fx, fy, cx, cy = (float(v) for v in (K.fx, K.fy, K.cx, K.cy))
    return f"Pinhole {fx!r} {fy!r} {cx!r} {cy!r} 0\n{K.width} {K.height}\nnone\n{K.width} {K.height}\n"


def times_text(timestamps: np.ndarray) -> str:
    """DSO's times.txt: `index timestamp` per image (timestamps in s, full precision)."""
    return "".join(f"{i} {float(t)!r}\n" for i, t in enumerate(np.asarray(timestamps, dtype=np.float64)))


@dataclass
class DsoInput:
    """A scratch folder DSO reads: `images` (000000.png ...), `calib` (calib.txt), times.txt beside images/.

    timestamps: (N,) float64 s of the images, in order; linked: images that are links to the stored files;
    skipped: frames our reader could not read (left out, bad_frames=skip)."""

    images: Path
    calib: Path
    timestamps: np.ndarray
    linked: int
    skipped: int


def _same_pixels(path: Path, rgb: np.ndarray) -> bool:
    """True when `path` decodes (as DSO's OpenCV does, 8-bit) to exactly the frame `rgb` (HxWx3 uint8 RGB)."""
    stored = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if stored is None or stored.dtype != np.uint8 or stored.ndim != 3 or stored.shape[2] != 3:
        return False
    return stored.shape == rgb.shape and np.array_equal(stored[..., ::-1], rgb)


def write_input(sequence, folder: Path, skip_bad: bool = False) -> DsoInput:
    """Write the DSO input folder for `sequence` (a dy3dgs Sequence) into `folder`.

    A frame is a link to its stored file where the reader says the frame is that file (`image_file`), the file is
    PNG/JPEG and decodes to the same pixels; else it is written as PNG from `Frame.rgb`. A frame the reader cannot
    read stops with its error, or with `skip_bad` is left out (counted in `skipped`), as in our own runs
    (`readable_frames`)."""
    images = folder / "images"
    images.mkdir(parents=True, exist_ok=True)
    timestamps: list[float] = []
    skipped_frames: list[int] = []
    linked = 0
    for index, frame in readable_frames(sequence, skip_bad, skipped_frames.append):
        number = len(timestamps)
        source = sequence.image_file(index)
        if source is not None and source.suffix.lower() in LINKABLE_SUFFIXES and _same_pixels(source, frame.rgb):
            (images / f"{number:06d}{source.suffix.lower()}").symlink_to(source.resolve())
            linked += 1
        elif not cv2.imwrite(str(images / f"{number:06d}.png"), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR)):
            raise PeerError(f"cannot write {images / f'{number:06d}.png'}; check free space in {folder}")
        timestamps.append(frame.timestamp)
    if len(timestamps) < 2:
        raise DatasetError(f"{sequence.label}: {len(timestamps)} readable frames; DSO needs a sequence")
    stamps = np.asarray(timestamps, dtype=np.float64)
    (folder / "times.txt").write_text(times_text(stamps))
    calib = folder / "calib.txt"
    calib.write_text(calib_text(sequence.intrinsics))
    return DsoInput(images=images, calib=calib, timestamps=stamps, linked=linked, skipped=len(skipped_frames))


# --- running it ----------------------------------------------------------------------------------------------
@dataclass
class ProcessStats:
    """One finished run of the program: exit code (negative: killed by that signal), wall time (s), user + system
    CPU time (s), peak RSS (MB = 2**20 bytes), whether the timeout killed it."""

    returncode: int
    wall_s: float
    cpu_s: float
    peak_rss_mb: float
    timed_out: bool


def command_line(binary: Path, data: DsoInput, preset: int, mode: int, extra_args: list[str] | None = None) -> list[str]:
    """dso_dataset's arguments: no GUI, no logs, no sample output (which prints every pose and costs time)."""
    return [str(binary), f"files={data.images}", f"calib={data.calib}", f"preset={int(preset)}",
            f"mode={int(mode)}", "nogui=1", "quiet=1", "nolog=1", *[str(a) for a in extra_args or ()]]


def run_process(argv: list[str], cwd: Path, log_path: Path, timeout_s: float) -> ProcessStats:
    """Run `argv` in `cwd` (stdout and stderr to `log_path`), killing it (and its process group) after
    `timeout_s`. Wall time, CPU time and peak RSS are the child's own (os.wait4), not the sum over earlier
    children as RUSAGE_CHILDREN would give."""
    with open(log_path, "wb") as out:
        start = time.perf_counter()
        proc = subprocess.Popen(argv, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        timed_out = False
        try:
            while True:
                pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
                if pid == proc.pid:
                    break
                if time.perf_counter() - start > timeout_s and not timed_out:
                    timed_out = True
                    try:
                        os.killpg(proc.pid, signal.SIGKILL)
                    except ProcessLookupError:  # exited between the two calls: reaped next time round
                        pass
                time.sleep(0.02)
        except BaseException:
            # interrupted (Ctrl-C, SIGTERM of a sweep job): the program must not outlive the run
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.wait4(proc.pid, 0)
            proc.returncode = -signal.SIGKILL
            raise
        wall_s = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    return ProcessStats(returncode=proc.returncode, wall_s=wall_s, cpu_s=usage.ru_utime + usage.ru_stime,
                        peak_rss_mb=usage.ru_maxrss / 1024.0, timed_out=timed_out)


# --- its output ----------------------------------------------------------------------------------------------
def read_result(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """DSO's result file (`timestamp tx ty tz qx qy qz qw` per tracked frame, camera-to-world) -> (N,) timestamps
    in s and (N, 4, 4) poses. Lines with non-finite numbers (a diverged pose) are left out with a warning."""
    from dy3dgs.eval.trajectory_io import read_tum_trajectory

    try:
        traj = read_tum_trajectory(path)
    except DatasetError as exc:
        raise PeerError(f"DSO's output is unreadable: {exc}") from None
    finite = np.isfinite(traj.poses).all(axis=(1, 2)) & np.isfinite(traj.timestamps)
    if not finite.all():
        log.warning("%s: %d poses with non-finite numbers left out", path, int((~finite).sum()))
    return traj.timestamps[finite], traj.poses[finite]


def map_timestamps(printed: np.ndarray, frame_timestamps: np.ndarray, tolerance_s: float, source: str) -> np.ndarray:
    """Index into `frame_timestamps` (s, increasing) of each of DSO's `printed` timestamps (s, 15 significant
    digits): the nearest frame, which must lie within `tolerance_s` and be claimed only once. An unmatched or
    doubly matched line is a PeerError naming `source`."""
    frames = np.asarray(frame_timestamps, dtype=np.float64)
    printed = np.asarray(printed, dtype=np.float64)
    if len(printed) == 0:
        return np.zeros(0, dtype=int)
    right = np.clip(np.searchsorted(frames, printed), 1, len(frames) - 1) if len(frames) > 1 else np.zeros(
        len(printed), dtype=int)
    left = np.maximum(right - 1, 0)
    nearest = np.where(np.abs(frames[left] - printed) <= np.abs(frames[right] - printed), left, right)
    error = np.abs(frames[nearest] - printed)
    bad = np.flatnonzero(error > tolerance_s)
    if len(bad):
        k = int(bad[0])
        raise PeerError(f"{source}: line {k + 1} has timestamp {printed[k]!r}, {error[k]:.3g} s from the nearest "
                        f"frame ({frames[nearest[k]]!r}), beyond method.timestamp_tolerance_s={tolerance_s:g}; "
                        f"{len(bad)} such lines (was times.txt written for another sequence?)")
    unique, counts = np.unique(nearest, return_counts=True)
    if (counts > 1).any():
        frame = int(unique[counts > 1][0])
        raise PeerError(f"{source}: several lines map to frame {frame} (t={frames[frame]!r}); "
                        f"method.timestamp_tolerance_s={tolerance_s:g} is wider than the frame spacing")
    return nearest


def tracked_trajectory(result_file: Path, frame_timestamps: np.ndarray, tolerance_s: float) -> Trajectory:
    """The tracked frames of DSO's `result_file` as a Trajectory at our frame timestamps, in time order."""
    printed, poses = read_result(result_file)
    indices = map_timestamps(printed, frame_timestamps, tolerance_s, str(result_file))
    order = np.argsort(indices, kind="stable")
    return Trajectory(np.asarray(frame_timestamps, dtype=np.float64)[indices[order]], poses[order])


def _count_lines(log_path: Path, line: str) -> int:
    try:
        return sum(1 for text in log_path.read_text(errors="replace").splitlines() if text.strip() == line)
    except OSError:
        return 0


# --- one run -------------------------------------------------------------------------------------------------
def run(cfg: DictConfig, out_dir: Path) -> dict[str, Any]:
    """Run DSO on `cfg.seq` with the settings of `cfg.method` (conf/method/dso.yaml), write the run record into
    `out_dir` and the records folder, return its metrics. Raises Dy3dgsError subclasses before writing anything
    when the program or the sequence is unusable; a crash, a timeout or an empty result is a failed run, recorded
    as such (status "failed", an "X" in the tables) and its reason logged."""
    from dy3dgs import registry
    from dy3dgs.pipeline import check_data_root

    method = cfg.method
    binary = find_binary(method.get("binary"), cfg.cache_dir)
    check_data_root(cfg)
    sequence = registry.build("dataset", cfg.seq)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scratch_root = Path(str(method.scratch_dir)).expanduser() if method.get("scratch_dir") else None
    if scratch_root is not None:
        scratch_root.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix="dso_", dir=scratch_root))
    try:
        data = write_input(sequence, scratch, skip_bad=str(cfg.bad_frames) == "skip")
        log_path = out_dir / "dso_output.txt"
        argv = command_line(binary, data, method.preset, method.mode, list(method.get("extra_args") or []))
        stats = run_process(argv, scratch, log_path, float(method.timeout_s))
        result = _collect(scratch, out_dir, data, stats, len(sequence), log_path, float(method.timestamp_tolerance_s),
                          float(method.timeout_s))
    finally:
        if not method.get("keep_scratch"):
            shutil.rmtree(scratch, ignore_errors=True)
    result.extra.update(dso_command=" ".join(argv), dso_binary=str(binary), dso_images_linked=data.linked)
    metrics = write_peer_record(cfg, out_dir, sequence, result)
    if result.status != "ok":
        # a result (a tracking failure, "X" in the tables), recorded with its process figures, not a crash
        log.error("DSO run failed: %s", result.error)
    return metrics


def _collect(scratch: Path, out_dir: Path, data: DsoInput, stats: ProcessStats, frames_in_sequence: int,
             log_path: Path, tolerance_s: float, timeout_s: float) -> PeerRun:
    """DSO's outputs in `scratch` (copied into `out_dir`) -> a PeerRun; a crash, timeout or missing result is a
    failed run with an empty trajectory and the reason."""
    lost = _count_lines(log_path, LOST_LINE) > 0
    extra = {"reinitialisations": _count_lines(log_path, RESET_LINE), "dso_gave_up": lost,
             "dso_returncode": stats.returncode}
    for name in ("result_all.txt", "result.txt"):
        if (scratch / name).is_file():
            shutil.copyfile(scratch / name, out_dir / f"dso_{name}")
    empty = Trajectory(np.zeros(0), np.zeros((0, 4, 4)))
    common = dict(frames_in_sequence=frames_in_sequence, frames_given=len(data.timestamps),
                  skipped_frames=data.skipped, wall_s=stats.wall_s, mem_peak_mb=stats.peak_rss_mb, cpu_s=stats.cpu_s,
                  extra=extra)
    error = None
    if stats.timed_out:
        error = f"DSO did not finish within method.timeout_s={timeout_s:g} s (its output: {log_path})"
    elif stats.returncode != 0:
        error = f"DSO exited with code {stats.returncode} (its output: {log_path})"
    elif not (scratch / "result_all.txt").is_file():
        error = (f"DSO wrote no result_all.txt (its output: {log_path}); the program lacks the compat patch that "
                 f"writes every tracked frame: rebuild it with `make dso` (DSO_PATCH=../shared/peers/dso/compat.patch)")
    if error is not None:
        return PeerRun(trajectory=empty, keyframe_timestamps=[], frames_processed=len(data.timestamps),
                       status="failed", error=error, **common)
    try:
        trajectory = tracked_trajectory(out_dir / "dso_result_all.txt", data.timestamps, tolerance_s)
        keyframes = (tracked_trajectory(out_dir / "dso_result.txt", data.timestamps, tolerance_s).timestamps
                     if (out_dir / "dso_result.txt").is_file() else np.zeros(0))
    except Dy3dgsError as exc:
        return PeerRun(trajectory=empty, keyframe_timestamps=[], frames_processed=len(data.timestamps),
                       status="failed", error=str(exc), **common)
    if lost and len(trajectory):
        # it stops right after the frame it lost: the frames after that one were never processed
        processed = int(np.searchsorted(data.timestamps, trajectory.timestamps[-1])) + 2
    else:
        processed = len(data.timestamps)
    status, error = ("ok", None) if len(trajectory) else (
        "failed", f"DSO tracked no frame ({'it lost tracking' if lost else 'it never initialised'}; its output: {log_path})")
    return PeerRun(trajectory=trajectory, keyframe_timestamps=[float(t) for t in keyframes],
                   frames_processed=min(processed, len(data.timestamps)), status=status, error=error, **common)
