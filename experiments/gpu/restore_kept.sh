#!/usr/bin/env bash
# Before a device call that resumes or forks a kept run that has left the tree (RESULTS, "What is
# still to run"): restore what `python -m swaqjax.experiments restore` reads, kept.json and
# resume.tar.xz, from the commit that holds it, and say what the call will carry.
#   bash experiments/gpu/restore_kept.sh b5dae3a results/go1/go1_swaq_x0
# The files come back untracked (or over a kept folder's own: `git checkout DIR` after the call):
# delete the folder again (rm -r DIR) before committing. The tree, .whl and one resume pack fit the
# 64 MiB a call carries once docs/ is out of git's index for the calls (experiments/gpu/travel.sh
# light: ~37 MiB with .whl slimmed by experiments/gpu/slim_wheels.py and a G1 pack, thirtieth
# session; the tree grows by its evidence); where they do not, the script says what to do.
set -euo pipefail
commit=${1:?usage: restore_kept.sh COMMIT results/ROBOT/NAME}
dir=${2:?usage: restore_kept.sh COMMIT results/ROBOT/NAME}
dir=${dir%/}
git cat-file -e "$commit:$dir/resume.tar.xz" 2>/dev/null \
  || { echo "error: $commit has no $dir/resume.tar.xz (git log --stat -- $dir lists the commits that do)" >&2; exit 2; }
git restore --source="$commit" -- "$dir/kept.json" "$dir/resume.tar.xz"
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"  # carry_bytes
read -r total whl < <(carry_bytes)
if [ "$whl" -gt 0 ] && slim=$(python3 experiments/gpu/slim_wheels.py --check) && grep -q "would drop" <<< "$slim"; then
  echo "note: not every wheel in .whl is slim yet; python3 experiments/gpu/slim_wheels.py drops what no call imports:"
  grep "would drop" <<< "$slim" | sed 's/^/  /'
fi
limit=$(( 64 * 1048576 ))
echo "restored $dir from $commit; a call carrying .whl moves $(( total / 1048576 )) of 64 MiB"
[ "$total" -le "$limit" ] && exit 0
# A warm machine keeps the wheels a previous call installed (/tmp/site; experiments/gpu/setup.sh
# reuses them), so a later call on it need not carry .whl: the first call of a machine carries
# .whl for something else (e.g. PARTS="update_go1 ..." warp.sh), the next one this run without it.
if [ $(( total - whl )) -le "$limit" ]; then
  echo "note: with .whl it is over the 64 MiB a call carries; without it $(( (total - whl) / 1048576 )) MiB:" \
       "bash experiments/gpu/travel.sh light (docs/ out of the index for the calls), or run it as a later" \
       "call on a warm machine that got .whl before, with carry [] (setup.sh reuses /tmp/site)"
  exit 0
fi
echo "error: over the 64 MiB a call carries even without .whl: bash experiments/gpu/travel.sh light" \
     "(docs/ out of the index for the calls), or remove another restored run" >&2
exit 1
