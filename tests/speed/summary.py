#!/usr/bin/env python3
"""Summarises kp_speed's Google Benchmark JSON (and callgrind dumps) into one report (docs/performance.md)."""
import argparse
import glob
import json
import re
import sys

# Published single-core 7-zip MIPS (../shared/reference/performance.md): this machine kind and a Pi 4.
MIPS_HERE, MIPS_PI4 = 3176.0, 1800.0
PI4_HZ = 1.8e9
FRAME_BUDGET_US = 1e6 / 30.0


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


def load_callgrind(directory, count):
    per_frame = {}
    for path in glob.glob(f"{directory}/callgrind.out*"):
        name, total = None, None
        with open(path) as f:
            for line in f:
                if line.startswith("desc: Trigger: Client Request: "):
                    name = line[len("desc: Trigger: Client Request: "):].strip()
                elif line.startswith("totals:") or line.startswith("summary:"):
                    total = int(line.split()[1])
        if name and total is not None:
            per_frame[name] = total // count
    return per_frame


def ratio(a, b):
    return round(a / b, 2) if a and b else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("speed_json")
    ap.add_argument("--callgrind-dir")
    ap.add_argument("--callgrind-count", type=int, default=10)
    args = ap.parse_args()
    context, frames = load_benchmarks(args.speed_json)
    instr = load_callgrind(args.callgrind_dir, args.callgrind_count) if args.callgrind_dir else {}
    report = {"build": "bench preset: -O3 -march=x86-64-v3, one core",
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
        if name in instr:
            n = instr[name]
            r["instructions_per_frame"] = n
            r["pi4_estimate"] = {
                "scaled_by_7zip_mips_us": round(frame["median_us"] * MIPS_HERE / MIPS_PI4, 1),
                "at_1_instruction_per_cycle_us": round(n / PI4_HZ * 1e6, 1),
            }
            r["pi4_estimate"]["share_of_one_core_at_30hz"] = round(
                max(r["pi4_estimate"].values()) / FRAME_BUDGET_US, 3)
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
    report["targets_from"] = "paired ratios where a pair ran, else ratios of separate medians"
    report["targets_on_simulated_frames"] = {
        k: ("met" if not any(v) else "missed on " + ", ".join(x for x in v if x)) for k, v in targets.items()}
    json.dump(report, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
