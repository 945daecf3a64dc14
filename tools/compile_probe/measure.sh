#!/bin/bash
# Compile time and peak compiler memory of one TU that includes the umbrella header, constructs
# MSSPlaceLIST and runs the image branch (issues 15 and 18; docs/performance.md "Compile time").
#
# Usage: bash tools/compile_probe/measure.sh [options] [INCLUDE_DIR]
#   INCLUDE_DIR            headers to measure (default: this tree's include/)
#   --prebuilt LIB         link LIB (libmssplace_prebuilt.a) and define MSSPLACE_PREBUILT, as
#                          linking mssplace::prebuilt does; without it: plain header-only
#   --define D             one more -D for both compiles (repeatable), e.g. MSSPLACE_HAS_BLAS=1,
#                          the definitions mssplace::mssplace gives its consumers
#   --flags "F"            one flag set to measure (repeatable; default "-O0 -g" and "-O3")
#   --budget-mb N          fail when a compile's peak memory passes N MB (stable on a loaded machine)
#   --budget-s "F=S"       fail when the compile with flags F takes more than S s of CPU time (user +
#                          sys, what the wall time is on a quiet machine) times --slack (repeatable;
#                          wall time on a shared machine is too noisy to fail on)
#   --slack X              multiplier for --budget-s (default 1.5)
# Prints one line per flag set: wall, CPU (user + sys), peak MB and the load average before it.
# Compare trees side by side: git archive REV include | tar -x -C /tmp/rev && bash ... /tmp/rev/include
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
inc=$here/../../include
prebuilt=""
defs=()
flagsets=()
budget_mb=""
declare -A budget_s=()
slack=1.5
while (($#)); do
  case $1 in
    --prebuilt) prebuilt=$2; shift 2 ;;
    --define) defs+=("-D$2"); shift 2 ;;
    --flags) flagsets+=("$2"); shift 2 ;;
    --budget-mb) budget_mb=$2; shift 2 ;;
    --budget-s) budget_s[${2%=*}]=${2##*=}; shift 2 ;;
    --slack) slack=$2; shift 2 ;;
    -h | --help) sed -n '2,/^set -e/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    -*) echo "measure.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) inc=$1; shift ;;
  esac
done
((${#flagsets[@]})) || flagsets=("-O0 -g" "-O3")
extra=()
if [[ -n $prebuilt ]]; then
  [[ -f $prebuilt ]] || { echo "measure.sh: $prebuilt not found (build the mssplace_prebuilt target)" >&2; exit 2; }
  defs+=(-DMSSPLACE_PREBUILT=1)
  extra+=("$prebuilt")
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
fail=0
mode=$([[ -n $prebuilt ]] && echo prebuilt || echo header-only)
for flags in "${flagsets[@]}"; do
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  # shellcheck disable=SC2086  # $flags is a list of flags
  /usr/bin/time -o "$out/time" -f "%e %U %S %M" g++ -std=c++20 $flags -fopenmp "${defs[@]}" -I"$inc" \
    -isystem /usr/include/eigen3 "$here/umbrella_list.cpp" "${extra[@]}" -o "$out/probe" -lopenblas
  read -r wall user sys kb <"$out/time"
  cpu=$(awk -v u="$user" -v s="$sys" 'BEGIN { printf "%.2f", u + s }')
  mb=$((kb / 1024))
  printf '[%s, %s] %s s wall, %s s CPU, %d MB peak (load %s)\n' "$flags" "$mode" "$wall" "$cpu" "$mb" "$load"
  "$out/probe" >/dev/null || { echo "measure.sh: the probe built with [$flags] did not run" >&2; fail=1; }
  if [[ -n $budget_mb ]] && ((mb > budget_mb)); then
    echo "measure.sh: [$flags] peak compiler memory $mb MB is over the budget of $budget_mb MB" >&2
    fail=1
  fi
  if [[ -n ${budget_s[$flags]+x} ]]; then
    limit=$(awk -v s="${budget_s[$flags]}" -v k="$slack" 'BEGIN { print s * k }')
    if awk -v c="$cpu" -v l="$limit" 'BEGIN { exit !(c > l) }'; then
      echo "measure.sh: [$flags] took $cpu s of CPU, over the budget of ${budget_s[$flags]} s x $slack slack" >&2
      fail=1
    fi
  fi
done
exit $fail
