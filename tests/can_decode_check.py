#!/usr/bin/python3
"""End-to-end check: a replay's candump -L log, decoded with the DBC by python3-canmatrix, matches its JSON.

usage: can_decode_check.py BINARY DBC WORKDIR [EMULATOR...]
"""
import json
import logging
import os
import shutil
import subprocess
import sys

logging.disable(logging.WARNING)  # canmatrix announces the formats it lacks
import can  # noqa: E402  (python3-can: can.CanutilsLogReader)
import canmatrix  # noqa: E402
import canmatrix.formats  # noqa: E402

CLASSES = ["pawn", "two_pawns", "king", "king_on_pawn", "king_on_two_pawns", "robot"]


def main():
    binary, dbc, work = sys.argv[1], sys.argv[2], sys.argv[3]
    run = sys.argv[4:] + [binary]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    dump, out, log = os.path.join(work, "demo"), os.path.join(work, "out.jsonl"), os.path.join(work, "out.log")
    subprocess.run(run + ["simulate", "--scene-set", "demo", "--seed", "3", "--frames", "5", "--out", dump],
                   check=True, stderr=subprocess.DEVNULL)
    subprocess.run(run + ["replay", dump, "--pose", "1500,150,90", "--out", out, "--can-log", log], check=True,
                   stderr=subprocess.DEVNULL)
    frames = [json.loads(line) for line in open(out)]

    db = canmatrix.formats.loadp_flat(dbc)
    decoded = []  # per FRAME header: {"header": ..., "pos": [...], "rel": [...], "near": [...]}
    statuses = 0
    for msg in can.CanutilsLogReader(log):
        fr = db.frame_by_id(canmatrix.ArbitrationId(msg.arbitration_id))
        assert fr is not None, "id 0x%X is not in the DBC" % msg.arbitration_id
        assert len(msg.data) == fr.size, "%s: %d bytes, the DBC says %d" % (fr.name, len(msg.data), fr.size)
        sig = {k: v.phys_value for k, v in fr.decode(bytearray(msg.data)).items()}
        if fr.name == "KP_STATUS":
            statuses += 1
        elif fr.name == "KP_FRAME":
            decoded.append({"header": sig, "pos": [], "rel": [], "near": []})
        elif fr.name == "KP_DET_POS":
            decoded[-1]["pos"].append(sig)
        elif fr.name == "KP_DET_REL":
            decoded[-1]["rel"].append(sig)
        elif fr.name == "KP_DET_NEAR":
            decoded[-1]["near"].append(sig)

    errors = []

    def close(what, a, b, tol):
        if abs(float(a) - float(b)) > tol:
            errors.append("%s: CAN %s, JSON %s" % (what, a, b))

    if len(decoded) != len(frames) or statuses != len(frames):
        errors.append("%d FRAME and %d STATUS messages for %d JSON frames" % (len(decoded), statuses, len(frames)))
    compared = 0
    for k, (f, d) in enumerate(zip(frames, decoded)):
        dets = f["detections"][:20]
        if int(d["header"]["count"]) != len(dets) or int(d["header"]["sequence"]) != f["frame"] % 256:
            errors.append("frame %d: header %s" % (k, d["header"]))
            continue
        robots = 0
        for i, j in enumerate(dets):
            p, r = d["pos"][i], d["rel"][i]
            where = "frame %d detection %d" % (k, i)
            if int(p["index"]) != i or int(r["index"]) != i or int(p["sequence"]) != f["frame"] % 4:
                errors.append(where + ": index/sequence")
            if CLASSES[int(p["class"])] != j["class"]:
                errors.append("%s: class %s vs %s" % (where, CLASSES[int(p["class"])], j["class"]))
            close(where + " x_mm", p["x"], j["x_mm"], 0.51)
            close(where + " y_mm", p["y"], j["y_mm"], 0.51)
            close(where + " height_mm", p["height"], j["height_mm"], 0.51)
            close(where + " range_mm", r["range"], j["range_mm"], 0.51)
            close(where + " bearing_deg", r["bearing"], j["bearing_deg"], 0.0051)
            close(where + " radius_mm", r["radius"], j["radius_mm"], 0.51)
            close(where + " pixels", r["pixels"], min(j["pixels"], 255 * 64), 32.1)  # the field saturates
            if j["class"] == "robot":
                n = d["near"][robots]
                robots += 1
                close(where + " nearest_x_mm", n["nearest_x"], j["nearest_x_mm"], 0.51)
                close(where + " nearest_y_mm", n["nearest_y"], j["nearest_y_mm"], 0.51)
            compared += 1
    for e in errors[:20]:
        print("MISMATCH", e)
    print("compared %d detections in %d frames: %d mismatches" % (compared, len(frames), len(errors)))
    if compared == 0:
        print("nothing compared")
        return 1
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
