#!/usr/bin/env bash
# Run the tracker on the tuning seeds (generator seeds 10-13 of the five scenes, 10-11 of the real-handheld-path
# replays; the reported tables use 0-2) with a set of overrides, two runs at a time, one summary line per run.
#
#   scripts/tune_seeds.sh NAME [key=value ...]      -> tuning/NAME/<scene>_<seed>.txt (tuning/ is git-ignored)
#   python scripts/tune_compare.py base NAME ...     -> a markdown table of ATE per run and mean per scene
#
# Runs already summarised are skipped, so an interrupted set resumes. Monocular, mapping off, 300 frames: what
# the peer table runs. TUNE_DIR overrides the output folder, PYTHON the interpreter, TUNE_FRAMES the frame count (150
# renders the same camera path at twice the speed per frame: a faster camera), TUNE_SCENES and TUNE_HANDHELD the scenes
# (default: all five, and the walking, balloon and box replays; TUNE_HANDHELD= for none), TUNE_HANDHELD_SEEDS the
# replays' seeds (default 10 11). TUNE_TUM names real TUM RGB-D camera paths to replay as well (default none; e.g.
# "walk_xyz walk_rpy walk_halfsphere", the fr3 ground truths in ../shared/data/real/tum_fr3_walking/groundtruth/,
# faster and more turning than the handheld path), in TUNE_TUM_SCENES (default walking box static) on TUNE_TUM_SEEDS
# (default 10 11): runs tum_<path>_<scene>_<seed>.
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 NAME [key=value ...]" >&2; exit 2; }
name=$1; shift
root=$(cd "$(dirname "$0")/.." && pwd)
out=${TUNE_DIR:-$root/tuning}/$name
python=${PYTHON:-python}
frames=${TUNE_FRAMES:-300}
mkdir -p "$out"
handheld=../shared/data/real/handheld_trajectory/groundtruth.txt
tum_paths=../shared/data/real/tum_fr3_walking/groundtruth
{
  for scene in ${TUNE_SCENES-walking balloon box static_camera_person static}; do for seed in 10 11 12 13; do
    echo "$scene $seed plain"; done; done
  for scene in ${TUNE_HANDHELD-walking balloon box}; do for seed in ${TUNE_HANDHELD_SEEDS:-10 11}; do echo "$scene $seed handheld"; done; done
  for path in ${TUNE_TUM:-}; do for scene in ${TUNE_TUM_SCENES:-walking box static}; do for seed in ${TUNE_TUM_SEEDS:-10 11}; do
    echo "$scene $seed $path"; done; done; done
} | while read -r scene seed kind; do
  tag=$scene; extra=()
  if [ "$kind" = handheld ]; then tag=hh_$scene; extra=("+seq.knobs.trajectory=$handheld"); fi
  if [ "$kind" != plain ] && [ "$kind" != handheld ]; then
    tag=tum_${kind}_$scene; extra=("+seq.knobs.trajectory=$tum_paths/fr3_$kind.groundtruth.txt"); fi
  file=$out/${tag}_${seed}.txt
  [ -s "$file" ] && continue
  echo "cd '$root' && '$python' bench.py seq=synth_$scene seq.seed=$seed seq.frames=$frames mapping.enabled=false \
save_figures=false ${extra[*]} hydra.run.dir='$out/runs/${tag}_${seed}' records_dir='$out/records' $* \
> '$file.log' 2>&1; tail -n1 '$file.log' > '$file.tmp' && mv '$file.tmp' '$file'"
done | xargs -P 2 -I{} bash -c {}
