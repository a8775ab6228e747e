#!/usr/bin/env bash
# scripts/flash for real against an sshd on 127.0.0.1 (a host key and a login key made here): the amd64
# package with --board generic-usb-can is copied, installed with apt and the board's files put in place; a
# config changed on the "robot" survives the next flash; --offline finds what the robot lacks; --dry-run
# connects to nothing. Then the commands of docs/on-the-robot.md, all but writing the image, against the
# same sshd. As root: it installs onto this machine.
# usage: tests/flash_check.sh DEB
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
deb=$(realpath "$1")
cd "$src"
work=$(mktemp -d /tmp/kp-flash.XXXXXX)
port=2222
fail() { echo "flash_check: $*"; exit 1; }
ssh-keygen -q -t ed25519 -N "" -f "$work/host_key"
ssh-keygen -q -t ed25519 -N "" -f "$work/id"
cp "$work/id.pub" "$work/authorized_keys"
cat >"$work/sshd_config" <<CFG
Port $port
ListenAddress 127.0.0.1
HostKey $work/host_key
AuthorizedKeysFile $work/authorized_keys
PermitRootLogin prohibit-password
PasswordAuthentication no
KbdInteractiveAuthentication no
UsePAM no
StrictModes no
PidFile $work/sshd.pid
Subsystem sftp /usr/lib/openssh/sftp-server
CFG
mkdir -p /run/sshd
/usr/sbin/sshd -f "$work/sshd_config" -E "$work/sshd.log"
cleanup() {  # the sshd, and the key ssh-copy-id put into root's authorized_keys
  kill "$(cat "$work/sshd.pid" 2>/dev/null)" 2>/dev/null || true
  if [ -f /root/.ssh/authorized_keys ]; then
    grep -vF "$(cut -d' ' -f2 "$work/id.pub")" /root/.ssh/authorized_keys >"$work/ak" || true
    cat "$work/ak" >/root/.ssh/authorized_keys
  fi
  rm -rf "$work"
}
trap cleanup EXIT
export KP_SSH_OPTS="-o StrictHostKeyChecking=no -o UserKnownHostsFile=/dev/null -o LogLevel=ERROR"
flash=(scripts/flash root@127.0.0.1 --port $port --identity "$work/id" --arch amd64 --board generic-usb-can)

echo "== flash: copy, apt install, the board's files"
"${flash[@]}" --package "$deb" | tee "$work/f1.log"
dpkg-query -W -f='${Status}\n' kinect-perception | grep -q 'install ok installed' || fail "not installed"
cmp board/generic-usb-can/config.toml /etc/kinect-perception/config.toml || fail "the board's config is not in /etc"
cmp board/generic-usb-can/70-can-usb.rules /etc/udev/rules.d/70-can-usb.rules || fail "the udev rule"
cmp board/generic-usb-can/80-can0.network /etc/systemd/network/80-can0.network || fail "the network file"
dpkg-query -W -f='${Conffiles}\n' kinect-perception | grep -q /etc/kinect-perception/config.toml || fail "conffile"
if [ ! -d /run/systemd/system ]; then
  grep -q "systemd is not running here" "$work/f1.log" || fail "the restart step did not say it was skipped"
fi

echo "== a config changed on the robot survives the next flash"
echo "# tuned on the robot" >>/etc/kinect-perception/config.toml
"${flash[@]}" --package "$deb" | tee "$work/f2.log"
grep -q "# tuned on the robot" /etc/kinect-perception/config.toml || fail "the changed config was replaced"
cmp board/generic-usb-can/config.toml /etc/kinect-perception/config.toml.board || fail "no config.toml.board"
grep -q "was changed on the robot: kept" "$work/f2.log" || fail "the kept config was not reported"
"${flash[@]}" --package "$deb" --force-config >/dev/null
cmp board/generic-usb-can/config.toml /etc/kinect-perception/config.toml || fail "--force-config did not replace it"

echo "== --offline: the packages the robot lacks for its release, from this machine"
"${flash[@]}" --package "$deb" --offline | tee "$work/f3.log"
grep -Eq "lacks nothing the package needs|packages for bookworm/amd64" "$work/f3.log" || fail "--offline did not resolve"

echo "== --dry-run connects to nothing"
scripts/flash nobody@192.0.2.1 --board rpi4 --dry-run >"$work/dry.log"
grep -q "scripts/package arm64" "$work/dry.log" && grep -q "flash-on-robot" "$work/dry.log" || fail "dry run steps"
cat "$work/dry.log"

echo "== docs/on-the-robot.md, its commands but the image's and those for the robot only, against the same sshd"
# the doc's robot is pi@robot.local with a Raspberry Pi 4; here root@127.0.0.1 and this machine's package
awk '/^```sh robot-steps$/ {on = 1; next} /^```$/ {on = 0} on' docs/on-the-robot.md >"$work/steps.sh"
n=$(grep -cvE '^\s*(#|$)' "$work/steps.sh")
[ "$n" -ge 3 ] && [ "$n" -le 10 ] || fail "docs/on-the-robot.md has $n commands (3 to 10)"
export KP_SSH_OPTS="$KP_SSH_OPTS -o Port=$port -o IdentityFile=$work/id"
grep -v '# robot only' "$work/steps.sh" | sed -e "s|pi@robot.local|root@127.0.0.1|g" \
  -e "s|--board rpi4|--board generic-usb-can --arch amd64 --package $deb|" \
  -e "s|^ssh-copy-id |ssh-copy-id -f -i $work/id.pub $KP_SSH_OPTS |" \
  -e "s|^ssh |ssh $KP_SSH_OPTS |" >"$work/steps-local.sh"
grep '# robot only' "$work/steps.sh" | sed 's/^/  (robot only, not run here) /'
mkdir -p ~/.ssh  # (ssh-copy-id keeps its temporary files there)
bash -euxo pipefail "$work/steps-local.sh"
echo "flash_check: ok"
