#!/usr/bin/env bash
# Builds gpio-sim.ko for Debian's kernel KVER, out of tree: Debian builds neither gpio-sim nor IRQ_SIM, so the
# module is gpio-sim.c and irq_sim.c from linux-source (the same version as the image) compiled together
# against linux-headers-KVER, with irq_sim's one call of an unexported symbol replaced by its exported twin.
# usage: tests/vm/build-gpio-sim.sh KVER CACHE_DIR   (prints the module's path; cached in CACHE_DIR)
set -euo pipefail
kver=$1
cache=$(realpath -m "$2")
out="$cache/gpio-sim-$kver.ko"
if [ -f "$out" ]; then echo "$out"; exit 0; fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
if [ ! -d "/usr/src/linux-headers-$kver" ]; then
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
    "linux-headers-$kver" >&2
fi
work="$cache/gpio-sim-build"
rm -rf "$work" && mkdir -p "$work/mod"
# linux-source-6.1 for linux-image-6.1.*: the source package's version is the image's
srcpkg="linux-source-$(echo "$kver" | cut -d. -f1-2)"
(cd "$work" && apt-get download "$srcpkg" >&2)
dpkg-deb --fsys-tarfile "$work"/"$srcpkg"_*.deb | tar -xO "./usr/src/$srcpkg.tar.xz" |
  tar -xJ -C "$work" --wildcards "$srcpkg/drivers/gpio/gpio-sim.c" "$srcpkg/drivers/gpio/gpiolib.h" \
    "$srcpkg/kernel/irq/irq_sim.c"
cp "$work/$srcpkg/drivers/gpio/gpio-sim.c" "$work/mod/gpio-sim-core.c"
cp "$work/$srcpkg/drivers/gpio/gpiolib.h" "$work/mod/"
sed 's/handle_simple_irq(irq_to_desc(irqnum));/generic_handle_irq(irqnum);/' \
  "$work/$srcpkg/kernel/irq/irq_sim.c" > "$work/mod/irq_sim.c"
grep -q 'generic_handle_irq(irqnum);' "$work/mod/irq_sim.c" || { echo "build-gpio-sim: irq_sim.c changed" >&2; exit 1; }
printf 'obj-m := gpio-sim.o\ngpio-sim-objs := gpio-sim-core.o irq_sim.o\n' > "$work/mod/Kbuild"
make -s -C "/usr/src/linux-headers-$kver" M="$work/mod" modules >&2
cp "$work/mod/gpio-sim.ko" "$out"
rm -rf "$work"
echo "$out"
