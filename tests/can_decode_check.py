#!/usr/bin/python3
"""End-to-end check: a replay's candump -L log, decoded with the DBC by python3-canmatrix, matches its JSON.

usage: can_decode_check.py BINARY DEV_BINARY DBC WORKDIR [EMULATOR...]
"""
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from can_compare import compare, decode_log  # noqa: E402


def main():
    binary, dev, dbc, work = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
    run, run_dev = sys.argv[5:] + [binary], sys.argv[5:] + [dev]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    dump, out, log = os.path.join(work, "demo"), os.path.join(work, "out.jsonl"), os.path.join(work, "out.log")
    subprocess.run(run_dev + ["simulate", "--scene-set", "demo", "--seed", "3", "--frames", "5", "--out", dump],
                   check=True, stderr=subprocess.DEVNULL)
    subprocess.run(run + ["replay", dump, "--pose", "1500,150,90", "--out", out, "--can-log", log], check=True,
                   stderr=subprocess.DEVNULL)
    frames = [json.loads(line) for line in open(out)]
    decoded, statuses = decode_log(log, dbc)
    compared, errors = compare(frames, decoded)
    if len(statuses) != len(frames):
        errors.append("%d STATUS messages for %d frames" % (len(statuses), len(frames)))
    for e in errors[:20]:
        print("MISMATCH", e)
    print("compared %d detections in %d frames: %d mismatches" % (compared, len(frames), len(errors)))
    return 1 if errors or compared == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
