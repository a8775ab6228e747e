#!/usr/bin/python3
"""Checks what the VM test captured (console.log with VMTEST-FILE blocks). usage: check_vm.py CONSOLE DBC OUTDIR"""
import json
import os
import re
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from can_compare import compare, decode_log  # noqa: E402


def split_files(console, outdir):
    os.makedirs(outdir, exist_ok=True)
    name, lines, files = None, [], {}
    for raw in open(console, errors="replace"):
        line = raw.rstrip("\r\n")
        m = re.match(r"VMTEST-FILE-BEGIN (\S+)", line)
        if m:
            name, lines = m.group(1), []
        elif line.startswith("VMTEST-FILE-END") and name:
            path = os.path.join(outdir, name)
            with open(path, "w") as f:
                f.write("\n".join(lines) + ("\n" if lines else ""))
            files[name] = path
            name = None
        elif name:
            lines.append(line)
    return files


def main():
    console, dbc, outdir = sys.argv[1:4]
    files = split_files(console, outdir)
    text = open(console, errors="replace").read()
    failures = []

    def check(ok, what):
        print(("ok    " if ok else "FAIL  ") + what)
        if not ok:
            failures.append(what)

    for t in ("t1", "t2a", "t2b", "t3", "t4", "t5"):
        check("VMTEST %s rc=0" % t in text, "%s: the firmware exited 0" % t)
    # 1: every frame processed; the captured bus traffic decodes to the JSON detections
    t1 = [json.loads(l) for l in open(files["t1.jsonl"])]
    check(len(t1) == 10, "t1: 10 depth frames processed (%d)" % len(t1))
    decoded, statuses = decode_log(files["t1.can"], dbc)
    compared, errors = compare(t1, decoded)
    for e in errors[:10]:
        print("      ", e)
    check(compared >= 50 and not errors, "t1: %d detections decoded from vcan0 with the DBC match the JSON" % compared)
    check(len(statuses) >= 5, "t1: %d status messages" % len(statuses))
    # 2: poses sent with cansend put the king at field x 1300, then 100 mm further
    kings = {}
    for t in ("t2a", "t2b"):
        xs = [d["x_mm"] for f in (json.loads(l) for l in open(files[t + ".jsonl"])) for d in f["detections"]
              if d["class"] == "king" and "x_mm" in d]
        kings[t] = sum(xs) / len(xs) if xs else None
        check(len(xs) >= 5, "%s: %d frames with the CAN pose" % (t, len(xs)))
    if kings["t2a"] is not None and kings["t2b"] is not None:
        check(abs(kings["t2a"] - 1300) < 15, "t2a: king at field x %.1f (1300)" % kings["t2a"])
        check(abs(kings["t2b"] - kings["t2a"] - 100) < 15,
              "t2b: king moved by %.1f mm with the pose (100)" % (kings["t2b"] - kings["t2a"]))
    # 3: throttled bus: all frames processed, the drops counted
    t3 = [json.loads(l) for l in open(files["t3.jsonl"])]
    check(len(t3) == 10, "t3: all 10 frames processed on the throttled bus (%d)" % len(t3))
    err3 = open(files["t3.err"]).read()
    m = re.search(r"CAN: (\d+) sent, (\d+) queue full, (\d+) dropped", err3)
    check(m is not None and (int(m.group(2)) > 0 or int(m.group(3)) > 0),
          "t3: the full queue was counted (%s)" % (m.group(0) if m else err3.strip()[-200:]))
    # 4: the bus-off error frame shows in the status and the counters
    _, st4 = decode_log(files["t4.can"], dbc)
    flagged = [s for s in st4 if int(s["flags"]) & 0x20]
    check(len(st4) >= 30 and len(flagged) >= 1,
          "t4: %d status messages, %d with the bus-error flag" % (len(st4), len(flagged)))
    check(all(int(s["sensor"]) == 1 for s in st4[:-1]), "t4: sensor state 'none' without a Kinect")
    check(bool(st4) and int(st4[-1]["sensor"]) == 4 and not int(st4[-1]["flags"]) & 0x10,
          "t4: after SIGTERM a last STATUS on vcan0 says stopped, enabled 0")
    check("1 bus-off" in open(files["t4.err"]).read(), "t4: one bus-off counted")
    # 5: the interface down and up, then deleted and added again: the socket is reopened both times, detections
    # reach the bus again within 30 STATUS cycles of each return (candump's own times), the loss is counted
    err5 = open(files["t5.err"]).read()
    check(err5.count("CAN interface vcan0 lost") == 2 and err5.count("CAN interface vcan0 is back") == 2,
          "t5: the interface was lost twice and reopened twice")
    msgs = []  # (time s, id, data bytes)
    for line in open(files["t5.can"]):
        m = re.match(r"\((\d+\.\d+)\) \S+ ([0-9A-F]{3})#([0-9A-F]*)", line.strip())
        if m:
            msgs.append((float(m.group(1)), int(m.group(2), 16), bytes.fromhex(m.group(3))))
    starts = [t for t, i, d in msgs if i == 0x7F0]
    marks = [t for t, i, d in msgs if i == 0x7F1]
    check(len(marks) == 2 and len(starts) == 2, "t5: both losses and returns marked on the bus (%d, %d)"
          % (len(starts), len(marks)))
    for k, (start, mark) in enumerate(zip(starts, marks)):
        after = [t for t, i, d in msgs if i == 0x20A and t > mark]
        delay = after[0] - mark if after else None
        check(delay is not None and delay <= 30 / 30.0,
              "t5: detections on the bus again %s s after return %d (at most 30 STATUS cycles, 1 s)"
              % ("%.3f" % delay if delay is not None else "never", k + 1))
        before = [d for t, i, d in msgs if i == 0x208 and t < start]  # (the firmware may be back before the mark)
        later = [d for t, i, d in msgs if i == 0x208 and t > mark]
        if before and later:
            lost = (later[0][6] - before[-1][6]) % 256
            check(lost > 0, "t5: %d CAN frames lost during outage %d counted on STATUS" % (lost, k + 1))
        else:
            check(False, "t5: STATUS before and after outage %d" % (k + 1))
    print("vm-test: %d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
