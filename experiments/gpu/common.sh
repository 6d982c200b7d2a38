# Shared by the device-call scripts (pair.sh, grid.sh, warp.sh, proof.sh): source it, do not run it.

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
