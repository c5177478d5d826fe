"""Regenerate the example output lines the README quotes, over generator seeds, with their spread.

    python -m dy3dgs.report.readme_examples [--seeds 0 1 2] [--out results/readme_examples.md]

Runs each README example exactly as a user would type it (`python bench.py ...`, plus `seq.seed=S`), in a scratch
folder with its own records folder (so the runs do not join any table), collects the printed summary lines, and
writes them with the mean and the spread (min-max) of ATE and FPS over the seeds, and the machine they came from.
ATE depends on the seed (monocular results swing from one generated sequence to the next); FPS on the machine and
on what else runs on it: the README quotes this file, never a single run.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path

from dy3dgs.report.records import provenance, write_text_atomic

REPO = Path(__file__).resolve().parents[2]
SUMMARY = re.compile(r"ATE RMSE (?P<ate>[0-9.]+) cm .*\| tracking (?P<fps>[0-9.]+) FPS \| end-to-end "
                     r"(?P<e2e>[0-9.]+) FPS")


def examples(scratch: Path) -> list[tuple[str, list[str], list[list[str]]]]:
    """(title, the README's command words, set-up commands to run first) of every example; `{seed}` and
    `{scratch}` are filled in per run."""
    bonn_root = str(scratch / "data-{seed}")
    return [
        ("The main job (the embedded default: synth_walking, 150 frames, mapping on)", [], []),
        ("A Bonn stand-in (`seq=bonn_balloon2` on a 60-frame generated sequence in Bonn's layout)",
         ["mask=fused", "seq=bonn_balloon2", f"data_root={bonn_root}"],
         [[sys.executable, "-m", "dy3dgs.cli", "synth", "balloon", "--layout", "bonn", "--frames", "60",
           "--seed", "{seed}", "--out", bonn_root, "--name", "rgbd_bonn_balloon2"]]),
    ]


def _fill(words: list[str], seed: int, scratch: Path) -> list[str]:
    return [w.replace("{seed}", str(seed)).replace("{scratch}", str(scratch)) for w in words]


def run_example(words: list[str], setup: list[list[str]], seed: int, scratch: Path) -> str:
    """Run one example for one generator seed -> its summary line (the last line bench.py prints)."""
    for command in setup:
        subprocess.run(_fill(command, seed, scratch), check=True, cwd=REPO, capture_output=True, text=True)
    seed_words = [] if any(w.startswith("seq=bonn") for w in words) else [f"seq.seed={seed}"]
    command = [sys.executable, "bench.py", *_fill(words, seed, scratch), *seed_words,
               f"hydra.run.dir={scratch / f'run-{len(os.listdir(scratch))}'}",
               f"records_dir={scratch / 'records'}"]
    done = subprocess.run(command, cwd=REPO, capture_output=True, text=True)
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    if done.returncode != 0 or not lines:
        return f"(failed: exit {done.returncode}: {(done.stderr or '').strip().splitlines()[-1:]})"
    return lines[-1]


def _spread(values: list[float]) -> str:
    if not values:
        return "n/a"
    return f"{sum(values) / len(values):.2f} (min {min(values):.2f}, max {max(values):.2f}, {len(values)} runs)"


def render(results: list[tuple[str, str, list[tuple[int, str]]]]) -> str:
    prov = provenance()
    out = ["# The README's example lines, regenerated",
           "",
           "`python -m dy3dgs.report.readme_examples` ran each example once per generator seed "
           f"({datetime.now(timezone.utc):%Y-%m-%d}, commit {prov.get('git_commit')}, "
           f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, other work on the machine "
           "not controlled: FPS is a hint, ATE is the seed's).", ""]
    for title, command, lines in results:
        ates = [float(m["ate"]) for _, line in lines if (m := SUMMARY.search(line))]
        fps = [float(m["fps"]) for _, line in lines if (m := SUMMARY.search(line))]
        e2e = [float(m["e2e"]) for _, line in lines if (m := SUMMARY.search(line))]
        out += [f"## {title}", "", f"`{command}`", "", "```"]
        out += [f"seed {seed}: {line}" for seed, line in lines]
        out += ["```", "", f"- ATE RMSE (cm, all frames): {_spread(ates)}",
                f"- tracking FPS: {_spread(fps)}", f"- end-to-end FPS: {_spread(e2e)}", ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--out", type=Path, default=REPO / "results" / "readme_examples.md")
    args = parser.parse_args(argv)
    results = []
    with tempfile.TemporaryDirectory(prefix="dy3dgs-readme-") as tmp:
        scratch = Path(tmp)
        for title, words, setup in examples(scratch):
            lines = [(seed, run_example(words, setup, seed, scratch)) for seed in args.seeds]
            shown = " ".join(["python bench.py", *[w.replace(str(scratch), "DIR") for w in words]])
            results.append((title, shown, lines))
    write_text_atomic(args.out, render(results) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
