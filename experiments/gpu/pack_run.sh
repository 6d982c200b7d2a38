#!/usr/bin/env bash
# Bring a run back from the device machine: config, metrics and its LATEST checkpoint, tarred and
# split into <= 15 MB parts under $OUT (the device tool returns at most 8 files of 16 MiB).
#   bash experiments/gpu/pack_run.sh runs/NAME
# Here: cat .../run.tar.part* | tar x -C runs   (or name the parts' folder in `carry` and unpack there)
set -eu
run=${1:?usage: pack_run.sh runs/NAME}
name=$(basename "$run")
latest=$(ls "$run/checkpoints" | grep -E '^[0-9]+$' | sort -n | tail -1)
tar cf - -C "$(dirname "$run")" "$name/config.json" "$name/metrics.jsonl" "$name/checkpoints/$latest" \
  | split -b 15m -d - "$OUT/run.tar.part"
ls -la "$OUT"
