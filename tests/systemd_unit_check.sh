#!/usr/bin/env bash
# Checks the board's systemd unit with systemd-analyze verify (the ExecStart binary pointed at the build) and
# prints its hardening score; fails on any verify message about the unit.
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
systemd-analyze security --offline=true "$work/kinect-perception.service" 2>/dev/null | tail -n 1 || true
echo "systemd-analyze verify: clean"
