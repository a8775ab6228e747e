#!/usr/bin/env bash
# Boots Debian's own kernel under qemu (software emulation) with vcan, runs the firmware on a dump with SocketCAN
# output, and checks on the host what candump captured: detections decoded with the DBC, poses sent with cansend
# moving the field-frame output, a throttled bus (tc tbf) losing frames but no processed frame, a bus-off, the
# interface going down and up, then away and back, mid-run, and the board's GPIO on gpio-sim (the start cord
# and the team switch driven by their pull, the LED's line read): MATCH on the bus, the LED's patterns; and the
# Kinect's motor device emulated by gadgetfs on dummy_hcd, its accelerometer polled by kp::KinectMotor.
# usage: tests/vm/vm-test.sh BINARY DEV_BINARY WORKDIR MOTOR_PROBE (the developer tool renders the dump)
set -euo pipefail
bin=$(realpath "$1")
dev=$(realpath "$2")
work=$(realpath -m "$3")
probe=$(realpath "$4")
src=$(cd "$(dirname "$0")/../.." && pwd)
arch=$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || echo x86_64-linux-gnu)

cache="$src/build/vm-cache"
mkdir -p "$cache" "$work"
kver=$(apt-cache depends linux-image-amd64 | awk '/Depends: linux-image-[0-9]/{print $2; exit}')
kver=${kver#linux-image-}
if [ ! -f "$cache/$kver/boot/vmlinuz-$kver" ]; then
  echo "vm-test: fetching linux-image-$kver (Debian's kernel, unpacked, not installed)"
  rm -rf "$cache/$kver" && mkdir -p "$cache/$kver"
  (cd "$cache" && apt-get download "linux-image-$kver" >/dev/null 2>&1)
  dpkg -x "$cache"/linux-image-"$kver"_*.deb "$cache/$kver"
  rm -f "$cache"/linux-image-"$kver"_*.deb
fi
kdir="$cache/$kver"

root="$work/initramfs"
rm -rf "$root" && mkdir -p "$root"/{bin,sbin,usr/bin,usr/sbin,proc,sys,dev,tmp,modules,dump,lib64}
cp /usr/bin/busybox "$root/bin/busybox"
copy_with_libs() {  # a dynamic binary and every library ldd names, at the same paths
  local f=$1
  mkdir -p "$root$(dirname "$f")" && cp -L "$f" "$root$f"
  ldd "$f" | grep -o '/[^ ]*' | while read -r lib; do
    mkdir -p "$root$(dirname "$lib")"
    [ -e "$root$lib" ] || cp -L "$lib" "$root$lib"
  done
}
for tool in /usr/bin/candump /usr/bin/cansend /usr/bin/canplayer /usr/sbin/ip /usr/sbin/tc; do copy_with_libs "$tool"; done
# pose logs for canplayer: (x, y, heading) = (1500 | 1600, 150, 90 deg) every 10 ms for 4 s, mc_time counting
for t in a b; do
  x=$([ $t = a ] && echo 1500 || echo 1600)
  awk -v x="$x" 'BEGIN { for (i = 1; i <= 400; i++)
    printf "(%d.%06d) can0 201#%02X%02X%02X%02X%02X%02X%02X%02X\n", 100 + int(i / 100), (i % 100) * 10000,
      x % 256, int(x / 256), 150, 0, 15708 % 256, int(15708 / 256), i % 256, int(i / 256) }' > "$root/poses_$t.log"
done
copy_with_libs "$bin"
mkdir -p "$root/usr/bin" && cp "$bin" "$root/usr/bin/kinect-perception"
fake="/usr/lib/$arch/fakenect/libfreenect.so.0.5"
copy_with_libs "$fake"
for m in net/can/can net/can/can-raw drivers/net/can/dev/can-dev drivers/net/can/vcan net/sched/sch_tbf \
  fs/configfs/configfs; do
  cp "$kdir/lib/modules/$kver/kernel/$m.ko" "$root/modules/"
done
cp "$("$src/tests/vm/build-gpio-sim.sh" "$kver" "$cache")" "$root/modules/gpio-sim.ko"
for m in drivers/usb/common/usb-common drivers/usb/core/usbcore drivers/usb/gadget/udc/udc-core \
  drivers/usb/gadget/udc/dummy_hcd drivers/usb/gadget/legacy/gadgetfs; do
  cp "$kdir/lib/modules/$kver/kernel/$m.ko" "$root/modules/"
done
gcc -std=c99 -O2 -Wall -Wextra -Werror -static -o "$root/usr/bin/kinect_motor_gadget" "$src/tests/vm/kinect_motor_gadget.c"
copy_with_libs "$probe"
cp "$probe" "$root/usr/bin/kp_motor_probe"
# test 6's board: the three lines of a gpio-sim chip by name; the cord in pulls its line low
cat > "$root/t6.toml" <<TOML
[gpio]
start_cord = "KP_CORD"
start_cord_active_low = true
team_switch = "KP_TEAM"
status_led = "KP_LED"
[match]
length_s = 3.0
TOML
"$dev" simulate --scene-set demo --seed 2 --frames 10 --out "$work/dump" >/dev/null 2>&1 || true
[ -f "$work/dump/INDEX.txt" ] || { rm -rf "$work/dump"; "$dev" simulate --scene-set demo --seed 2 --frames 10 --out "$work/dump"; }
cp "$work"/dump/* "$root/dump/"
# a 6 s dump for test 5: the ten frames again and again, as symbolic links (fakenect reads names from INDEX.txt)
mkdir -p "$root/dump5"
mapfile -t frames < <(grep '^d-' "$work/dump/INDEX.txt")
for i in $(seq 0 179); do
  name=$(printf 'd-%d.%06d-%d.pgm' $((1700000000 + i / 30)) $(((i % 30) * 33333)) $((2000000 * (i + 1))))
  ln -s "/dump/${frames[$((i % ${#frames[@]}))]}" "$root/dump5/$name"
  echo "$name" >> "$root/dump5/INDEX.txt"
done

# a 6 s dump of frames without a reading for test 6: cheap to process even under emulation, so the sensor stays
# ok and the LED shows "running with a pose"
python3 -c "import sys; sys.stdout.buffer.write(b'P5 640 480 65535\\n' + b'\\x07\\xff' * 307200)" > "$root/blank.pgm"
mkdir -p "$root/dump6"
for i in $(seq 0 179); do
  name=$(printf 'd-%d.%06d-%d.pgm' $((1700000000 + i / 30)) $(((i % 30) * 33333)) $((2000000 * (i + 1))))
  ln -s /blank.pgm "$root/dump6/$name"
  echo "$name" >> "$root/dump6/INDEX.txt"
done

cat > "$root/init" <<INIT
#!/bin/busybox sh
/bin/busybox --install -s /bin
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
for m in can can-raw can-dev vcan sch_tbf configfs gpio-sim; do insmod /modules/\$m.ko || echo "VMTEST insmod \$m failed"; done
/usr/sbin/ip link add dev vcan0 type vcan && /usr/sbin/ip link set up vcan0 && echo "VMTEST vcan0 up"
KP=/usr/bin/kinect-perception
FAKE="FAKENECT_PATH=/dump LD_LIBRARY_PATH=/usr/lib/$arch/fakenect"
# 1: detections over SocketCAN
/usr/bin/candump -L vcan0 > /tmp/t1.can & CD=\$!
sleep 0.2
env \$FAKE \$KP run --can vcan0 --pose 1500,150,90 --out /tmp/t1.jsonl 2> /tmp/t1.err; echo "VMTEST t1 rc=\$?"
sleep 0.3; kill \$CD
# 2: poses from the motion controller over CAN (x 1500 then 1600, y 150, heading 90 deg) every 10 ms (canplayer)
for T in a b; do
  /usr/bin/canplayer -I /poses_\$T.log vcan0=can0 & PS=\$!
  sleep 0.3
  env \$FAKE \$KP run --can vcan0 --out /tmp/t2\$T.jsonl 2> /tmp/t2\$T.err; echo "VMTEST t2\$T rc=\$?"
  kill \$PS 2>/dev/null
done
# 3: a throttled bus: the queue fills, frames are dropped and counted, every depth frame is still processed
/usr/sbin/tc qdisc add dev vcan0 root tbf rate 5kbit burst 200 limit 200 && echo "VMTEST tbf on"
env \$FAKE \$KP run --can vcan0 --pose 1500,150,90 --out /tmp/t3.jsonl 2> /tmp/t3.err; echo "VMTEST t3 rc=\$?"
/usr/sbin/tc qdisc del dev vcan0 root
# 4: a bus-off error frame, while the loop runs without a Kinect
/usr/bin/candump -L vcan0 > /tmp/t4.can & CD=\$!
\$KP run --can vcan0 2> /tmp/t4.err & K=\$!
sleep 1
/usr/bin/cansend vcan0 20000040#0000000000000000 && echo "VMTEST bus-off injected"
sleep 1
kill -TERM \$K; wait \$K; echo "VMTEST t4 rc=\$?"
sleep 0.2; kill \$CD
# 5: the interface goes down and up, then away and back (a USB adapter unplugged), while frames come; cansend
# marks each loss (7F0) and return (7F1) on the bus (candump -L any keeps capturing across the loss)
/usr/bin/candump -L any > /tmp/t5.can & CD=\$!
sleep 0.2
env FAKENECT_PATH=/dump5 LD_LIBRARY_PATH=/usr/lib/$arch/fakenect \$KP run --can vcan0 --pose 1500,150,90 2> /tmp/t5.err & K=\$!
sleep 1.5
/usr/bin/cansend vcan0 7F0#01 && /usr/sbin/ip link set vcan0 down && echo "VMTEST t5 down"
sleep 0.5
/usr/sbin/ip link set vcan0 up && /usr/bin/cansend vcan0 7F1#01 && echo "VMTEST t5 up"
sleep 1.5
/usr/bin/cansend vcan0 7F0#02 && /usr/sbin/ip link del vcan0 && echo "VMTEST t5 deleted"
sleep 0.5
/usr/sbin/ip link add dev vcan0 type vcan && /usr/sbin/ip link set up vcan0 && /usr/bin/cansend vcan0 7F1#02 && echo "VMTEST t5 added"
wait \$K; echo "VMTEST t5 rc=\$?"
sleep 0.2; kill \$CD
# 6: the board's GPIO on gpio-sim: cord in (pulled down), team blue (pulled up); without a Kinect for 1.5 s
# (the LED flashes), then on a dump with a pose (the LED is on), the cord pulled once MATCH is on the bus
# (cansend marks it: 7F2) and the match over 3 s later; the LED's line sampled every 20 ms with the uptime
mount -t configfs none /sys/kernel/config
G=/sys/kernel/config/gpio-sim/kp
mkdir \$G \$G/bank0 && echo 3 > \$G/bank0/num_lines
for L in 0:KP_CORD 1:KP_TEAM 2:KP_LED; do mkdir \$G/bank0/line\${L%%:*}; echo \${L#*:} > \$G/bank0/line\${L%%:*}/name; done
echo 1 > \$G/live && echo "VMTEST gpio-sim live"
P=/sys/devices/platform/\$(cat \$G/dev_name)/\$(cat \$G/bank0/chip_name)
echo pull-down > \$P/sim_gpio0/pull; echo pull-up > \$P/sim_gpio1/pull
( while :; do read U R < /proc/uptime; read V < \$P/sim_gpio2/value; echo "\$U \$V"; sleep 0.02; done ) > /tmp/t6.led & LS=\$!
/usr/bin/candump -L vcan0 > /tmp/t6.can & CD=\$!
sleep 0.2
echo "VMTEST t6 nosensor \$(cut -d' ' -f1 /proc/uptime)"
\$KP run --config /t6.toml --can vcan0 2> /tmp/t6a.err & K=\$!
sleep 1.5
kill -TERM \$K; wait \$K; echo "VMTEST t6a rc=\$?"
echo "VMTEST t6 dump \$(cut -d' ' -f1 /proc/uptime)"
env FAKENECT_PATH=/dump6 LD_LIBRARY_PATH=/usr/lib/$arch/fakenect \$KP run --config /t6.toml --can vcan0 --pose 1500,150,90 --out /tmp/t6.jsonl 2> /tmp/t6b.err & K=\$!
/usr/bin/candump -n 5 vcan0,202:7FF > /dev/null  # the firmware has seen the cord in (its MATCH is on the bus)
sleep 0.5
echo pull-up > \$P/sim_gpio0/pull && /usr/bin/cansend vcan0 7F2#01 && echo "VMTEST t6 pulled"
wait \$K; echo "VMTEST t6b rc=\$?"
echo "VMTEST t6 end \$(cut -d' ' -f1 /proc/uptime)"
sleep 0.2; kill \$CD \$LS
# 7: the Kinect's motor device (045e:02b0) by gadgetfs on dummy_hcd: the accelerometer read every 33 ms by
# asynchronous transfers for 4 s, unanswered from 1.5 to 2.5 s (timeouts; the events calls go on), the LED set
for m in usb-common usbcore udc-core dummy_hcd gadgetfs; do insmod /modules/\$m.ko || echo "VMTEST insmod \$m failed"; done
mkdir -p /dev/gadget && mount -t gadgetfs gadgetfs /dev/gadget && echo "VMTEST gadgetfs mounted"
/usr/bin/kinect_motor_gadget 0 -793 205 30 /tmp/motor-hang > /tmp/t7.gadget 2>&1 & GD=\$!
for i in \$(seq 1 100); do grep -qs 02b0 /sys/bus/usb/devices/*/idProduct && break; sleep 0.1; done
grep -qs 02b0 /sys/bus/usb/devices/*/idProduct && echo "VMTEST t7 motor enumerated"
/usr/bin/kp_motor_probe 4 1.5 2.5 /tmp/motor-hang > /tmp/t7.json 2> /tmp/t7.err; echo "VMTEST t7 rc=\$?"
kill \$GD
for f in /tmp/*.can /tmp/*.jsonl /tmp/*.err /tmp/*.led /tmp/t7.json /tmp/t7.gadget; do
  echo "VMTEST-FILE-BEGIN \$(basename \$f)"; cat \$f; echo "VMTEST-FILE-END"
done
echo VMTEST-DONE
poweroff -f
INIT
chmod +x "$root/init"
(cd "$root" && find . | cpio -o -H newc 2>/dev/null | gzip -1 > "$work/initramfs.cpio.gz")

echo "vm-test: booting $kver under qemu (tcg)"
timeout 240 qemu-system-x86_64 -accel tcg -m 768 -smp 1 -nodefaults -nographic -no-reboot \
  -kernel "$kdir/boot/vmlinuz-$kver" -initrd "$work/initramfs.cpio.gz" \
  -append "console=ttyS0 panic=-1 quiet loglevel=3" -serial stdio < /dev/null > "$work/console.log" 2>&1 || true
grep -q VMTEST-DONE "$work/console.log" || { echo "vm-test: the guest did not finish"; tail -40 "$work/console.log"; exit 1; }
grep "^VMTEST [a-z]" "$work/console.log" | tr -d '\r'
/usr/bin/python3 "$src/tests/vm/check_vm.py" "$work/console.log" "$src/include/kinect_perception_can.dbc" "$work/files"
