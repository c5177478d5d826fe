"""Measures of a camera's photometric faults on a run of frames: noise, blur, exposure steps, white balance and
vignetting, computed the same way on real and on generated frames so the generator's strengths can be set to
match (results/synthetic/camera_faults.md).

    python -m dy3dgs.data.synthetic.photometry [--frames 90] [--seed 0] [--sheet PNG]

prints the Markdown table of results/synthetic/camera_faults.md and writes the contact sheet of real and
generated frames (results/synthetic/camera_faults_contact_sheet.png).

- noise (8-bit levels): the high-pass residual of a 3x3 Laplacian-of-differences kernel (Immerkaer 1996; 6 sigma
  for white noise), its mean absolute value over the flattest quarter of the image (lowest smoothed gradient)
  times sqrt(pi / 2) / 6, as sigma;
- blur (pixels): median 10-90 % rise width of the strongest edges, sampled across each edge along its gradient;
  a perfectly sharp step reads about 1 px; also the variance of the Laplacian (content-dependent, for reference);
- exposure: |log| of the ratio of consecutive frames' mean brightness, its median, 95th percentile and the
  share of frame pairs above 5 % (steps; a frame's median brightness is an integer level, too coarse here);
- white balance: standard deviation over the run of log(R/G) and log(B/G) of the frames' mean colours;
- vignetting: mean brightness of the outer ring (radius over 0.9 of the half-diagonal) over the centre disc
  (under 0.3), on the frames' average (content averages out, the lens falloff stays).
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterable

import cv2
import numpy as np

_NOISE_KERNEL = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)
_EDGE_SAMPLES = np.linspace(-6.0, 6.0, 49, dtype=np.float32)  # 0.25 px steps across an edge


@dataclass
class Photometry:
    """Fault measures of one run of frames (units in the names; see the module docstring)."""

    frames: int
    noise_levels: float
    edge_width_px: float
    laplacian_var: float
    exposure_step_median: float
    exposure_step_p95: float
    exposure_steps_over_5pct: float
    white_balance_std: float
    vignetting_ratio: float


def grey(rgb: np.ndarray) -> np.ndarray:
    """HxWx3 uint8 RGB -> HxW float32 luma (Rec. 601) in 8-bit levels."""
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32) if rgb.dtype == np.uint8 else \
        (rgb @ np.array([0.299, 0.587, 0.114], np.float32)).astype(np.float32)


def noise_sigma(image: np.ndarray) -> float:
    """Noise standard deviation (levels) of an HxW float image from its flattest quarter."""
    image = np.asarray(image, np.float32)
    residual = cv2.filter2D(image, -1, _NOISE_KERNEL, borderType=cv2.BORDER_REFLECT)[2:-2, 2:-2]
    smooth = cv2.GaussianBlur(image, (0, 0), 2.0)
    gradient = np.hypot(cv2.Sobel(smooth, cv2.CV_32F, 1, 0), cv2.Sobel(smooth, cv2.CV_32F, 0, 1))[2:-2, 2:-2]
    # clipped pixels have no noise: keep to mid-tones
    usable = (image[2:-2, 2:-2] > 8) & (image[2:-2, 2:-2] < 247)
    flat = usable & (gradient <= np.quantile(gradient[usable], 0.25))
    # the mean absolute residual (Immerkaer's estimator), not its median: 8-bit residuals are integers, and
    # their median is too coarse at the fractions of a level that compressed frames hold
    return float(np.sqrt(np.pi / 2) * np.abs(residual[flat]).mean() / 6.0)


def edge_width(image: np.ndarray, edges: int = 300) -> float:
    """Median 10-90 % rise width (pixels) across the `edges` strongest, mutually distant edge points of an HxW
    float image (NaN when it has no edges)."""
    image = np.asarray(image, np.float32)
    gx, gy = cv2.Sobel(image, cv2.CV_32F, 1, 0), cv2.Sobel(image, cv2.CV_32F, 0, 1)
    magnitude = np.hypot(gx, gy)
    h, w = image.shape
    magnitude[:8], magnitude[-8:], magnitude[:, :8], magnitude[:, -8:] = 0, 0, 0, 0
    # one point per 16x16 cell at most: the strongest there (keeps edges spread, not all on one contour)
    cell = 16
    hc, wc = h // cell, w // cell
    blocks = magnitude[:hc * cell, :wc * cell].reshape(hc, cell, wc, cell).transpose(0, 2, 1, 3).reshape(hc, wc, -1)
    best = blocks.argmax(axis=2)
    strength = blocks.max(axis=2).ravel()
    rows = (np.arange(hc)[:, None] * cell + best // cell).ravel()
    cols = (np.arange(wc)[None, :] * cell + best % cell).ravel()
    keep = np.argsort(-strength)[:edges]
    keep = keep[strength[keep] > 40.0]  # a real edge: > ~10 levels of step
    if len(keep) == 0:
        return float("nan")
    rows, cols = rows[keep], cols[keep]
    nx, ny = gx[rows, cols], gy[rows, cols]
    norm = np.hypot(nx, ny)
    nx, ny = nx / norm, ny / norm
    map_x = (cols[:, None] + nx[:, None] * _EDGE_SAMPLES).astype(np.float32)
    map_y = (rows[:, None] + ny[:, None] * _EDGE_SAMPLES).astype(np.float32)
    profiles = cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    lo, hi = profiles[:, :4].mean(axis=1), profiles[:, -4:].mean(axis=1)
    step = hi - lo
    valid = step > 10.0
    rising = (profiles[valid] - lo[valid, None]) / step[valid, None]
    # first crossings of 10 % and 90 % (profiles run dark to bright along the gradient)
    spacing = float(_EDGE_SAMPLES[1] - _EDGE_SAMPLES[0])
    widths = ((rising >= 0.9).argmax(axis=1) - (rising >= 0.1).argmax(axis=1)) * spacing
    return float(np.median(widths)) if len(widths) else float("nan")


def measure(frames: Iterable[np.ndarray]) -> Photometry:
    """Photometry of a run of consecutive HxWx3 uint8 RGB frames (at least 2)."""
    noise, widths, laplacian, brightness, ratios = [], [], [], [], []
    mean_image = None
    count = 0
    for rgb in frames:
        image = grey(rgb)
        noise.append(noise_sigma(image))
        widths.append(edge_width(image))
        laplacian.append(float(cv2.Laplacian(image, cv2.CV_32F).var()))
        brightness.append(float(image.mean()))
        mean_rgb = rgb.reshape(-1, 3).astype(np.float64).mean(axis=0) + 1.0
        ratios.append([np.log(mean_rgb[0] / mean_rgb[1]), np.log(mean_rgb[2] / mean_rgb[1])])
        mean_image = image.astype(np.float64) if mean_image is None else mean_image + image
        count += 1
    steps = np.abs(np.diff(np.log(np.maximum(brightness, 1.0))))
    mean_image /= count
    h, w = mean_image.shape
    v, u = np.mgrid[0:h, 0:w]
    radius = np.hypot(u - (w - 1) / 2, v - (h - 1) / 2) / np.hypot(w / 2, h / 2)
    return Photometry(
        frames=count, noise_levels=float(np.median(noise)), edge_width_px=float(np.nanmedian(widths)),
        laplacian_var=float(np.median(laplacian)), exposure_step_median=float(np.median(steps)),
        exposure_step_p95=float(np.quantile(steps, 0.95)), exposure_steps_over_5pct=float(np.mean(steps > 0.05)),
        white_balance_std=float(np.std(np.asarray(ratios), axis=0).mean()),
        vignetting_ratio=float(mean_image[radius > 0.9].mean() / mean_image[radius < 0.3].mean()))


def read_folder(folder: Path, limit: int | None = None) -> list[np.ndarray]:
    """The first `limit` JPEG/PNG frames of `folder` in natural name order, as HxWx3 uint8 RGB."""
    from dy3dgs.data.images import IMAGE_SUFFIXES, natural_key, read_rgb_image

    paths = sorted((p for p in Path(folder).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES),
                   key=lambda p: natural_key(p.name))[:limit]
    return [read_rgb_image(p) for p in paths]


def _generated(preset: str, frames: int, seed: int, **knobs) -> list[np.ndarray]:
    from dy3dgs.data.synthetic.presets import resolve
    from dy3dgs.data.synthetic.recording import Recording

    recording = Recording(resolve(preset, frames=frames, **knobs), "tum", frames, seed)
    return [recording.frame(i).rgb for i in range(frames)]


def _row(name: str, p: Photometry) -> str:
    return (f"| {name} | {p.frames} | {p.noise_levels:.2f} | {p.edge_width_px:.2f} | {p.laplacian_var:.0f} | "
            f"{p.exposure_step_median:.4f} | {p.exposure_step_p95:.4f} | {100 * p.exposure_steps_over_5pct:.1f} | "
            f"{p.white_balance_std:.4f} | {p.vignetting_ratio:.3f} |")


HEADER = ("| frames | n | noise (levels) | edge width (px) | var(Laplacian) | exposure step median | "
          "exposure step p95 | pairs > 5 % (%) | white balance std | vignetting (ring/centre) |\n"
          "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
PANEL = (320, 240)


def _panels(frames: list[np.ndarray], label: str) -> np.ndarray:
    """One contact-sheet row: three frames at half size, then a 2x zoom of the middle frame's centre (noise,
    blur and compression show at pixel scale)."""
    picks = [frames[0], frames[len(frames) // 2], frames[-1]]
    panels = [cv2.resize(f, PANEL, interpolation=cv2.INTER_AREA) for f in picks]
    h, w = picks[1].shape[:2]
    crop = picks[1][h // 2 - PANEL[1] // 4:h // 2 + PANEL[1] // 4, w // 2 - PANEL[0] // 4:w // 2 + PANEL[0] // 4]
    panels.append(cv2.resize(crop, PANEL, interpolation=cv2.INTER_NEAREST))
    row = np.concatenate(panels, axis=1)
    (width, height), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)
    cv2.rectangle(row, (0, 0), (width + 12, height + 12), (0, 0, 0), cv2.FILLED)
    cv2.putText(row, label, (6, height + 6), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return np.pad(row, ((0, 4), (0, 0), (0, 0)), constant_values=255)


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--real", type=Path, default=Path(__file__).resolve().parents[3].parent / "shared" / "data"
                        / "real", help="the shared real-data folder")
    parser.add_argument("--frames", type=int, default=90, help="consecutive frames per run (real clip and generated)")
    parser.add_argument("--seed", type=int, default=0, help="generator seed")
    parser.add_argument("--sheet", type=Path, default=Path("results/synthetic/camera_faults_contact_sheet.png"),
                        help="contact sheet of real and generated frames side by side")
    args = parser.parse_args(argv)
    rows, sheet = [], []
    m3dgr = args.real / "m3dgr_dynamic01" / "rgb"
    if m3dgr.is_dir():
        frames = read_folder(m3dgr)
        rows.append(_row(f"real: M3DGR Dynamic01 (RealSense JPEG), frames 0-{args.frames - 1}",
                         measure(frames[:args.frames])))
        rows.append(_row("real: M3DGR Dynamic01, all 600", measure(frames)))
        sheet.append(_panels(frames[200:200 + args.frames],
                             f"real: M3DGR Dynamic01 (RealSense), frames 200-{199 + args.frames}"))
    tum = [p for p in (args.real / "tum_fr3_walking" / "rgb", args.real / "tum_frame") if p.is_dir()]
    tum_frames = [f for folder in tum for f in read_folder(folder)]
    if len(tum_frames) >= 2:
        # seconds apart, not consecutive: their exposure columns say nothing
        rows.append(_row(f"real: TUM fr3 walking (Kinect v1 PNG), {len(tum_frames)} single frames",
                         measure(tum_frames)))
        sheet.append(_panels(tum_frames[:3], "real: TUM fr3 walking (Kinect v1)"))
    for preset in ("walking", "static"):
        for faults in (True, False):
            frames = _generated(preset, args.frames, args.seed, camera_faults=faults)
            name = f"generated: {preset}, camera_faults={str(faults).lower()}"
            rows.append(_row(name, measure(frames)))
            if preset == "walking" or faults:
                sheet.append(_panels(frames, name))
    table = HEADER + "\n" + "\n".join(rows)
    print(table)
    if args.sheet:
        args.sheet.parent.mkdir(parents=True, exist_ok=True)
        image = np.concatenate(sheet, axis=0)
        if not cv2.imwrite(str(args.sheet), image[..., ::-1], [cv2.IMWRITE_PNG_COMPRESSION, 9]):
            raise OSError(f"could not write {args.sheet}")
    return table


if __name__ == "__main__":
    main()
