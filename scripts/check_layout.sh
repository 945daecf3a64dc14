#!/usr/bin/env bash
# Layout checks (run by .ci/run before the tests; a second or two, bash + grep only):
#  1. every #include of a mssplace header follows the room order written in the
#     ```rooms block of docs/architecture.md: a room includes its own headers and
#     those of rooms on LOWER lines only (rooms on one line are peers);
#  2. every folder of include/mssplace/ is a room of that block (a new room is one line there);
#  3. no file under include/, app/, apps/, tests/, examples/, benchmarks/ passes 600 lines.
# Usage: bash scripts/check_layout.sh [repository root]   (exit 1 with one line per problem)
set -euo pipefail
ROOT=${1:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$ROOT"
DOC=docs/architecture.md
MAX_LINES=600

# Includes that break the order on purpose, with the reason ("file -> room").
ALLOWED_INCLUDES=(
  "include/mssplace/core/concepts.hpp -> contracts"  # forwarding header kept for one release (issue 15): the concepts moved up
)
# Files allowed past MAX_LINES, with the reason (none today: split a file rather than list it).
LONG_FILES=(
)

fail=0
problem() {
  echo "check_layout: $*" >&2
  fail=1
}

# ---- the room order ------------------------------------------------------------
# Lines between "```rooms" and "```": top room first; '#' starts a comment.
declare -A LEVEL=()
n=0
in_block=0
while IFS= read -r line; do
  if [[ $in_block == 0 ]]; then
    [[ $line == '```rooms'* ]] && in_block=1
    continue
  fi
  [[ $line == '```'* ]] && break
  line=${line%%#*}
  read -r -a rooms <<<"$line" || true
  ((${#rooms[@]})) || continue
  n=$((n + 1))
  for r in "${rooms[@]}"; do
    [[ -n ${LEVEL[$r]+x} ]] && problem "$DOC: room '$r' listed twice"
    LEVEL[$r]=$n
  done
done <"$DOC"
((n > 0)) || {
  echo "check_layout: $DOC has no \`\`\`rooms block" >&2
  exit 1
}
# Lines were counted from the top: turn them into heights (higher = may include more).
declare -A HEIGHT=()
for r in "${!LEVEL[@]}"; do HEIGHT[$r]=$((n + 1 - LEVEL[$r])); done

for d in include/mssplace/*/; do
  d=${d%/}
  d=${d##*/}
  [[ -n ${HEIGHT[$d]+x} ]] || problem "include/mssplace/$d/ is not a room of the \`\`\`rooms block in $DOC (add it on its line)"
done

# Without forks (CI runs this on every push): the answers go to $ROOM.
# The room a file belongs to ("" for files above every room: apps, tests, ...).
room_of_file() {
  ROOM=""
  case $1 in
    app/*) ROOM=app ;;
    include/mssplace/*/*) ROOM=${1#include/mssplace/} ROOM=${ROOM%%/*} ;;
    include/mssplace/*.hpp) ROOM=${1#include/mssplace/} ROOM=${ROOM%.hpp} ;;
  esac
}
# The room an include names: mssplace/<room>/x.hpp, mssplace/<room>.hpp or mssplace_app/...
room_of_include() {
  ROOM=""
  case $1 in
    mssplace_app/*) ROOM=app ;;
    mssplace/*/*) ROOM=${1#mssplace/} ROOM=${ROOM%%/*} ;;
    mssplace/*.hpp) ROOM=${1#mssplace/} ROOM=${ROOM%.hpp} ;;
  esac
}
allowed() {
  local e
  for e in "${ALLOWED_INCLUDES[@]}"; do [[ $e == "$1 -> $2" ]] && return 0; done
  return 1
}

files=()
for top in include app apps tests examples benchmarks; do
  [[ -d $top ]] || continue
  while IFS= read -r -d '' f; do files+=("${f#./}"); done < <(find "$top" \
    \( -path tests/golden -o -path 'tests/fuzz/corpus' \) -prune -o -type f -print0)
done

for f in "${files[@]}"; do
  case $f in
    tests/golden/* | tests/fuzz/corpus/*) continue ;;
  esac
  mapfile -t text <"$f"
  # ---- 600 lines
  lines=${#text[@]}
  if ((lines > MAX_LINES)); then
    long_ok=0
    for e in "${LONG_FILES[@]}"; do [[ $e == "$f" ]] && long_ok=1; done
    ((long_ok)) || problem "$f: $lines lines (more than $MAX_LINES: split it)"
  fi
  # ---- include order (C++ sources only)
  case $f in
    *.hpp | *.cpp | *.h) ;;
    *) continue ;;
  esac
  room_of_file "$f"
  from=$ROOM
  [[ -z $from ]] && continue  # apps, tests, examples, ... may include any room
  for l in "${text[@]}"; do
    [[ $l =~ ^[[:space:]]*#[[:space:]]*include[[:space:]]*[\<\"]([^\>\"]*)[\>\"] ]] || continue
    inc=${BASH_REMATCH[1]}
    room_of_include "$inc"
    to=$ROOM
    [[ -z $to || $to == "$from" ]] && continue
    if [[ -z ${HEIGHT[$to]+x} ]]; then
      problem "$f includes $inc: '$to' is not a room of $DOC"
      continue
    fi
    [[ -z ${HEIGHT[$from]+x} ]] && { problem "$f: its room '$from' is not in $DOC"; continue; }
    ((HEIGHT[$from] > HEIGHT[$to])) && continue
    allowed "$f" "$to" && continue
    if ((HEIGHT[$from] == HEIGHT[$to])); then
      problem "$f includes $inc: '$from' and '$to' are peers in $DOC (move the shared part down a room)"
    else
      problem "$f includes $inc: '$to' is above '$from' in $DOC"
    fi
  done
done

for r in "${!HEIGHT[@]}"; do
  case $r in
    app) [[ -d app ]] || echo "check_layout: note: room 'app' (app/) does not exist yet" ;;
    *) [[ -d include/mssplace/$r || -f include/mssplace/$r.hpp ]] ||
      echo "check_layout: note: room '$r' has no include/mssplace/$r/ yet" ;;
  esac
done
if ((fail)); then
  echo "check_layout: FAILED (room order: the \`\`\`rooms block of $DOC; line limit $MAX_LINES)" >&2
  exit 1
fi
echo "check_layout: ${#files[@]} files, $n levels of rooms: ok"
