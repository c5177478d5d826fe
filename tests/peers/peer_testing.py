"""Helpers the peer tests share: a fake `dso_dataset` (a shell script that reads DSO's input folder and writes
result files as DSO does), and the real program's location when it is built."""

from __future__ import annotations

import os
import stat
from pathlib import Path

#: frames of the generated box sequence the peer tests share (generated once per session, in the test cache)
FRAMES = 24

# Reads `files=DIR calib=FILE` like dso_dataset, checks calib.txt's four lines and that DIR holds as many images
# as times.txt has lines, then writes result_all.txt (frames from the 6th on: DSO needs a few to initialise,
# timestamps printed to 15 significant digits as DSO's setprecision(15), camera on a curve: x = 1 cm per
# frame, y and z bending away)
# and result.txt (every 5th of those). FAKE_DSO=crash|hang|noresult|lost|reset changes what it does.
FAKE_DSO = r"""#!/usr/bin/env bash
set -eu
for arg in "$@"; do
  case "$arg" in files=*) FILES=${arg#files=} ;; calib=*) CALIB=${arg#calib=} ;; esac
done
TIMES="$(dirname "$FILES")/times.txt"
[ "$(sed -n 1p "$CALIB" | cut -d' ' -f1)" = Pinhole ] || { echo "bad calib" >&2; exit 4; }
[ "$(sed -n 3p "$CALIB")" = none ] || { echo "bad calib" >&2; exit 4; }
[ "$(ls "$FILES" | wc -l)" = "$(wc -l < "$TIMES")" ] || { echo "images and times differ" >&2; exit 5; }
echo "$@" > args_seen.txt
case "${FAKE_DSO:-}" in
  crash) echo "Segmentation fault"; exit 3 ;;
  hang) sleep 60 ;;
  noresult) exit 0 ;;
  reset) echo "RESETTING!"; echo "RESETTING!" ;;
esac
LAST=1000000
[ "${FAKE_DSO:-}" = lost ] && LAST=12
POSE='printf "%.15g %.6f %.6f %.6f 0 0 0 1\n", $2, 0.01 * $1, 0.0005 * $1 * $1, 0.02 * sin($1 / 3)'
awk -v last="$LAST" "\$1 >= 5 && \$1 <= last { $POSE }" "$TIMES" > result_all.txt
awk -v last="$LAST" "\$1 >= 5 && \$1 <= last && \$1 % 5 == 0 { $POSE }" "$TIMES" > result.txt
[ "${FAKE_DSO:-}" = lost ] && echo "LOST!!"
exit 0
"""


def write_fake_dso(folder: Path) -> Path:
    """Write the fake dso_dataset into `folder` (executable) and return its path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "dso_dataset"
    path.write_text(FAKE_DSO)
    path.chmod(path.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return path


def real_dso() -> Path | None:
    """The built dso_dataset: $DY3DGS_DSO, else the `make dso` location under ~/.cache/dy3dgs (the test session's
    own cache is hermetic, so the user's build location is looked up directly); None when neither exists."""
    candidates = [os.environ.get("DY3DGS_DSO"), Path.home() / ".cache" / "dy3dgs" / "dso" / "build" / "bin" / "dso_dataset"]
    for candidate in candidates:
        if candidate and Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return Path(candidate)
    return None


def box_sequence(frames: int = FRAMES):
    """The generated box sequence (`seq=synth_box`, TUM layout) read by its reader: a TumSequence."""
    from dy3dgs import registry
    from repo_testing import compose_config

    return registry.build("dataset", compose_config(["seq=synth_box", f"seq.frames={frames}"]).seq)
