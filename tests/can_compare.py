"""Decodes a candump -L log with the DBC (python3-can + python3-canmatrix) and compares it with JSON Lines."""
import logging

logging.disable(logging.WARNING)  # canmatrix announces the formats it lacks
import can  # noqa: E402
import canmatrix  # noqa: E402
import canmatrix.formats  # noqa: E402

CLASSES = ["pawn", "two_pawns", "king", "king_on_pawn", "king_on_two_pawns", "robot"]


def decode_log(log_path, dbc_path):
    """Returns (messages, statuses): one dict per FRAME header with its detections, and every STATUS."""
    db = canmatrix.formats.loadp_flat(dbc_path)
    decoded, statuses = [], []
    for msg in can.CanutilsLogReader(log_path):
        if msg.is_error_frame:
            continue
        fr = db.frame_by_id(canmatrix.ArbitrationId(msg.arbitration_id))
        if fr is None:
            continue  # not ours (poses we sent ourselves are ours too: KP_POSE is in the DBC)
        assert len(msg.data) == fr.size, "%s: %d bytes, the DBC says %d" % (fr.name, len(msg.data), fr.size)
        sig = {k: v.phys_value for k, v in fr.decode(bytearray(msg.data)).items()}
        if fr.name == "KP_STATUS":
            statuses.append(sig)
        elif fr.name == "KP_FRAME":
            decoded.append({"header": sig, "pos": [], "rel": [], "near": []})
        elif fr.name in ("KP_DET_POS", "KP_DET_REL", "KP_DET_NEAR") and decoded:
            decoded[-1][{"KP_DET_POS": "pos", "KP_DET_REL": "rel", "KP_DET_NEAR": "near"}[fr.name]].append(sig)
    return decoded, statuses


def compare(frames, decoded, max_detections=20):
    """frames: JSON objects per frame; decoded: from decode_log. Returns (detections compared, errors)."""
    errors = []

    def close(what, a, b, tol):
        if abs(float(a) - float(b)) > tol:
            errors.append("%s: CAN %s, JSON %s" % (what, a, b))

    if len(decoded) != len(frames):
        errors.append("%d FRAME messages for %d JSON frames" % (len(decoded), len(frames)))
    compared = 0
    for k, (f, d) in enumerate(zip(frames, decoded)):
        dets = f["detections"][:max_detections]
        if int(d["header"]["count"]) != len(dets) or int(d["header"]["sequence"]) != f["frame"] % 256:
            errors.append("frame %d: header %s" % (k, d["header"]))
            continue
        if len(d["pos"]) != len(dets) or len(d["rel"]) != len(dets):
            errors.append("frame %d: %d/%d detection messages for %d" % (k, len(d["pos"]), len(d["rel"]), len(dets)))
            continue
        robots = 0
        for i, j in enumerate(dets):
            p, r = d["pos"][i], d["rel"][i]
            where = "frame %d detection %d" % (k, i)
            if int(p["index"]) != i or int(r["index"]) != i or int(p["sequence"]) != f["frame"] % 4:
                errors.append(where + ": index/sequence")
            if CLASSES[int(p["class"])] != j["class"]:
                errors.append("%s: class %s vs %s" % (where, CLASSES[int(p["class"])], j["class"]))
            close(where + " x_mm", p["x"], j.get("x_mm", j["robot_x_mm"]), 0.51)
            close(where + " y_mm", p["y"], j.get("y_mm", j["robot_y_mm"]), 0.51)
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
    return compared, errors
