#!/usr/bin/env bash
# The robot's executable holds no simulator or bench code: none of the functions that the developer-side
# component libraries define (strong text symbols) is defined in it.
# usage: tests/robot_symbols_check.sh NM BINARY DEV_LIBRARY...
set -euo pipefail
nm=$1 bin=$2
shift 2
dev=$(mktemp) robot=$(mktemp)
trap 'rm -f "$dev" "$robot"' EXIT
"$nm" --defined-only "$@" 2>/dev/null | awk '$2 == "T" {print $3}' | sort -u >"$dev"
"$nm" --defined-only "$bin" | awk '{print $3}' | sort -u >"$robot"
[ -s "$dev" ] || { echo "no symbols read from $*"; exit 1; }
grep -q '_ZN2kp8Pipeline7process' "$robot" || { echo "$bin: no kp::Pipeline::process: not the robot's executable?"; exit 1; }
leaked=$(comm -12 "$dev" "$robot")
if [ -n "$leaked" ]; then
  echo "$bin defines developer-side functions:"
  echo "$leaked" | c++filt | head -20
  exit 1
fi
echo "$bin: none of the $(wc -l <"$dev") functions of $* is in it"
