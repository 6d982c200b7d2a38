#!/usr/bin/env bash
# Restore a run packed by pack_run.sh: bash experiments/gpu/unpack_run.sh DIR_WITH_PARTS [DEST=runs]
set -eu
parts=${1:?usage: unpack_run.sh DIR_WITH_PARTS [DEST]}
dest=${2:-runs}
mkdir -p "$dest"
cat "$parts"/run.tar.part* | tar xf - -C "$dest"
