#!/usr/bin/env bash
# One device call of the SWAQ proof on ROBOT (go1 by default, or g1): train (time-boxed, resuming a
# run left on the machine), evaluate, optionally benchmark, and pack what comes back under $OUT (<= 8 files):
#   results.tar (logs, metrics, config, eval.json, plots, bench JSON) and run.tar.partNN (checkpoint).
#   TRAIN_MIN=7 EVAL=1 BENCH=0 bash experiments/gpu/proof.sh
# A run kept resumable in results/ROBOT/RUN (experiments keep --resumable) is restored first on a fresh machine.
#   BENCH=1 BENCH_ARGS='--reps 2 --no-split' ...   (extra bench arguments)
#   RUN=go1_s24 TRAIN_SET='env.physics.solver_iterations=2 env.physics.ls_iterations=4' TRAIN_MIN=8 ...
#                                                   (extra --set of a new run; a resumed run keeps its config)
set -u
mkdir -p runs/bench
source experiments/gpu/setup.sh || exit 1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee runs/gpu.txt
ROBOT=${ROBOT:-go1}
RUN=${RUN:-${ROBOT}_swaq_gpu}
# drop only MJX's notice that the optional Warp backend is absent (other import errors must show)
quiet() { grep -v -E '^Failed to import (mujoco_)?warp:'; }

# a call cut short by its time limit still brings back the live log and metrics (copied to $OUT as they grow)
( while sleep 10; do cp "runs/$RUN/metrics.jsonl" "$OUT/metrics.jsonl" 2>/dev/null; done ) &
copier=$!
if [ ! -d "runs/$RUN/checkpoints" ] && [ -f "results/$ROBOT/$RUN/resume.tar.xz" ]; then
  # a fresh machine: the run kept in the repository (experiments keep --resumable) goes on from there
  python3 -m swaqjax.experiments restore --kept "results/$ROBOT/$RUN" --runs-dir runs 2>&1 | quiet | tee "$OUT/restore.log"
fi
if [ "${TRAIN_MIN:-0}" != "0" ]; then
  resume=""; [ -d "runs/$RUN/checkpoints" ] && resume="--resume"
  python3 -m swaqjax.train --robot "$ROBOT" --run "$RUN" $resume --time-limit-min "$TRAIN_MIN" \
    --set chunk=10 checkpoint_every=50 ${TRAIN_SET:-} 2>&1 | quiet | tee -a "runs/$RUN.train.log" "$OUT/train.log"
fi
if [ "${EVAL:-0}" = "1" ]; then
  timeout "${EVAL_S:-150}" python3 -m swaqjax.eval --run "runs/$RUN" --video "runs/$RUN/${ROBOT}_stairs.mp4" 2>&1 \
    | quiet | tee "runs/$RUN.eval.log" "$OUT/eval.log"
fi
for r in go1 g1; do  # BENCH=1: bench all on the Go1; BENCH_G1=1: on the G1
  flag=BENCH; [ $r = g1 ] && flag=BENCH_G1
  [ "${!flag:-0}" = "1" ] || continue
  timeout "${BENCH_S:-300}" python3 -m swaqjax.bench all --robot $r --num-envs 4096 ${BENCH_ARGS:-} --json runs/bench/all_$r.json 2>&1 \
    | quiet | tee runs/bench/all_$r.log
done
if [ "${BENCH_QUICK:-0}" = "1" ]; then  # ceiling and env of ROBOT at N = 4096, one process each
  for c in ceiling env; do
    timeout "${BENCH_S:-100}" python3 -m swaqjax.bench $c --robot "$ROBOT" --num-envs 4096 --reps 2 \
      --json "runs/bench/${c}_${ROBOT}_4096.json" 2>&1 | quiet | tee "runs/bench/${c}_${ROBOT}_4096.log" "$OUT/bench_${c}.log"
  done
fi
if [ "${BENCH_ENV:-0}" = "1" ]; then
  for r in go1 g1; do
    timeout "${BENCH_S:-300}" python3 -m swaqjax.bench env --robot $r --num-envs 1024 4096 8192 --json runs/bench/env_$r.json 2>&1 \
      | quiet | tee runs/bench/env_$r.log "$OUT/bench_env_$r.log"  # a cut-short call still returns each N's line
  done
fi
files=$(cd runs && ls -d gpu.txt "$RUN"/*.json "$RUN"/*.jsonl "$RUN"/*.png "$RUN"/*.mp4 "$RUN".*.log bench 2>/dev/null)
tar cf "$OUT/results.tar" -C runs $files
[ -d "runs/$RUN/checkpoints" ] && [ "${PACK:-1}" = "1" ] && bash experiments/gpu/pack_run.sh "runs/$RUN" >/dev/null
kill $copier 2>/dev/null; cp "runs/$RUN/metrics.jsonl" "$OUT/metrics.jsonl" 2>/dev/null
ls -la "$OUT"
