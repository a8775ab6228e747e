#!/usr/bin/python3
"""E2E: renders small bench sets with every sensor and robot effect on (per-device calibration error too),
benches them, and asserts minimum recall / precision / class accuracy (below the measured values with a margin,
above the paper's 84.4 / 87.4 / 83.5 %); benches them again with each constellation's Kinect calibrated from its
calibration dump and asserts the median position error of the paper-like sets.

usage: bench_check.py DEV_BINARY WORKDIR [EMULATOR...]
"""
import json
import os
import shutil
import subprocess
import sys

MIN = {"paper-pawns": (0.95, 0.97), "paper-kings": (0.95, 0.97), "paper-stacks": (0.90, 0.90), "walls": (0.90, 0.95),
       "moving": (0.90, 0.97), "occlusion": (0.60, 0.97), "enemy": (0.90, 0.97), "clutter": (0.90, 0.97)}
MIN_CLASS_ACCURACY = {"occlusion": 0.97, "moving": 0.97, "enemy": 0.97, "clutter": 0.97}
# the bench's own occlusion set (seed 1, 5 constellations; 2 frames each: its misses are per constellation):
# recall of elements at least half visible, with no misclassification (measured: 97.5 %, 100 %; 91.9 % without
# the occlusion test)
OCCLUSION_MIN_RECALL = 0.96
# the debris set (tuning seed 1, 5 constellations x 2 frames): precision of game-element detections (measured
# 96.6 %; 91.0 % without the straight-faces test) and recall (measured 94.8 %; 86.0 % without the split of
# touching elements)
DEBRIS_MIN_ELEMENT_PRECISION = 0.95
DEBRIS_MIN_RECALL = 0.92
# the tracking set (tuning seed 1, 2 constellations x 60 frames, three robots driving): the tracks' velocity
# error median and p90 (measured 28 and 72 mm/s; 88 and 315 with the nearest point plus half the width as the
# centre), id switches per 100 robot frames (measured 0) and the starts of motion right within 5 frames
# (measured 3 of 3)
TRACKING_MAX_VELOCITY_ERROR = (50.0, 120.0)
TRACKING_MAX_ID_SWITCHES = 1.0
TRACKING_MIN_STARTS_WITHIN = 2
# calibrated: median position error (mm) at most
MAX_MEDIAN_CALIBRATED = {"paper-pawns": 10.0, "paper-kings": 10.0, "paper-stacks": 10.0}


def main():
    binary, work = sys.argv[1], sys.argv[2]
    run = sys.argv[3:] + [binary]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    # under an emulator (the arm64 cross run) rendering is ~20x slower: fewer constellations and frames
    size = ["--constellations", "2", "--frames", "2"] if sys.argv[3:] else ["--constellations", "3", "--frames", "3"]
    for name in MIN:
        subprocess.run(run + ["simulate", "--scene-set", name, "--seed", "5"] + size + [
                              "--out", os.path.join(work, name)], check=True, stderr=subprocess.DEVNULL)
    out = os.path.join(work, "bench.json")
    table = subprocess.run(run + ["bench"] + [os.path.join(work, n) for n in MIN] + ["--json", out], check=True,
                           capture_output=True, text=True).stdout
    print(table)
    results = {s["set"]: s for s in json.load(open(out))["sets"]}
    cal_out = os.path.join(work, "bench-calibrated.json")
    print(subprocess.run(run + ["bench", "--calibrate"] + [os.path.join(work, n) for n in MAX_MEDIAN_CALIBRATED] +
                         ["--json", cal_out], check=True, capture_output=True, text=True).stdout)
    calibrated = {s["set"]: s for s in json.load(open(cal_out))["sets"]}
    bad = occlusion_check(run, work) + debris_check(run, work)
    if sys.argv[3:]:  # (90 renders of 640 x 480 per constellation: too slow under the emulator)
        print("skip tracking: not run under an emulator")
    else:
        bad += tracking_check(run, work)
    for name, limit in MAX_MEDIAN_CALIBRATED.items():
        s = calibrated.get(name)
        ok = s is not None and s["calibrated"] > 0 and s["position_error"]["median_mm"] <= limit
        print("%s %s calibrated: %d constellations, median position error %.1f mm (<= %.0f; nominal constants: "
              "%.1f mm)" % ("ok  " if ok else "FAIL", name, s["calibrated"] if s else 0,
                            s["position_error"]["median_mm"] if s else 0, limit,
                            results[name]["position_error"]["median_mm"] if name in results else 0))
        bad += 0 if ok else 1
    for name, (min_recall, min_precision) in MIN.items():
        s = results.get(name)
        ok = (s is not None and s["recall"] >= min_recall and s["precision"] >= min_precision and
              s["class_accuracy"] >= MIN_CLASS_ACCURACY.get(name, 0.0))
        print("%s %s: recall %.3f (>= %.2f), precision %.3f (>= %.2f), class accuracy %.3f (>= %.2f)" %
              ("ok  " if ok else "FAIL", name, s["recall"] if s else 0, min_recall, s["precision"] if s else 0,
               min_precision, s["class_accuracy"] if s else 0, MIN_CLASS_ACCURACY.get(name, 0.0)))
        bad += 0 if ok else 1
    return 1 if bad else 0


def bench_with_and_without(run, work, scene_set, *off_tomls):
    """Renders scene_set (seed 1, 5 constellations x 2 frames) and benches it with the defaults and with each
    configuration text of off_tomls; returns the set results, the defaults' first."""
    dump = os.path.join(work, scene_set + "-seed1")
    subprocess.run(run + ["simulate", "--scene-set", scene_set, "--seed", "1", "--constellations", "5", "--frames",
                          "2", "--out", dump], check=True, stderr=subprocess.DEVNULL)
    configs = [[]]
    for k, off_toml in enumerate(off_tomls):
        off_cfg = os.path.join(work, "%s-off%d.toml" % (scene_set, k))
        with open(off_cfg, "w") as f:
            f.write(off_toml)
        configs.append(["--config", off_cfg])
    scores = []
    for extra in configs:
        out = os.path.join(work, scene_set + "-seed1.json")
        subprocess.run(run + ["bench", dump, "--json", out] + extra, check=True, capture_output=True)
        scores.append(json.load(open(out))["sets"][0])
    return scores


def occlusion_check(run, work):
    """The occlusion target on the bench's own set, and the same set with the occlusion test off."""
    on, off = bench_with_and_without(run, work, "occlusion", "[classify]\nocclusion = false\n")
    ok = on["recall"] >= OCCLUSION_MIN_RECALL and on["class_accuracy"] >= 1.0 and on["precision"] >= 0.99
    ok = ok and off["recall"] < on["recall"]
    print("%s occlusion seed 1: recall %.3f (>= %.2f; %.3f without the occlusion test), class accuracy %.3f "
          "(= 1), precision %.3f (>= 0.99)" % ("ok  " if ok else "FAIL", on["recall"], OCCLUSION_MIN_RECALL,
                                                off["recall"], on["class_accuracy"], on["precision"]))
    return 0 if ok else 1


def debris_check(run, work):
    """Boxes, bags and lying figures: the game-element precision, lower without the straight-faces test; the
    recall (a pawn touches a box in each constellation), lower without the split along the socket slice."""
    on, no_faces, no_split = bench_with_and_without(
        run, work, "debris", "[classify]\nmin_faces_ratio = 0.0\nmin_faces_ratio_cut = 0.0\n",
        "[classify]\ntouching = false\n")
    ok = on["element_precision"] >= DEBRIS_MIN_ELEMENT_PRECISION
    ok = ok and no_faces["element_precision"] < on["element_precision"]
    print("%s debris seed 1: game-element precision %.3f (>= %.2f; %.3f without the straight-faces test)" %
          ("ok  " if ok else "FAIL", on["element_precision"], DEBRIS_MIN_ELEMENT_PRECISION,
           no_faces["element_precision"]))
    ok_recall = on["recall"] >= DEBRIS_MIN_RECALL and no_split["recall"] < on["recall"]
    print("%s debris seed 1: recall %.3f (>= %.2f; %.3f without the split of touching elements)" %
          ("ok  " if ok_recall else "FAIL", on["recall"], DEBRIS_MIN_RECALL, no_split["recall"]))
    return 0 if ok and ok_recall else 1


def tracking_check(run, work):
    """Robots driving paths while we drive: the tracks' velocity error, id switches and starts of motion, with
    the default centre (the shifted centroid) and, for comparison, the nearest point plus half the width."""
    dump = os.path.join(work, "tracking-seed1")
    subprocess.run(run + ["simulate", "--scene-set", "tracking", "--seed", "1", "--constellations", "2", "--frames",
                          "60", "--out", dump], check=True, stderr=subprocess.DEVNULL)
    nearest = os.path.join(work, "tracking-nearest.toml")
    with open(nearest, "w") as f:
        f.write('[track]\ncentre = "nearest_plus_half_width"\n')
    scores = []
    for extra in ([], ["--config", nearest]):
        out = os.path.join(work, "tracking-seed1.json")
        subprocess.run(run + ["bench", dump, "--json", out] + extra, check=True, capture_output=True)
        scores.append(json.load(open(out))["sets"][0]["tracking"])
    t, n = scores
    v = t["velocity_error"]
    ok = (v["median_mm_s"] <= TRACKING_MAX_VELOCITY_ERROR[0] and v["p90_mm_s"] <= TRACKING_MAX_VELOCITY_ERROR[1] and
          t["id_switches_per_100"] <= TRACKING_MAX_ID_SWITCHES and
          t["starts_within_5_frames"] >= TRACKING_MIN_STARTS_WITHIN and
          n["velocity_error"]["median_mm_s"] > v["median_mm_s"])
    print("%s tracking seed 1: velocity error median %.0f mm/s (<= %.0f; %.0f with the nearest point), p90 %.0f "
          "(<= %.0f), %.2f id switches per 100 frames (<= %.1f), %d of %d starts right within 5 frames (>= %d)" %
          ("ok  " if ok else "FAIL", v["median_mm_s"], TRACKING_MAX_VELOCITY_ERROR[0],
           n["velocity_error"]["median_mm_s"], v["p90_mm_s"], TRACKING_MAX_VELOCITY_ERROR[1],
           t["id_switches_per_100"], TRACKING_MAX_ID_SWITCHES, t["starts_within_5_frames"], t["motion_starts"],
           TRACKING_MIN_STARTS_WITHIN))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
