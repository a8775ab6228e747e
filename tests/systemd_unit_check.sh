#!/usr/bin/env bash
# Checks the board's systemd unit with systemd-analyze verify (the ExecStart binary pointed at the build) and
# its hardening score with systemd-analyze security; fails on any verify message about the unit, or a score
# above MAX_EXPOSURE (default 3.7).
set -euo pipefail
unit_src=$1
bin=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed "s|/usr/bin/kinect-perception|$bin|" "$unit_src" > "$work/kinect-perception.service"
out=$(SYSTEMD_LOG_LEVEL=notice systemd-analyze verify --man=no "$work/kinect-perception.service" 2>&1 || true)
# the CAN device unit does not exist on a machine without can0: that line is expected, nothing else is
problems=$(printf '%s\n' "$out" | grep -v -e '^$' -e 'sys-subsystem-net-devices-can0.device' || true)
if [ -n "$problems" ]; then
  echo "systemd-analyze verify:"
  printf '%s\n' "$problems"
  exit 1
fi
echo "systemd-analyze verify: clean"
max=${MAX_EXPOSURE:-3.7}
score_line=$(systemd-analyze security --offline=true "$work/kinect-perception.service" 2>/dev/null | tail -n 1 || true)
score=$(printf '%s\n' "$score_line" | grep -oE '[0-9]+\.[0-9]+' | head -n 1)
echo "systemd-analyze security: ${score:-none} (at most $max)"
if [ -z "$score" ] || ! awk -v s="$score" -v m="$max" 'BEGIN { exit !(s <= m) }'; then
  printf '%s\n' "$score_line"
  exit 1
fi
