#!/usr/bin/env bash
# The CPU evaluation of a trained checkpoint, as docs/RESULTS.md reports each shipped one:
#   bash experiments/postrun.sh RUN_DIR ITER OUT_DIR [POLICY_DIR]
#   bash experiments/postrun.sh runs/g1_s24_ft2820 6000 docs/bench/cpu_2026-12-26_s28 policies/g1_swaq
# POLICY_DIR is the policy exported at ITER (`experiments keep` or `export`; needed by steps 3-6).
#   1  MJX eval, every terrain type and level, EPISODES a tile       OUT/eval_mjx_ROBOT_ITER_all/
#   2  MJX eval of the stairs at levels 5-7, STAIRS_EPISODES a tile   OUT/eval_mjx_ROBOT_ITER_stairs40/ (40: the count)
#   3  sim2sim's robustness table on the four scenes                  OUT/robustness_ROBOT_ITER/
#   4  sim2sim on 16.7 and 19.4 cm stairs, 8 episodes each            OUT/sim2sim_ROBOT_ITER_stairs_d*.json
#   5  frames of episode 0 on the 16.7 cm stairs, 0-10 s             OUT/sim2sim_ROBOT_ITER_stairs167_frames.png
#   6  the yaw-rate and the v_x tracking of the training commands     OUT/{yaw,vx}_tracking_ROBOT_ITER_mean.json
#   7  the representation analyses (probes, terrain, rollout, contact) OUT/analysis_ROBOT_ITER/
#   8  step 1 with the spawn heading held (eval --hold-heading: climbing apart from yaw drift)
#                                                                     OUT/eval_mjx_ROBOT_ITER_all_hold/
# Each step writes its log beside its output (OUT/NAME.log) and prints its summary lines. About 27
# minutes for the G1 on a 2-core CPU (step 1 ~12, step 2 ~7, step 6 ~3; with EPISODES=1 STAIRS_EPISODES=1 all
# seven took 11 minutes, twenty-seventh session). Knobs: STEPS="1 2 3 4 5 6 7 8" (a subset,
# in order; step 8 ~5 min more), EPISODES=10, STAIRS_EPISODES=40 (e.g. 1 and 2 for a smoke check), PYTHON=.venv/bin/python.
set -euo pipefail
run=${1:?usage: postrun.sh RUN_DIR ITER OUT_DIR [POLICY_DIR]}
iter=${2:?usage: postrun.sh RUN_DIR ITER OUT_DIR [POLICY_DIR]}
out=${3:?usage: postrun.sh RUN_DIR ITER OUT_DIR [POLICY_DIR]}
policy=${4:-}
py=${PYTHON:-.venv/bin/python}
[ -f "$run/config.json" ] || { echo "error: $run has no config.json: name a run directory (runs/NAME)" >&2; exit 2; }
robot=$("$py" -c "import json, sys; print(json.load(open(sys.argv[1]))['robot'])" "$run/config.json")
tag="${robot}_${iter}"
mkdir -p "$out"

# step N NAME CMD...: run CMD with its output in OUT/NAME.log, then print the lines worth reading
step() {
  local n=$1 name=$2; shift 2
  case " ${STEPS:-1 2 3 4 5 6 7 8} " in *" $n "*) ;; *) return 0 ;; esac
  if [ "$n" -ge 3 ] && [ "$n" -le 6 ] && [ -z "$policy" ]; then
    echo "step $n ($name) skipped: it runs the exported policy: pass POLICY_DIR" >&2; return 0
  fi
  echo "== step $n: $name ($(date +%H:%M:%S))"
  local t0=$SECONDS
  "$@" > "$out/$name.log" 2>&1 || { echo "error: step $n failed, see $out/$name.log:" >&2; tail -5 "$out/$name.log" >&2; exit 1; }
  grep -E "^(all|stairs_(up|down) +[5-9] |summary|nominal|mean actions|  command|probes at|terrain:|rollout:|contact:|wrote)" \
    "$out/$name.log" | grep -v "^wrote .*models" || true
  echo "   ($(( SECONDS - t0 )) s)"
}

eval_mjx() { "$py" -m swaqjax.eval --run "$run" --checkpoint "$iter" "$@"; }
step 1 "eval_mjx_${tag}_all" eval_mjx --levels all --episodes-per-tile "${EPISODES:-10}" --out "$out/eval_mjx_${tag}_all"
n_stairs=${STAIRS_EPISODES:-40}
step 2 "eval_mjx_${tag}_stairs${n_stairs}" eval_mjx --types stairs_up,stairs_down --levels 5,6,7 \
  --episodes-per-tile "$n_stairs" --out "$out/eval_mjx_${tag}_stairs${n_stairs}"
step 3 "robustness_${tag}" "$py" -m swaqjax.sim2sim --policy "$policy" --robustness --scenes flat,stairs,slope,rough \
  --out "$out/robustness_${tag}"
stairs() { "$py" -m swaqjax.sim2sim --policy "$policy" --scene stairs --seconds 10 "$@"; }
step 4 "sim2sim_${tag}_stairs_d0.667" stairs --difficulty 0.667 --episodes 8 --json "$out/sim2sim_${tag}_stairs_d0.667.json"
step 4 "sim2sim_${tag}_stairs_d0.778" stairs --difficulty 0.778 --episodes 8 --json "$out/sim2sim_${tag}_stairs_d0.778.json"
step 5 "sim2sim_${tag}_stairs167_frames" stairs --difficulty 0.667 --frames "$out/sim2sim_${tag}_stairs167_frames.png"
step 6 "yaw_tracking_${tag}_mean" "$py" experiments/yaw_tracking.py --policy "$policy" \
  --json "$out/yaw_tracking_${tag}_mean.json"
step 6 "vx_tracking_${tag}_mean" "$py" experiments/vx_tracking.py --policy "$policy" --terms \
  --json "$out/vx_tracking_${tag}_mean.json"
step 7 "analysis_${tag}" "$py" -m swaqjax.analysis all --run "$run" --checkpoint "$iter" --out "$out/analysis_${tag}"
step 8 "eval_mjx_${tag}_all_hold" eval_mjx --levels all --episodes-per-tile "${EPISODES:-10}" --hold-heading \
  --out "$out/eval_mjx_${tag}_all_hold"
echo "done: $out (look at the frames and the eval's success figure before quoting them)"
