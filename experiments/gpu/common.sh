# Shared by the device-call scripts (pair.sh, grid.sh, warp.sh, proof.sh) and the ones that prepare
# a call here (restore_kept.sh, travel.sh): source it, do not run it.

# quiet: a filter of MJX's "no warp-lang" import lines (a call on MJX-JAX prints them at every import)
quiet() { grep --line-buffered -v -E '^Failed to import (mujoco_)?warp:'; }

# send_results NAME...: every named run's small files under runs/ (config, metrics, sessions,
# eval JSON, plots, its NAME.train.log) with runs/gpu.txt, gzipped, as $OUT/results.tar.gz.partNN
# (15 MiB parts): what experiments/gpu/evidence.py unpacks here
send_results() {
  local small="" name
  for name in "$@"; do
    small="$small $(cd runs && ls -d "$name"/*.json "$name"/*.jsonl "$name"/*.png "$name".train.log 2>/dev/null | tr '\n' ' ')"
  done
  tar czf - -C runs gpu.txt $small | split -b 15m -d - "$OUT/results.tar.gz.part"
}

# carry_bytes: what a device call moves from here, as "TOTAL WHL" (bytes): the tracked and
# untracked-not-ignored files (what travels without carry) and .whl, where git ignores it and a
# call names it in carry (what restore_kept.sh and travel.sh report; run from the repository root)
carry_bytes() {
  local tree extra whl=0
  tree=$(git ls-files -z | du -cb --files0-from=- 2>/dev/null | tail -1 | cut -f1)
  extra=$(git ls-files -z --others --exclude-standard | du -cb --files0-from=- 2>/dev/null | tail -1 | cut -f1)
  if [ -d .whl ] && git check-ignore -q .whl; then whl=$(du -sb .whl | cut -f1); fi
  echo "$(( ${tree:-0} + ${extra:-0} + whl )) $whl"
}

# carry_mib: carry_bytes' total in MiB
carry_mib() { local total whl; read -r total whl < <(carry_bytes); echo $(( total / 1048576 )); }
