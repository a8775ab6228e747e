#!/usr/bin/python3
"""E2E: renders small bench sets with every sensor and robot effect on, benches them, and asserts minimum
recall / precision (below the measured values with a margin, above the paper's 84.4 / 87.4 / 83.5 %).

usage: bench_check.py BINARY WORKDIR [EMULATOR...]
"""
import json
import os
import shutil
import subprocess
import sys

MIN = {"paper-pawns": (0.95, 0.97), "paper-kings": (0.95, 0.97), "paper-stacks": (0.90, 0.90), "walls": (0.90, 0.95),
       "moving": (0.90, 0.97), "occlusion": (0.60, 0.97)}
MIN_CLASS_ACCURACY = {"occlusion": 0.97, "moving": 0.97}


def main():
    binary, work = sys.argv[1], sys.argv[2]
    run = sys.argv[3:] + [binary]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    for name in MIN:
        subprocess.run(run + ["simulate", "--scene-set", name, "--seed", "5", "--constellations", "3", "--frames", "3",
                              "--out", os.path.join(work, name)], check=True, stderr=subprocess.DEVNULL)
    out = os.path.join(work, "bench.json")
    table = subprocess.run(run + ["bench"] + [os.path.join(work, n) for n in MIN] + ["--json", out], check=True,
                           capture_output=True, text=True).stdout
    print(table)
    results = {s["set"]: s for s in json.load(open(out))["sets"]}
    bad = 0
    for name, (min_recall, min_precision) in MIN.items():
        s = results.get(name)
        ok = (s is not None and s["recall"] >= min_recall and s["precision"] >= min_precision and
              s["class_accuracy"] >= MIN_CLASS_ACCURACY.get(name, 0.0))
        print("%s %s: recall %.3f (>= %.2f), precision %.3f (>= %.2f)" %
              ("ok  " if ok else "FAIL", name, s["recall"] if s else 0, min_recall, s["precision"] if s else 0,
               min_precision))
        bad += 0 if ok else 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
