#!/usr/bin/env bash
# End-to-end FPS with the map against tracking only, timed fairly: for each scene and seed the mapped run (default
# mapping, loss=paper, figures off) and then at once the same run with mapping.enabled=false, so the machine's
# drift between batches does not enter the ratio (results/mapping/README.md, "With the compiled tracker").
#
#   scripts/keep_up_interleaved.sh OUT SEEDS [key=value ...]   e.g. scripts/keep_up_interleaved.sh records/rep "0 1 2"
#   python results/mapping/make_keep_up.py --off OUT_off "LABEL=OUT_map" --name NAME
#
# OUT_map / OUT_off are the two records folders; PYTHON picks the interpreter, SCENES the scenes (default walking
# balloon box). One run at a time: nothing else should run beside it.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 OUT SEEDS [key=value ...]" >&2; exit 2; }
out=$1; seeds=$2; shift 2
root=$(cd "$(dirname "$0")/.." && pwd)
python=${PYTHON:-python}
cd "$root"
for scene in ${SCENES:-walking balloon box}; do for seed in $seeds; do
  for kind in map off; do
    extra=(); [ "$kind" = off ] && extra=(mapping.enabled=false)
    "$python" bench.py +experiment=full_runs "seq=synth_$scene" "seq.seed=$seed" loss=paper save_figures=false \
      "${extra[@]}" "records_dir=${out}_$kind" "hydra.run.dir=outputs/keep_up_interleaved/${kind}_${scene}_$seed" "$@" \
      2>&1 | tail -n1
  done
done; done
