#!/usr/bin/env bash
# MJX-Warp on the GPU (issue 13), one device call of < 9 minutes: install warp-lang's wheel with the
# other wheels, then, each part time-boxed and in this order while time is left:
#   bench_g1     python -m swaqjax.bench all --robot g1 --impl jax warp   (ceiling, env, train; N = 4096)
#   parity_g1    experiments/warp_parity.py --robot g1   (same open-loop rollout on both impls, statistics)
#   bench_go1    the same bench for the Go1
#   capacity_g1, capacity_go1   python -m swaqjax.bench capacity --impl warp (contacts/rows per env, top level)
#   parity_go1   the parity for the Go1
#   contacts_g1, contacts_go1 (only when PARTS names them) experiments/warp_contacts.py: Warp's implausible
#                heightfield contacts (metres deep, off the foot) per env-step, N = 1024
#   update_g1, update_go1 (only when PARTS names them) python -m swaqjax.bench update: the update alone under
#                every ppo.recurrence / unroll / hoist / precision variant, checked against the default's params
#   cudnn_check  (only when PARTS names it) experiments/cudnn_check.py: cuDNN's segmented LSTM against the scan
#   train_scan_g1, train_scan_go1 (only when PARTS names them) python -m swaqjax.bench train under the plain
#                scan (the update's default until the twenty-ninth session): against a default train row
#                of the same card (seeds_* has one), what the fused, hoisted, unrolled update buys an iteration
#   feet_g1      (only when PARTS names it) experiments/foot_collision_cost.py (the step and its collision stage),
#                then bench ceiling and bench train of the G1 with its sole capsules and with
#                env.physics.sphere_feet (each capsule two spheres), one after the other on the same card
#   seeds_g1, seeds_go1   (only when PARTS names them) python -m swaqjax.bench train --impl jax warp --seeds 1 3:
#                the aggregate of 3 seeds vmapped in one program against one run, per impl (MJX-JAX only
#                when warp-lang is not on the machine)
# What comes back under $OUT (<= 8 files): warp.log (everything printed, copied as it prints) and one
# JSON per part that ran (bench_all_g1.json, parity_g1.json, ...; a bench cut short keeps its
# finished phases, `complete` false).
#
# Before it, warp-lang must be on the machine, unless PARTS holds only update_*, cudnn_check, train_scan_*, feet_g1 and seeds_*,
# which run on MJX-JAX (PARTS="update_g1 cudnn_check seeds_g1" bash experiments/gpu/warp.sh, carry [".whl"]):
# either unpacked into /tmp/site by
# experiments/gpu/warp_parts.sh (two calls: `stash` carrying [".whl", ".wa"], then `install` carrying
# [".wb"], which may then run this script), or as the wheel joined by ../shared/tools/gpu-warp-chunks
# (four calls; the fourth: cp .wd/* /tmp/w/ && cat /tmp/w/warp.part0* > $WARP_WHEEL && bash experiments/gpu/warp.sh).
# Knobs: PARTS="bench_g1 parity_g1" (a subset, in the order given), LIMIT_S=510 (the whole script's
# budget, install included; each part also has its own cap), N_BENCH=4096, N_PARITY=512, T_PARITY=200, SEEDS="1 3",
# and extra arguments BENCH_ARGS, PARITY_ARGS, CAPACITY_ARGS (e.g. "--preset smoke" for a CPU dry run).
# Warp builds its kernels on first use (101 s for the G1 on an H200, 2026-12-20; the bench JSON's warp_kernels says
# how long, apart from the rates) into runs/warp_cache, which later calls on the same machine reuse,
# as runs/jax_cache holds XLA's programs. On a fresh machine the builds may leave the last parts no
# time (they are then skipped, or cut with their finished phases kept): a second call on the warm
# machine, e.g. PARTS="bench_go1 capacity_g1 capacity_go1 parity_go1", runs them from the caches.
set -u
t0=$(date +%s)
WHL=${WARP_WHEEL:-/tmp/warp_lang-1.18.0-py3-none-manylinux_2_28_x86_64.whl}
PARTS=${PARTS:-bench_g1 parity_g1 bench_go1 capacity_g1 capacity_go1 parity_go1}
needs_warp=0  # update_*, cudnn_check, seeds_*, train_scan_* and feet_* run on MJX-JAX alone: without warp-lang they still run
for p in $PARTS; do case $p in update_*|cudnn_check|seeds_*|train_scan_*|feet_*) ;; *) needs_warp=1 ;; esac; done
if [ -f "$WHL" ]; then have_whl=1
elif PYTHONPATH=/tmp/site python3 -c "import warp" 2>/dev/null; then have_whl=0  # warp_parts.sh install
elif [ "$needs_warp" = 0 ]; then have_whl=none
else echo "error: no $WHL and no warp in /tmp/site, which PARTS=\"$PARTS\" needs: see this script's header"; exit 1; fi
mkdir -p runs/bench
LOG="$OUT/warp.log"
{
  source experiments/gpu/setup.sh || exit 1
  if [ "$have_whl" = 1 ]; then
    python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site "$WHL" \
      || { echo "error: warp-lang wheel install failed"; exit 1; }
  fi
  export WARP_CACHE_PATH=${WARP_CACHE_PATH:-$PWD/runs/warp_cache}
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
  if [ "$have_whl" != none ]; then
    python3 -c "import warp, mujoco.mjx.warp as w; print('warp', warp.__version__, 'MJX-Warp installed:', w.WARP_INSTALLED)"
  else echo "no warp-lang: the parts $PARTS run on MJX-JAX"; fi
} 2>&1 | tee "$LOG"
[ "${PIPESTATUS[0]}" = "0" ] || exit 1
export PYTHONPATH=/tmp/site:$PWD${PYTHONPATH:+:$PYTHONPATH} PYTHONUNBUFFERED=1 MUJOCO_GL=egl
export XLA_FLAGS="${XLA_FLAGS:-} --xla_gpu_triton_gemm_any=True"
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-$PWD/runs/jax_cache}
export WARP_CACHE_PATH=${WARP_CACHE_PATH:-$PWD/runs/warp_cache}
LIMIT_S=${LIMIT_S:-510}
N_BENCH=${N_BENCH:-4096}
BENCH="--num-envs $N_BENCH --steps 50 --iterations 3 --reps 2 --no-split ${BENCH_ARGS:-}"
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"  # quiet

# run NAME MAX_S CMD...: the part's output goes to warp.log; it gets MAX_S seconds or what is left
part() {
  local name=$1 max=$2; shift 2
  local left=$(( LIMIT_S - ($(date +%s) - t0) ))
  if [ "$left" -lt 30 ]; then echo "[warp.sh] $name: skipped, ${left} s left" | tee -a "$LOG"; return; fi
  local lim=$(( max < left ? max : left ))
  echo "[warp.sh] $name: up to ${lim} s (t = $(( $(date +%s) - t0 )) s): $*" | tee -a "$LOG"
  timeout --kill-after=10 "$lim" "$@" 2>&1 | quiet | tee -a "$LOG"
  echo "[warp.sh] $name: exit ${PIPESTATUS[0]} after $(( $(date +%s) - t0 )) s" | tee -a "$LOG"
}

for p in $PARTS; do
  case $p in
    bench_g1|bench_go1) r=${p#bench_}
      part "$p" "$([ $r = g1 ] && echo 330 || echo 240)" python3 -m swaqjax.bench all --robot "$r" --impl jax warp $BENCH --json "$OUT/bench_all_$r.json" ;;
    parity_g1|parity_go1) r=${p#parity_}
      part "$p" 150 python3 experiments/warp_parity.py --robot "$r" --num-envs "${N_PARITY:-512}" \
        --steps "${T_PARITY:-200}" ${PARITY_ARGS:-} --json "$OUT/parity_$r.json" ;;
    capacity_g1|capacity_go1) r=${p#capacity_}
      part "$p" 80 python3 -m swaqjax.bench capacity --robot "$r" --impl warp --num-envs 1024 --steps 200 \
        ${CAPACITY_ARGS:-} --json "$OUT/capacity_$r.json" ;;
    seeds_g1|seeds_go1) r=${p#seeds_}
      impls="jax warp"; [ "$have_whl" = none ] && impls=jax
      part "$p" 420 python3 -m swaqjax.bench train --robot "$r" --impl $impls --seeds ${SEEDS:-1 3} $BENCH \
        --json "$OUT/bench_seeds_$r.json" ;;
    update_g1|update_go1) r=${p#update_}
      part "$p" 240 python3 -m swaqjax.bench update --robot "$r" --impl jax --reps 3 ${UPDATE_ARGS:-} \
        --json "$OUT/bench_update_$r.json" ;;
    contacts_g1|contacts_go1) r=${p#contacts_}
      part "$p" 150 python3 experiments/warp_contacts.py --robot "$r" --num-envs "${N_CONTACTS:-1024}" \
        --steps "${T_CONTACTS:-200}" --json "$OUT/contacts_$r.json" ;;
    train_scan_g1|train_scan_go1) r=${p#train_scan_}
      part "$p" 240 python3 -m swaqjax.bench train --robot "$r" --impl jax $BENCH \
        --set ppo.recurrence=scan ppo.hoist_input=false ppo.scan_unroll=1 --json "$OUT/bench_train_scan_$r.json" ;;
    feet_g1) r=g1  # the sole capsules against env.physics.sphere_feet, on the same card (the Go1 has sphere feet)
      part "${p}_collision" 150 python3 experiments/foot_collision_cost.py --num-envs "$N_BENCH" --json "$OUT/foot_collision_cost.json"
      for f in false true; do
        part "${p}_sphere_feet_$f" 75 python3 -m swaqjax.bench ceiling --robot "$r" --impl jax --num-envs "$N_BENCH" \
          --steps 50 --reps 2 --set env.physics.sphere_feet=$f --json "$OUT/bench_ceiling_${r}_sphere_feet_$f.json"
        part "${p}_sphere_feet_$f" 150 python3 -m swaqjax.bench train --robot "$r" --impl jax $BENCH \
          --set env.physics.sphere_feet=$f --json "$OUT/bench_train_${r}_sphere_feet_$f.json"
      done ;;
    cudnn_check)
      part "$p" 300 python3 experiments/cudnn_check.py --out "$OUT/cudnn_check.json" ;;
    *) echo "[warp.sh] unknown part $p" | tee -a "$LOG" ;;
  esac
done
echo "[warp.sh] done in $(( $(date +%s) - t0 )) s" | tee -a "$LOG"
ls -la "$OUT"
