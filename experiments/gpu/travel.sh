#!/usr/bin/env bash
# What a device call carries: the working tree (tracked and untracked-not-ignored files) and the
# carried paths, 64 MiB in all. No device call reads the evidence under docs/ (~28 MiB, and every
# session adds some), the shipped policies, or the kept runs' policy files (params.npz, policy.onnx:
# the grid reads a kept run's kept.json, config and metrics, and its resume pack), so before a
# lease they can leave git's index for the calls and come back after them, the files untouched:
#   bash experiments/gpu/travel.sh light    # out of the index (git rm --cached) and ignored
#   ... device calls: three G1 resume packs (13-15 MiB each) fit beside .whl on a first call ...
#   bash experiments/gpu/travel.sh full     # back in the index exactly as HEAD has it
#   bash experiments/gpu/travel.sh status   # which mode, and the MiB a call carrying .whl moves
# While light, `git commit` is refused (a pre-commit hook this script installs reads the mode):
# a commit then would record those files as deleted. TRAVEL_LEAVE names what leaves (git pathspecs
# that are also gitignore patterns; default below).
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"  # carry_mib
gitdir=$(git rev-parse --git-dir)
mark="$gitdir/swaqjax-travel-light"
exclude="$gitdir/info/exclude"
tag="# experiments/gpu/travel.sh light"  # fences the ignore lines light adds (gitignore has no trailing comments)
set -f  # the globs in TRAVEL_LEAVE go to git as they are
leave=${TRAVEL_LEAVE:-docs policies results/*/*/params.npz results/*/*/policy.onnx}

install_hook() {
  local hook="$gitdir/hooks/pre-commit"
  if [ -f "$hook" ] && ! grep -q "swaqjax-travel-light" "$hook"; then
    echo "note: $hook exists and is not travel.sh's: commits are NOT guarded while light" >&2
    return
  fi
  mkdir -p "$gitdir/hooks"
  cat > "$hook" <<'EOF'
#!/usr/bin/env bash
# installed by experiments/gpu/travel.sh: no commit while files are out of the index for device calls
if [ -f "$(git rev-parse --git-dir)/swaqjax-travel-light" ]; then
  echo "error: $(cat "$(git rev-parse --git-dir)/swaqjax-travel-light") are out of git's index for device" \
       "calls (experiments/gpu/travel.sh light): this commit would delete them; run" \
       "bash experiments/gpu/travel.sh full first" >&2
  exit 1
fi
EOF
  chmod +x "$hook"
}

case "${1:-status}" in
  light)
    if [ -f "$mark" ]; then echo "already light: $(cat "$mark") out of the index"; else
      # full puts HEAD's index entries back, so staged changes there would be lost: refuse them
      git diff --cached --quiet -- $leave \
        || { echo "error: $leave has staged changes: commit or unstage them (git restore --staged) first" >&2; exit 1; }
      install_hook
      mkdir -p "$(dirname "$exclude")"
      git rm -r -q --cached --ignore-unmatch -- $leave
      { echo "$tag"; for p in $leave; do echo "/${p%/}"; done; echo "$tag"; } >> "$exclude"
      echo "$leave" > "$mark"
      echo "light: $leave out of git's index and ignored (the files stay); travel.sh full before committing"
    fi ;;
  full)
    if [ ! -f "$mark" ]; then echo "already full"; else
      back=$(cat "$mark")
      git reset -q -- $back
      awk -v tag="$tag" 'index($0, tag) == 1 { skip = !skip; next } !skip' "$exclude" > "$exclude.tmp"
      mv "$exclude.tmp" "$exclude"
      rm -f "$mark"
      echo "full: $back back in git's index as HEAD has it"
    fi ;;
  status) ;;
  *) echo "usage: travel.sh light | full | status" >&2; exit 2 ;;
esac
[ -f "$mark" ] && mode="light ($(cat "$mark") out of the index)" || mode=full
echo "travel: $mode; a call carrying .whl moves $(carry_mib) of 64 MiB"
