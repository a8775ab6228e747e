#!/usr/bin/env python3
"""Summarises kp_speed's Google Benchmark JSON (and callgrind dumps) into one report (docs/performance.md)."""
import argparse
import glob
import json
import re
import sys

# Published single-core 7-zip MIPS (../shared/reference/performance.md): this machine kind and a Pi 4.
MIPS_HERE, MIPS_PI4 = 3176.0, 1800.0
# The robot's boards, at a stated one instruction per cycle: Pi 4 (Cortex-A72, 1.8 GHz), Pi 5 (A76, 2.4 GHz).
BOARDS_HZ = {"pi4_cortex_a72_1800mhz": 1.8e9, "pi5_cortex_a76_2400mhz": 2.4e9}
FRAME_BUDGET_US = 1e6 / 30.0
STAGES = ("floor", "filter", "label", "classify", "can")


def load_benchmarks(path):
    with open(path) as f:
        data = json.load(f)
    out = {}
    for b in data["benchmarks"]:
        m = re.match(r"([^/]+)/([^/]+)/", b["name"])
        if not m:
            continue
        what, frame = m.groups()
        if what.startswith("pair."):
            out.setdefault(frame, {})[what] = {
                "a_median_us": round(b["a_median_us"], 1),
                "b_median_us": round(b["b_median_us"], 1),
                "ratio_median": round(b["ratio_median"], 2),
                "iterations": b.get("iterations"),
            }
            continue
        out.setdefault(frame, {})[what] = {
            "median_us": round(b["median_us"], 1),
            "p99_us": round(b["p99_us"], 1),
            **{k: b[k] for k in ("clusters", "mask_pixels", "detections", "can_frames") if k in b},
        }
    return data.get("context", {}), out


def load_counts(specs):
    """{build: {frame: {stage: instructions}}} and {build: kernels} from NAME=FILE arguments
    (tests/speed/icount.py's output)."""
    out, kernels = {}, {}
    for spec in specs:
        name, path = spec.split("=", 1)
        with open(path) as f:
            data = json.load(f)
        out[name], kernels[name] = data["frames"], data["kernels"]
    return out, kernels


def ratio(a, b):
    return round(a / b, 2) if a and b else None


def instructions(r, name, counts, frame):
    """The per-build counts of one frame, their ratios to the AVX2 build, and the boards' estimates."""
    per = {build: c[name] for build, c in counts.items() if name in c}
    if not per:
        return
    r["instructions"] = per
    if "avx2" in per:
        r["instructions_over_avx2"] = {
            build: {k: ratio(v.get(k), per["avx2"].get(k)) for k in ("frame",) + STAGES if k != "can"}
            for build, v in per.items() if build != "avx2"}
    if "arm64" in per:
        r["boards_at_1_instruction_per_cycle"] = {
            board: {"us": round(per["arm64"]["frame"] / hz * 1e6, 1),
                    "share_of_one_core_at_30hz": round(per["arm64"]["frame"] / hz * 1e6 / FRAME_BUDGET_US, 3)}
            for board, hz in BOARDS_HZ.items()}
    if frame.get("median_us"):
        r["pi4_scaled_by_7zip_mips_us"] = round(frame["median_us"] * MIPS_HERE / MIPS_PI4, 1)


def count_targets(r, targets):
    """The instruction-count targets of one simulated frame (docs/performance.md)."""
    over = r.get("instructions_over_avx2", {})
    arm, base = over.get("arm64"), over.get("baseline")
    checks = {}
    if arm:
        checks["arm64 frame <= 1.6x avx2"] = arm["frame"] <= 1.6
        checks["arm64 each stage <= 2.5x avx2"] = all(arm[k] <= 2.5 for k in STAGES if k != "can")
        checks["pi4 <= 11 % of one core at 30 Hz"] = (
            r["boards_at_1_instruction_per_cycle"]["pi4_cortex_a72_1800mhz"]["share_of_one_core_at_30hz"] <= 0.11)
    if base:
        checks["baseline x86-64 frame <= 2.0x avx2"] = base["frame"] <= 2.0
    if over.get("default"):
        checks["default x86-64 build frame <= 1.25x avx2"] = over["default"]["frame"] <= 1.25
    for k, ok in checks.items():
        targets.setdefault(k, []).append(None if ok else r["name"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("speed_json")
    ap.add_argument("--counts", action="append", default=[], metavar="BUILD=FILE")
    args = ap.parse_args()
    context, frames = load_benchmarks(args.speed_json)
    counts, kernels = load_counts(args.counts)
    report = {"build": "times: bench preset (-O3 -march=x86-64-v3), one core; instructions: "
                       "avx2 = bench preset, default = release as it runs on this CPU, baseline = release with "
                       "KP_SIMD=baseline (x86-64, SSE2), arm64 = release for aarch64 (the robot's), counted per "
                       "frame and per stage by kp_icount",
              "kernels": kernels,
              "machine": {k: context.get(k) for k in ("host_name", "num_cpus", "mhz_per_cpu", "load_avg")},
              "frames": {}}
    targets = {}
    for name, b in frames.items():
        frame = b.get("frame", {})
        sp = b.get("peer.opencv_spaghetti", {})
        label = b.get("stage.label", {})
        occ = b.get("peer.pcl_organized_cc", {})
        euc = b.get("peer.pcl_euclidean", {})
        r = {
            "mask_pixels": frame.get("mask_pixels"),
            "detections": frame.get("detections"),
            "frame": {k: frame.get(k) for k in ("median_us", "p99_us")},
            "stages": {k.split(".", 1)[1]: {"median_us": v["median_us"], "p99_us": v["p99_us"]}
                       for k, v in b.items() if k.startswith("stage.")},
            "peers": {k.split(".", 1)[1]: {"median_us": v["median_us"], "p99_us": v["p99_us"]}
                      for k, v in b.items() if k.startswith("peer.")},
            # each pair ran both sides in every iteration (alternating which first): the median of the
            # per-iteration ratios, which the machine's drift does not move as it moves separate medians
            "paired": {k.split(".", 1)[1]: {"ours_median_us": v["a_median_us"], "peer_median_us": v["b_median_us"],
                                            "peer_over_ours": v["ratio_median"], "iterations": v["iterations"]}
                       for k, v in b.items() if k.startswith("pair.")},
            "ratios": {
                "frame_over_spaghetti": ratio(frame.get("median_us"), sp.get("median_us")),
                "label_over_spaghetti": ratio(label.get("median_us"), sp.get("median_us")),
                "pcl_organized_cc_over_label": ratio(occ.get("median_us"), label.get("median_us")),
                "pcl_organized_cc_over_frame": ratio(occ.get("median_us"), frame.get("median_us")),
                "pcl_euclidean_over_frame": ratio(euc.get("median_us"), frame.get("median_us")),
            },
        }
        instructions(r, name, counts, frame)
        report["frames"][name] = r
        pr = r["paired"]
        def inv(key):  # ours over the peer, from a pair
            v = pr.get(key, {}).get("peer_over_ours")
            return round(1.0 / v, 2) if v else None
        r["paired_ratios"] = {
            "frame_over_spaghetti": inv("frame_vs_spaghetti"),
            "label_over_spaghetti": inv("label_vs_spaghetti"),
            "pcl_organized_cc_over_label": pr.get("label_vs_pcl_organized_cc", {}).get("peer_over_ours"),
            "pcl_euclidean_over_frame": pr.get("frame_vs_pcl_euclidean", {}).get("peer_over_ours"),
        }
        if name.startswith("sim-"):
            ra = dict(r["ratios"])
            ra.update({k: v for k, v in r["paired_ratios"].items() if v is not None})
            checks = {
                "frame <= 2x spaghetti": ra["frame_over_spaghetti"] is not None and ra["frame_over_spaghetti"] <= 2,
                "label <= 1x spaghetti": ra["label_over_spaghetti"] is not None and ra["label_over_spaghetti"] <= 1,
                "label >= 3x faster than pcl organized cc":
                    ra["pcl_organized_cc_over_label"] is not None and ra["pcl_organized_cc_over_label"] >= 3,
                "frame p99 < 2000 us": frame.get("p99_us", 1e9) < 2000,
            }
            if ra["pcl_euclidean_over_frame"] is not None:
                checks["frame >= 1000x faster than pcl euclidean"] = ra["pcl_euclidean_over_frame"] >= 1000
            for k, ok in checks.items():
                targets.setdefault(k, []).append(name if not ok else None)
            r["name"] = name
            count_targets(r, targets)
            del r["name"]
    report["targets_from"] = "paired ratios where a pair ran, else ratios of separate medians"
    report["targets_on_simulated_frames"] = {
        k: ("met" if not any(v) else "missed on " + ", ".join(x for x in v if x)) for k, v in targets.items()}
    json.dump(report, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
