#!/usr/bin/env bash
# E2E: the sweep and the soak draw their progress line on a terminal (under script(1)) and nothing through a
# pipe. Only the line is judged: a 3 s soak is too short for its own memory verdict (it needs 10 s).
#   tests/progress_check.sh BUILD_DIR WORKDIR
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
build=$1
work=$2
rm -rf "$work" && mkdir -p "$work"
bad=0
check() {  # NAME WANT COMMAND: WANT on a terminal, no rate through a pipe
  local name=$1 want=$2 cmd=$3 tty pipe
  tty=$(script -qec "$cmd" /dev/null 2>&1 | tr '\r' '\n' || true)
  pipe=$(bash -c "$cmd" 2>&1 </dev/null | cat || true)
  if ! grep -qF "$want" <<<"$tty"; then
    echo "FAIL $name: no '$want' on a terminal:"
    tail -5 <<<"$tty"
    bad=1
  elif grep -qE '[0-9.]+ [a-z]+/s' <<<"$pipe"; then
    echo "FAIL $name: a progress line through a pipe:"
    grep -E '[0-9.]+ [a-z]+/s' <<<"$pipe" | head -3
    bad=1
  else
    echo "ok   $name: '$want' on a terminal, nothing through a pipe"
  fi
}
# the same text as kp::Progress::line (src/log/tests/test_progress.cpp)
if python3 - "$src/scripts" <<'PY'; then echo "ok   line: as kp::Progress draws it"; else bad=1; fi
import sys
sys.path.insert(0, sys.argv[1])
from kp_progress import line
want = {("replay", "frames", 12, 40, 3.0): "replay 12/40 frames (30 %), 4.0 frames/s, 7 s left",
        ("bench", "constellations", 1, 200, 2.0): "bench 1/200 constellations (0 %), 0.5 constellations/s, 6:38 left",
        ("replay", "frames", 40, 40, 10.0): "replay 40/40 frames (100 %), 4.0 frames/s",
        ("replay", "frames", 5, 0, 0.0): "replay 5 frames, 0.0 frames/s"}
wrong = [(k, line(*k), v) for k, v in want.items() if line(*k) != v]
for k, got, v in wrong:
    print("FAIL line%s: %r, want %r" % (k, got, v))
sys.exit(1 if wrong else 0)
PY
check sweep "sweep 7/7 cells (100 %)" "$src/scripts/bench-sweep --binary $build/kp-dev --sets walls --levels 0 \
  --constellations 1 --frames 1 --out $work/sweep"
check soak "soak 90/90 frames (100 %)" "KP_SOAK_BUILD=$build KP_SOAK_WORK=$work/soak $src/scripts/soak 90"
exit $bad
