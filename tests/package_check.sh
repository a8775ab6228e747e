#!/usr/bin/env bash
# Installs the amd64 package with apt on this machine (Debian 12) and in a Debian 13 chroot made with
# mmdebstrap from the same archive this machine uses, and in each runs `kinect-perception --version` and
# `config --check` on the installed conffile; then checks the installed files against the package's list.
# usage: tests/package_check.sh DEB   (as root: it installs the package here)
set -euo pipefail
deb=$(realpath "$1")
export DEBIAN_FRONTEND=noninteractive
check_in() {  # ROOT ("" = this machine)
  local root=$1 run=()
  [ -n "$root" ] && run=(chroot "$root")
  "${run[@]}" kinect-perception --version
  "${run[@]}" kinect-perception config --check /etc/kinect-perception/config.toml
  "${run[@]}" getent group kinect >/dev/null || { echo "package_check: no group kinect"; exit 1; }
  "${run[@]}" dpkg-query -W -f='${Conffiles}\n' kinect-perception | grep -q '/etc/kinect-perception/config.toml' ||
    { echo "package_check: config.toml is not a conffile"; exit 1; }
  "${run[@]}" dpkg -L kinect-perception | while read -r f; do
    [ -e "$root$f" ] || { echo "package_check: $f missing"; exit 1; }
  done
}

echo "== Debian 12 (this machine): apt-get install ./$(basename "$deb")"
# a fresh install: a package left here by an earlier run (tests/flash_check.sh changes its conffile) goes first
if dpkg -s kinect-perception >/dev/null 2>&1; then apt-get purge -y -q kinect-perception >/dev/null; fi
apt-get install -y -q "$deb" >/dev/null
check_in ""

# the archive this machine's apt uses (deb822 or one-line sources), for Debian 13
mirror=$(grep -h -m1 -oE '^URIs: *[^ ]+' /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '{print $2}' | head -n1)
[ -n "$mirror" ] || mirror=$(grep -h -m1 -oE '^deb +(\[[^]]*\] +)?[^ ]+' /etc/apt/sources.list | awk '{print $NF}')
root=$(mktemp -d /tmp/kp-trixie.XXXXXX)
trap 'umount -R "$root/proc" "$root/sys" "$root/dev" 2>/dev/null || true; rm -rf "$root"' EXIT
echo "== Debian 13: a chroot by mmdebstrap (variant apt), then apt-get install"
mmdebstrap --quiet --variant=apt trixie "$root" \
  "deb [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] $mirror trixie main" >/dev/null
cp "$deb" "$root/tmp/"
chroot "$root" apt-get update -q >/dev/null  # (mmdebstrap leaves no package lists)
chroot "$root" apt-get install -y -q "/tmp/$(basename "$deb")" >/dev/null
chroot "$root" sh -c '. /etc/os-release; echo "$PRETTY_NAME"'
check_in "$root"
echo "package_check: installs and runs on Debian 12 and Debian 13"
