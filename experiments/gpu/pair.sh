#!/usr/bin/env bash
# Several training runs side by side on ONE GPU, one process each (a one-change comparison in one
# device call): each process gets an equal share of the GPU's memory, and the runs share its time.
#   ROBOT=g1 TRAIN_MIN=7 RUNS="g1_noclip:env.rewards.only_positive_total=false g1_clip:" bash experiments/gpu/pair.sh
# TRAIN_ARGS: extra train arguments (a CPU dry run: SETUP=0 TRAIN_ARGS="--preset smoke --iterations 2" CHUNK=1).
# RUNS: NAME:SETTINGS entries, SETTINGS comma-separated --set items (empty: the defaults); a run dir
# left on the warm machine is resumed. COMMON_SET: --set items of every run (space-separated).
# NAME=SRC@ITER:SETTINGS forks run SRC at its checkpoint ITER (train --init-from), SRC restored first
# from results/ROBOT/SRC (experiments keep --resumable) on a fresh machine:
#   RUNS="g1_cap_f1430=g1_swaq_s0@1430:ppo.max_action_std=1.0 g1_s0:" (g1_s0: a plain run beside it)
# What comes back under $OUT: NAME.train.log, and results.tar.partNN (<= 15 MB each): every run's config.json,
# metrics.jsonl, plots, log and LATEST checkpoint (restore here: cat DIR/results.tar.part* | tar x -C runs;
# a later call carries runs/NAME back and resumes it). NAME.config.json and NAME.metrics.jsonl, copied as
# they grow, stay only when the call is cut short before the end.
set -u
mkdir -p runs
if [ "${SETUP:-1}" = 1 ]; then source experiments/gpu/setup.sh || exit 1; fi  # SETUP=0: this machine's python (a dry run)
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee runs/gpu.txt
ROBOT=${ROBOT:-g1}
read -r -d "" -a entries <<< "${RUNS:?RUNS=\"NAME:SET,SET NAME2:...\"}"  # entries may stand on several lines
n=${#entries[@]}
export XLA_PYTHON_CLIENT_MEM_FRACTION=$(python3 -c "print(round(0.9 / $n, 3))")
quiet() { grep --line-buffered -v -E '^Failed to import (mujoco_)?warp:'; }
names=(); pids=()
for e in "${entries[@]}"; do
  name=${e%%:*}; sets=${e#*:}; src=""
  if [[ $name == *=* ]]; then src=${name#*=}; name=${name%%=*}; fi
  names+=("$name")
  start=""; [ -d "runs/$name/checkpoints" ] && start="--resume"
  if [ -z "$start" ] && [ -n "$src" ]; then
    if [ ! -d "runs/${src%@*}/checkpoints" ] && [ -f "results/$ROBOT/${src%@*}/resume.tar.xz" ]; then
      python3 -m swaqjax.experiments restore --kept "results/$ROBOT/${src%@*}" --runs-dir runs 2>&1 | quiet
    fi
    start="--init-from runs/$src"
  fi
  ( python3 -m swaqjax.train --robot "$ROBOT" --run "$name" $start --time-limit-min "${TRAIN_MIN:-7}" ${TRAIN_ARGS:-} \
      --set chunk=${CHUNK:-10} checkpoint_every=50 ${COMMON_SET:-} ${sets//,/ } 2>&1 | quiet | tee -a "runs/$name.train.log" > "$OUT/$name.train.log" ) &
  pids+=($!)
done
( while sleep 10; do for name in "${names[@]}"; do cp "runs/$name/metrics.jsonl" "$OUT/$name.metrics.jsonl" 2>/dev/null
    cp "runs/$name/config.json" "$OUT/$name.config.json" 2>/dev/null; done; done ) &
copier=$!
wait "${pids[@]}"
kill $copier 2>/dev/null
files=""
for name in "${names[@]}"; do
  rm -f "$OUT/$name.metrics.jsonl" "$OUT/$name.config.json"  # in the tar below (the device returns <= 8 files)
  latest=$(ls "runs/$name/checkpoints" 2>/dev/null | grep -E '^[0-9]+$' | sort -n | tail -1)
  files="$files $(cd runs && ls -d "$name"/*.json "$name"/*.jsonl "$name"/*.png "$name".train.log 2>/dev/null | tr '\n' ' ')"
  [ -n "$latest" ] && files="$files $name/checkpoints/$latest"
done
tar cf - -C runs gpu.txt $files | split -b 15m -d - "$OUT/results.tar.part"
ls -la "$OUT"
