#!/usr/bin/env bash
# The paper's run grid (issue 16) on one GPU, one device call: `python -m swaqjax.experiments run`
# time-boxed, then every run this call trained is kept resumable and comes back compact.
#   ROBOT=g1 GRID_MIN=8.3 GRID_ARGS="--methods swaq --seeds 0 1 2" bash experiments/gpu/grid.sh
# GRID_ARGS: `experiments run` arguments beside --robot and --time-limit-min (a CPU dry run:
# SETUP=0 GRID_ARGS="--methods mlp --seeds 0 --preset smoke --iterations 2" OUT=/tmp/o bash experiments/gpu/grid.sh).
# The grid resumes its runs from runs/ (a warm machine) or from results/ROBOT/NAME where they were
# kept resumable (a fresh one: the kept folder travels with the tree), skips finished ones and
# keeps each run it finishes in results/ROBOT/NAME itself.
# What comes back under $OUT (<= 8 files, 63 MiB): grid.log; results.tar.gz.partNN (each trained
# run's config, whole metrics, sessions, plots: what experiments/gpu/evidence.py reads, as from
# pair.sh); kept.tar.partNN: results/ROBOT/NAME of each run this call trained, `experiments keep
# --resumable` (config, cut metrics, the policy, resume.tar.xz: ~11-16 MB for a G1 run, a third
# of a raw checkpoint, whose envs start new episodes on resume), in the order the grid trained them
# while they fit; a run that does not fit stays on the machine (a call within 30 s goes on from
# it) and grid.log says so. Here: `python3 experiments/gpu/evidence.py --calls ... --bench ...`
# unpacks both (kept.tar into results/).
set -u
mkdir -p runs
if [ "${SETUP:-1}" = 1 ]; then source experiments/gpu/setup.sh || exit 1; fi  # SETUP=0: this machine's python
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null | tee runs/gpu.txt
ROBOT=${ROBOT:-g1}
PY=${PYTHON:-python3}
LOG="$OUT/grid.log"
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"  # quiet, send_results
# kept_done DIR RUN_DIR: DIR holds RUN_DIR finished, at its latest checkpoint (no resume pack needed)
kept_done() {
  $PY -c "import json, pathlib, sys
k = json.loads(pathlib.Path(sys.argv[1], 'kept.json').read_text())
ck = [int(p.name) for p in pathlib.Path(sys.argv[2], 'checkpoints').glob('*') if p.name.isdigit()]
sys.exit(0 if k.get('finished') and k.get('checkpoint', -1) >= max(ck, default=-1) else 1)" "$1" "$2" 2>/dev/null
}
marker=$(mktemp -p runs .grid_start.XXXX)
$PY -m swaqjax.experiments run --robot "$ROBOT" --time-limit-min "${GRID_MIN:-8.3}" ${GRID_ARGS:-} 2>&1 | quiet | tee "$LOG"
status=${PIPESTATUS[0]}
# the runs this call trained: those whose sessions record was written after the marker
names=()
for s in runs/"$ROBOT"_*/sessions.jsonl; do
  [ -f "$s" ] && [ "$s" -nt "$marker" ] && names+=("$(basename "$(dirname "$s")")")
done
rm -f "$marker"
echo "[grid.sh] grid exit $status; runs trained this call: ${names[*]:-none}" | tee -a "$LOG"
[ ${#names[@]} = 0 ] && exit "$status"
send_results "${names[@]}"
kept=(); total=0
files_left=$(( 8 - $(ls "$OUT" | wc -l) )); bytes_left=$(( 63 * 1048576 - $(du -sb "$OUT" | cut -f1) ))
for name in "${names[@]}"; do
  dir="results/$ROBOT/$name"
  if kept_done "$dir" "runs/$name"; then
    echo "[grid.sh] $name: finished, kept by the grid" | tee -a "$LOG"
  else
    $PY -m swaqjax.experiments keep --run "runs/$name" --resumable --allow-unfinished 2>&1 | quiet | tail -2 | tee -a "$LOG"
  fi
  [ -f "$dir/resume.tar.xz" ] || kept_done "$dir" "runs/$name" || { echo "[grid.sh] $name: no resume pack kept (see above): it stays on the machine" | tee -a "$LOG"; continue; }
  size=$(du -sb "$dir" | cut -f1)
  if [ $(( (total + size) / (15 * 1048576) + 1 )) -gt "$files_left" ] || [ $(( total + size + 1048576 )) -gt "$bytes_left" ]; then
    echo "[grid.sh] $name: its kept folder ($(( size / 1048576 )) MiB) does not fit what comes back: left on the machine" | tee -a "$LOG"
    continue
  fi
  kept+=("$dir"); total=$(( total + size ))
done
[ ${#kept[@]} -gt 0 ] && tar cf - "${kept[@]}" | split -b 15m -d - "$OUT/kept.tar.part"
ls -la "$OUT"
exit "$status"
