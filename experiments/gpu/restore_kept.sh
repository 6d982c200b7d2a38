#!/usr/bin/env bash
# Before a device call that resumes or forks a kept run that has left the tree (RESULTS, "What is
# still to run"): restore what `python -m swaqjax.experiments restore` reads, kept.json and
# resume.tar.xz, from the commit that holds it, and say what the call will carry.
#   bash experiments/gpu/restore_kept.sh b5dae3a results/go1/go1_swaq_x0
# The files come back untracked (or over a kept folder's own: `git checkout DIR` after the call):
# delete the folder again (rm -r DIR) before committing. The tree, .whl and one resume pack fit the
# 64 MiB a call carries (the twenty-seventh session: 58 MiB with the G1's pack at 5080 in the tree,
# .whl slimmed by experiments/gpu/slim_wheels.py; the tree grows by its evidence); where they no
# longer do, the script says how to run it without .whl.
set -euo pipefail
commit=${1:?usage: restore_kept.sh COMMIT results/ROBOT/NAME}
dir=${2:?usage: restore_kept.sh COMMIT results/ROBOT/NAME}
dir=${dir%/}
git cat-file -e "$commit:$dir/resume.tar.xz" 2>/dev/null \
  || { echo "error: $commit has no $dir/resume.tar.xz (git log --stat -- $dir lists the commits that do)" >&2; exit 2; }
git restore --source="$commit" -- "$dir/kept.json" "$dir/resume.tar.xz"
tree=$(git ls-files -z | xargs -0 du -cb | tail -1 | cut -f1)
extra=$(git ls-files -z --others --exclude-standard | xargs -0 -r du -cb | tail -1 | cut -f1)
whl=0  # .whl travels as a carried path where git ignores it (otherwise it is among the untracked files)
if [ -d .whl ] && git check-ignore -q .whl; then whl=$(du -sb .whl | cut -f1); fi
total=$(( tree + ${extra:-0} + ${whl:-0} ))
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
       "run it as a later call on a warm machine that got .whl before, with carry [] (setup.sh reuses /tmp/site)"
  exit 0
fi
echo "error: over the 64 MiB a call carries even without .whl: remove another restored run" >&2
exit 1
