#!/usr/bin/python3
"""Replays the demo dump and the seven real frames and compares the JSON Lines and candump logs with digests.

The wall-time parts are masked first: "timing_us", the candump time column, STATUS.latency and FRAME.latency.
What is left depends only on the frames and the code, so a change that should not alter output (a move, a
split) must leave every digest as it was.

usage: replay_digests.py ROBOT_BINARY DEV_BINARY DIGEST_FILE WORKDIR [--update] [EMULATOR...]
"""
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys

BASE = 0x200
STATUS, FRAME = BASE + 0x08, BASE + 0x0A


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=600)
    return p.returncode, p.stdout


def strict_json(line):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(line, parse_constant=refuse)


def masked_jsonl(path):
    out = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            obj = strict_json(line)  # every line must be valid JSON (no nan, no inf)
            obj.pop("timing_us", None)
            out.append(json.dumps(obj, sort_keys=True))
    return "\n".join(out) + "\n"


def masked_candump(path):
    out = []
    for line in open(path):
        m = re.fullmatch(r"\((\d+\.\d+)\) (\S+) ([0-9A-F]{3})#([0-9A-F]*)\s*", line)
        if not m:
            raise ValueError(f"{path}: not a candump -L line: {line!r}")
        ident, data = int(m.group(3), 16), bytearray.fromhex(m.group(4))
        if ident == STATUS:
            data[2] &= 0x0F
            data[3] = 0
        elif ident == FRAME:
            data[4] = data[5] = 0
        out.append(f"{m.group(2)} {ident:03X}#{data.hex().upper()}")
    return "\n".join(out) + "\n"


def digest(text):
    return hashlib.sha256(text.encode()).hexdigest()


def main():
    robot, dev, digest_file, work = sys.argv[1:5]
    rest = sys.argv[5:]
    update = bool(rest) and rest[0] == "--update"
    emu = rest[1:] if update else rest
    src = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    real = os.path.normpath(os.path.join(src, "..", "shared", "data", "real-kinect"))
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    demo = os.path.join(work, "demo")
    rc, text = run(emu + [dev, "simulate", "--scene-set", "demo", "--seed", "1", "--frames", "10", "--out", demo])
    if rc != 0:
        sys.exit(f"simulate failed ({rc}):\n{text}")
    cases = [("demo", demo, ["--pose", "1500,150,90"])]
    for name in sorted(os.listdir(real)):
        if not os.path.isdir(os.path.join(real, name)):
            continue
        cases.append((name, os.path.join(real, name), []))
        cfg = "bugarena.toml" if name.startswith("bugarena") else "goodies-block1.toml"
        cases.append((name + "+" + cfg, os.path.join(real, name), ["--config", os.path.join(src, "tests", "data", cfg)]))
    got = {}
    for name, dump, extra in cases:
        jl, cl = os.path.join(work, name + ".jsonl"), os.path.join(work, name + ".log")
        rc, text = run(emu + [robot, "replay", dump, "--debug", "--out", jl, "--can-log", cl] + extra)
        if rc != 0:
            sys.exit(f"{name}: replay failed ({rc}):\n{text}")
        got[name] = (digest(masked_jsonl(jl)), digest(masked_candump(cl)))
    if len(cases) != 15:
        sys.exit(f"expected the demo and 7 real dumps (15 cases), found {len(cases)}")
    if update:
        with open(digest_file, "w") as f:
            f.write("# case, sha256 of the masked JSON Lines, sha256 of the masked candump log "
                    "(tests/replay_digests.py --update)\n")
            for name, (j, c) in got.items():
                f.write(f"{name} {j} {c}\n")
        print(f"wrote {len(got)} digests to {digest_file}")
        return
    want = {}
    for line in open(digest_file):
        if line.strip() and not line.startswith("#"):
            name, j, c = line.split()
            want[name] = (j, c)
    bad = [f"{n}: got {got.get(n)}, want {want.get(n)}" for n in sorted(set(got) | set(want)) if got.get(n) != want.get(n)]
    if bad:
        sys.exit("replay output changed:\n" + "\n".join(bad) + f"\n(outputs in {work})")
    print(f"{len(got)} replays identical to {digest_file}")


if __name__ == "__main__":
    main()
