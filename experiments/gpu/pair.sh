#!/usr/bin/env bash
# Several training runs side by side on ONE GPU, one process each (a one-change comparison in one
# device call): each process gets an equal share of the GPU's memory, and the runs share its time.
#   ROBOT=g1 TRAIN_MIN=7 RUNS="g1_noclip:env.rewards.only_positive_total=false g1_clip:" bash experiments/gpu/pair.sh
# TRAIN_ARGS: extra train arguments (a CPU dry run: SETUP=0 TRAIN_ARGS="--preset smoke --iterations 2" CHUNK=1).
# RUNS: NAME:SETTINGS entries, SETTINGS comma-separated --set items (empty: the defaults; a tuple
# value keeps its commas: env.commands.lin_vel_x=0,1,env.commands.lin_vel_y=0,0); a run dir
# left on the warm machine, or kept resumable in results/ROBOT/NAME, is resumed. COMMON_SET: --set
# items of every run (space-separated). A run's SETTINGS may set top-level fields, its method among
# them: RUNS="g1_dwaq_s0:method=dwaq g1_transformer_s0:method=transformer".
# NAME=SRC@ITER:SETTINGS forks run SRC at its checkpoint ITER (train --init-from), SRC restored first
# from results/ROBOT/SRC (experiments keep --resumable) on a fresh machine:
#   RUNS="g1_cap_f1430=g1_swaq_s0@1430:ppo.max_action_std=1.0 g1_s0:" (g1_s0: a plain run beside it)
# What comes back under $OUT: NAME.train.log, results.tar.gz.partNN (every run's config.json, metrics.jsonl,
# plots and log) and NAME.ckpt.tar.partNN (the LATEST checkpoint of each run that fits; CKPT="NAME ..."
# picks which first). Restore here: cat DIR/results.tar.gz.part* | tar xz -C runs; for each NAME:
# cat DIR/NAME.ckpt.tar.part* | tar x -C runs (a later call carries runs/NAME back and resumes it);
# tar xf DIR/jax_cache.tar -C runs (XLA's programs: carry "runs/jax_cache" to skip the compilation).
# NAME.config.json and NAME.metrics.jsonl, copied as they grow, stay only when the call is cut short.
set -u
mkdir -p runs
if [ "${SETUP:-1}" = 1 ]; then source experiments/gpu/setup.sh || exit 1; fi  # SETUP=0: this machine's python (a dry run)
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee runs/gpu.txt
ROBOT=${ROBOT:-g1}
read -r -d "" -a entries <<< "${RUNS:?RUNS=\"NAME:SET,SET NAME2:...\"}"  # entries may stand on several lines
n=${#entries[@]}
export XLA_PYTHON_CLIENT_MEM_FRACTION=$(python3 -c "print(round(0.9 / $n, 3))")
export SWAQJAX_PROCESSES_ON_DEVICE=$n  # recorded in each run's sessions.jsonl: its iteration times are the card's share
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"  # quiet, send_results
# restore_kept NAME: runs/NAME from results/ROBOT/NAME (experiments keep --resumable) unless it is here
restore_kept() {
  if [ ! -d "runs/$1/checkpoints" ] && [ -f "results/$ROBOT/$1/resume.tar.xz" ]; then
    python3 -m swaqjax.experiments restore --kept "results/$ROBOT/$1" --runs-dir runs 2>&1 | quiet
  fi
}
names=(); pids=()
for e in "${entries[@]}"; do
  name=${e%%:*}; sets=${e#*:}; src=""
  if [[ $name == *=* ]]; then src=${name#*=}; name=${name%%=*}; fi
  names+=("$name")
  sets=$(sed -E 's/,([A-Za-z_][A-Za-z0-9_.]*=)/ \1/g' <<< "$sets")  # a comma before KEY= starts an item
  [ -z "$src" ] && restore_kept "$name"
  start=""; [ -d "runs/$name/checkpoints" ] && start="--resume"
  if [ -z "$start" ] && [ -n "$src" ]; then
    restore_kept "${src%@*}"
    start="--init-from runs/$src"
  fi
  ( python3 -m swaqjax.train --robot "$ROBOT" --run "$name" $start --time-limit-min "${TRAIN_MIN:-7}" ${TRAIN_ARGS:-} \
      --set chunk=${CHUNK:-10} checkpoint_every=50 ${COMMON_SET:-} $sets 2>&1 | quiet | tee -a "runs/$name.train.log" > "$OUT/$name.train.log" ) &
  pids+=($!)
done
( while sleep 10; do for name in "${names[@]}"; do cp "runs/$name/metrics.jsonl" "$OUT/$name.metrics.jsonl" 2>/dev/null
    cp "runs/$name/config.json" "$OUT/$name.config.json" 2>/dev/null; done; done ) &
copier=$!
wait "${pids[@]}"
kill $copier 2>/dev/null
# What comes back is bounded (at most 8 files, 16 MiB each, 64 MiB together): first every run's small
# files (config, metrics, plots, logs) gzipped in results.tar.gz.partNN, then the latest checkpoint of
# each run in the order of CKPT (default: RUNS' order) while the bound allows; a checkpoint that does
# not fit stays on the machine (a call within 30 s resumes it there) and the log says so.
for name in "${names[@]}"; do rm -f "$OUT/$name.metrics.jsonl" "$OUT/$name.config.json"; done  # in the tar below
send_results "${names[@]}"
for name in ${CKPT:-${names[@]}}; do
  latest=$(ls "runs/$name/checkpoints" 2>/dev/null | grep -E '^[0-9]+$' | sort -n | tail -1)
  [ -z "$latest" ] && continue
  size=$(du -sb "runs/$name/checkpoints/$latest" | cut -f1)
  nfiles=$(ls "$OUT" | wc -l); used=$(du -sb "$OUT" | cut -f1)
  parts=$(( size / (15 * 1048576) + 1 ))
  if [ $(( nfiles + parts )) -gt 8 ] || [ $(( used + size + 1048576 )) -gt $(( 63 * 1048576 )) ]; then
    echo "checkpoint $latest of $name ($(( size / 1048576 )) MiB) does not fit what comes back: left on the machine" | tee -a "$OUT/$name.train.log"
    continue
  fi
  tar cf - -C runs "$name/checkpoints/$latest" | split -b 15m -d - "$OUT/$name.ckpt.tar.part"
done
# Last, XLA's compilation cache (3.2 MiB for the G1's program; a fresh machine compiled it in 49-136 s,
# a warm one loads it in ~15 s) as jax_cache.tar where it fits: unpacked here into runs/ and carried
# as "runs/jax_cache", the next fresh machine of the same GPU kind loads instead of compiling.
cache=${JAX_COMPILATION_CACHE_DIR:-runs/jax_cache}
if [ -d "$cache" ]; then
  size=$(du -sb "$cache" | cut -f1); nfiles=$(ls "$OUT" | wc -l); used=$(du -sb "$OUT" | cut -f1)
  if [ $(( nfiles + 1 )) -le 8 ] && [ "$size" -le $(( 15 * 1048576 )) ] && [ $(( used + size + 1048576 )) -le $(( 63 * 1048576 )) ]; then
    tar cf "$OUT/jax_cache.tar" -C "$(dirname "$cache")" "$(basename "$cache")"
  else
    echo "the compilation cache ($(( size / 1048576 )) MiB) does not fit what comes back: left on the machine"
  fi
fi
ls -la "$OUT"
