#!/usr/bin/env python3
"""Instructions per run of the whole frame and of each stage, from kp_icount's marker list and a counter's
output: the interval lines of tests/speed/qemu_icount.c (--qemu FILE) or callgrind's dumps (--callgrind DIR,
one dump per frame and stage, named FRAME/STAGE). Prints {"kernels": ..., "frames": {FRAME: {STAGE: N}}}.
With --profile FILE --binary BIN (the plugin's profile= output) it prints instructions per function instead."""
import argparse
import bisect
import glob
import json
import subprocess
import sys


def from_qemu(path):
    counts = {}
    with open(path) as f:
        for line in f:
            parts = line.split()
            if len(parts) == 3 and parts[0] == "interval":
                counts[parts[1]] = int(parts[2])
    return counts


def from_callgrind(directory, markers):
    by_name = {f"{frame}/{what}": mark for mark, (frame, what) in markers.items()}
    counts = {}
    for path in glob.glob(f"{directory}/callgrind.out*"):
        name, total = None, None
        with open(path) as f:
            for line in f:
                if line.startswith("desc: Trigger: Client Request: "):
                    name = line[len("desc: Trigger: Client Request: "):].strip()
                elif line.startswith(("totals:", "summary:")):
                    total = int(line.split()[1])
        if name in by_name and total is not None:
            counts[by_name[name]] = total
    return counts


def profile(path, binary, anchor, nm, top):
    """Instructions per function of BIN, from the per-block counts, largest first."""
    syms = []
    for line in subprocess.run([nm, "-C", "--defined-only", "-n", binary], capture_output=True, text=True,
                               check=True).stdout.splitlines():
        parts = line.split(" ", 2)
        if len(parts) == 3 and parts[1] in "tTwW":
            syms.append((int(parts[0], 16), parts[2]))
    starts = [a for a, _ in syms]
    base = int(anchor, 16) - next(a for a, n in syms if n.startswith("kp::(anonymous namespace)::count_all("))
    per = {}
    with open(path) as f:
        for line in f:
            address, executed = line.split()
            k = bisect.bisect_right(starts, int(address, 16) - base) - 1
            name = syms[k][1] if k >= 0 else "?"
            per[name] = per.get(name, 0) + int(executed)
    total = sum(per.values())
    for name, n in sorted(per.items(), key=lambda kv: -kv[1])[:top]:
        print(f"{n:>14} {100.0 * n / total:5.1f} %  {name[:150]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("markers", help="kp_icount's standard output")
    ap.add_argument("--qemu")
    ap.add_argument("--callgrind")
    ap.add_argument("--profile")
    ap.add_argument("--binary")
    ap.add_argument("--nm", default="aarch64-linux-gnu-nm")
    ap.add_argument("--top", type=int, default=40)
    args = ap.parse_args()
    with open(args.markers) as f:
        run = json.load(f)
    if args.profile:
        return profile(args.profile, args.binary, run["anchor"], args.nm, args.top)
    markers = run["markers"]
    counts = from_qemu(args.qemu) if args.qemu else from_callgrind(args.callgrind, markers)
    frames = {}
    for mark, (frame, what) in markers.items():
        if mark not in counts:
            sys.exit(f"icount.py: no count for {frame}/{what}")
        frames.setdefault(frame, {})[what] = counts[mark] // run["count"]
    json.dump({"kernels": run["kernels"], "frames": frames}, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
