"""results/mapping/README.md from README.template.md and the generated files of this folder.

Each placeholder of the template (a line holding only its NAME) becomes a table read from the JSON or Markdown
files the experiment scripts wrote, so no figure in the README is typed by hand:

  GHOSTING_TABLE  ghosting*.json                (make_ghosting.py)
  TUNING_NOTE     tuning.md                     (make_tuning.py)
  FULL_TABLE      full_runs_tuning*.json, full_runs_low.json, full_runs.json, full_runs_rgbd.json   (make_full_runs.py)
  RASTER_NOTE     rasterizer_isa.json, bench_mapping*.json, full_runs*.json speed entries
  KEEP_UP_TABLE   keep_up.md                    (make_keep_up.py)

Run from the repository root:  python results/mapping/make_readme.py
"""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent


def load(name: str):
    path = HERE / name
    return json.loads(path.read_text()) if path.exists() else None


def ghosting_table() -> str:
    lines = ["| preset | PSNR static held-out, paper | uniform | gain | SSIM held-out, paper / uniform | PSNR "
             "keyframes, paper | Gaussians, paper / uniform | ms per keyframe, paper (load) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for preset, name in (("walking", "ghosting"), ("balloon", "ghosting_balloon"), ("box", "ghosting_box")):
        r = load(f"{name}.json")
        if r is None:
            lines.append(f"| {preset} | not measured | | | | | | |")
            continue
        p, u = r["results"]["paper"], r["results"]["uniform"]
        load_avg = r.get("load_average_1min")
        lines.append(f"| {preset} (`{name}.png`) | {p['psnr_static_held_out']:.2f} dB | "
                     f"{u['psnr_static_held_out']:.2f} dB | {r['psnr_gain_db_held_out']:+.2f} dB | "
                     f"{p['ssim_static_held_out']:.3f} / {u['ssim_static_held_out']:.3f} | "
                     f"{p['psnr_static_keyframes']:.2f} dB | {p['gaussians']} / {u['gaussians']} | "
                     f"{p['mapping_ms_per_kf']:.0f}{f' ({load_avg:.1f})' if load_avg else ''} |")
    return "\n".join(lines)


def tuning_note() -> str:
    path = HERE / "tuning.md"
    if not path.exists():
        return "(tuning.md was not written: make_tuning.py did not finish in the session)"
    return "\n".join(path.read_text().splitlines()[2:])


def full_table() -> str:
    parts = []
    for name, label in (("full_runs_tuning_low", "before: `mapping=low` (the former default), same tree"),
                        ("full_runs_tuning", "320x240 defaults without the hole fill"),
                        ("full_runs_tuning_fill", "current default (with `fill_holes_at_finish`)"),
                        ("full_runs_low", "before: `mapping=low` (the former default) on the reported seeds 0-2, loss=paper (at e5ca621, the tracker of session 24; 2026-12-25, one run at a time)"),
                        ("full_runs", "current default on the reported seeds 0-2 (at 7439222: session 25's first-keyframe mask and carve, the tracker of session 24; 2026-12-25, one run at a time)"),
                        ("full_runs_rgbd", "RGB-D (`depth=sensor`) on the reported seeds 0-2 (at 7439222; 2026-12-25, one run at a time)")):
        r = load(f"{name}.json")
        if r is None:
            parts.append(f"{label}: not measured")
            continue
        lines = [f"**{label}** (`{name}.md`)", "",
                 "| scene | loss | PSNR static held-out | SSIM held-out | PSNR static keyframes | ATE (cm) | "
                 "mapping ms/kf | optimised / keyframes | Gaussians |",
                 "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for row in r["rows"]:
            m = row["metrics"]
            lines.append(f"| {row['scene']} s{row['seed']} | {row['loss']} | {m['psnr_static_heldout']:.2f} dB | "
                         f"{m['ssim_static_heldout']:.3f} | {m['psnr_static']:.2f} dB | "
                         f"{100 * m['ate_rmse_m']:.2f} | {m['mapping_ms_per_kf']:.0f} | "
                         f"{m['optimised_keyframes']} / {m['keyframes']} | {m['gaussians']} |")
        for key, gain in r.get("gains", {}).items():
            lines.append(f"\npaper - uniform, {key}: {gain['psnr_gain_db_heldout']:+.2f} dB held-out")
        lines += _scene_means(r["rows"])
        parts.append("\n".join(lines))
    return "\n\n".join(parts)


def _scene_means(rows: list[dict]) -> list[str]:
    """Lines of the per-scene means over generator seeds (held-out static PSNR per loss, and paper - uniform),
    where a scene was run on more than one seed; nothing otherwise."""
    by: dict[tuple[str, str], list[float]] = {}
    for row in rows:
        by.setdefault((row["scene"], row["loss"]), []).append(row["metrics"]["psnr_static_heldout"])
    scenes = [scene for scene in dict.fromkeys(s for s, _ in by) if len(by.get((scene, "paper"), [])) > 1]
    if not scenes:
        return []
    out = ["", "| scene (mean over seeds) | seeds | PSNR held-out, paper | uniform | paper - uniform |",
           "| --- | --- | --- | --- | --- |"]
    for scene in scenes:
        paper, uniform = by[(scene, "paper")], by.get((scene, "uniform"), [])
        mean_p = sum(paper) / len(paper)
        if not uniform:  # a paper-only configuration (e.g. mapping=low, the former default)
            out.append(f"| {scene} | {len(paper)} | {mean_p:.2f} dB | - | - |")
            continue
        mean_u = sum(uniform) / len(uniform)
        out.append(f"| {scene} | {len(paper)} | {mean_p:.2f} dB | {mean_u:.2f} dB | {mean_p - mean_u:+.2f} dB |")
    return out


def keep_up_table() -> str:
    path = HERE / "keep_up.md"
    if not path.exists():
        return "(keep_up.md was not written: run make_keep_up.py, see its docstring)"
    return "\n".join(path.read_text().splitlines()[2:]).strip()


def raster_note() -> str:
    lines = []
    isa = load("rasterizer_isa.json")
    if isa:
        m = isa["ms_per_step_median"]
        lines.append(f"- Rasterizer against itself (`rasterizer_isa.json`, `python results/mapping/"
                     f"make_rasterizer_isa.py`): forward + backward of a mapping step (320x240, 20k Gaussians, 2 "
                     f"cameras) {m['baseline']:.0f} ms with the portable build, {m['avx2']:.0f} ms with AVX2: "
                     f"{isa['speedup_avx2_over_baseline']:.2f}x, max image difference "
                     f"{isa['max_abs_image_difference']:.1e} (alternating processes, load "
                     f"{isa['load_average_1min']:.1f}).")
    for name, what in (("rasterizer_rows.json", "whole-row blending in the forward pass"),
                       ("rasterizer_blocks.json", "8-lane blocks over each Gaussian's reach in a tile row, forward "
                                                  "and backward")):
        rows = load(name)
        if not rows:
            continue
        old, new = rows["compared"]
        lines.append(f"- Rasterizer, {what} (`{name}`, `{rows['command']}`): forward "
                     f"{rows['forward_ms_median'][old]:.0f} -> {rows['forward_ms_median'][new]:.0f} ms "
                     f"({rows['speedup_forward']:.2f}x), forward + backward {rows['ms_per_step_median'][old]:.0f} -> "
                     f"{rows['ms_per_step_median'][new]:.0f} ms ({rows['speedup_fwd_bwd']:.2f}x) on 320x240, 20k "
                     f"Gaussians, 2 cameras; max image difference {rows['max_abs_image_difference']:.1e} "
                     f"(alternating processes, load {rows['load_average_1min']:.1f}).")
    default, low = load("bench_mapping.json"), load("bench_mapping_low.json")
    if default and low and default.get("preset") == "default":
        lines.append(f"- Mapping per keyframe, sync, mapper alone (`bench_mapping*.json`, `python -m pytest -q "
                     f"benchmarks/bench_mapping.py --benchmark-enable -s`): default {default['mapping_ms_per_kf_median']:.0f} "
                     f"ms ({default['gaussians']} Gaussians), `mapping=low` {low['mapping_ms_per_kf_median']:.0f} ms "
                     f"({low['gaussians']}) in the same session: default / low = "
                     f"{default['mapping_ms_per_kf_median'] / low['mapping_ms_per_kf_median']:.2f} (load "
                     f"{default['load_average_1min']:.1f} / {low['load_average_1min']:.1f}); target <= 430 ms.")
    for name in ("full_runs_tuning", "full_runs_tuning_fill", "full_runs"):
        r = load(f"{name}.json")
        for key, s in (r or {}).get("speed", {}).items():
            lines.append(f"- End-to-end FPS ({name}.json, {key}): {s['fps_end_to_end_mapping']:.2f} with mapping, "
                         f"{s['fps_end_to_end_tracking_only']:.2f} with `mapping.enabled=false` run just after: "
                         f"ratio {s['ratio']:.2f} (target >= 0.8); within the mapped run end-to-end / tracking FPS "
                         f"{s['ratio_within_run']:.2f}.")
    return "\n".join(lines) if lines else "(no speed files written)"


def main() -> None:
    template = (HERE / "README.template.md").read_text()
    fill = {"GHOSTING_TABLE": ghosting_table, "TUNING_NOTE": tuning_note, "FULL_TABLE": full_table,
            "RASTER_NOTE": raster_note, "KEEP_UP_TABLE": keep_up_table}
    out = []
    for line in template.splitlines():
        out.append(fill[line.strip()]() if line.strip() in fill else line)
    text = "\n".join(out) + "\n"
    text = text.replace("(README.template.md", "(README.template.md")
    (HERE / "README.md").write_text(
        "<!-- written by python results/mapping/make_readme.py from README.template.md; edit the template -->\n"
        + text)
    print(text)


if __name__ == "__main__":
    main()
