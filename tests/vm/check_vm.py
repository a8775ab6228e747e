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


def read_can(path):
    """(time s, id, data bytes) of each classic frame in a candump -L log."""
    msgs = []
    for line in open(path):
        m = re.match(r"\((\d+\.\d+)\) \S+ ([0-9A-F]{3})#([0-9A-F]*)", line.strip())
        if m:
            msgs.append((float(m.group(1)), int(m.group(2), 16), bytes.fromhex(m.group(3))))
    return msgs


def lit_share(samples, t0, t1):
    """The share of the LED samples (uptime s, value) in [t0, t1) that read lit, and how many there were."""
    inside = [v for t, v in samples if t0 <= t < t1]
    return (sum(inside) / len(inside) if inside else -1.0), len(inside)


def check_motor(text, files, check):
    """7: the emulated motor: readings at 30 Hz with the counts it sends, none while it does not answer (those
    transfers time out, and the 10 ms events calls still return: a blocking transfer would hold them 100 ms),
    readings again after; the LED requests reach it."""
    check("VMTEST t7 motor enumerated" in text, "t7: the emulated motor 045e:02b0 enumerated")
    check("VMTEST t7 rc=0" in text, "t7: the probe ran (%s)" % open(files.get("t7.err", os.devnull)).read()[-300:])
    try:
        r = json.loads(open(files["t7.json"]).read())
        before, hung, after = r["phases"]
    except (KeyError, ValueError) as e:
        check(False, "t7: the probe's JSON (%s)" % e)
        return
    print("vm-test: t7 motor %s" % json.dumps(r))
    check(before["readings"] >= 0.9 * before["requests"] - 1 and before["readings"] >= 30 and
          before["timeouts"] == 0, "t7: %d readings of %d requests before the hang, no timeout"
          % (before["readings"], before["requests"]))
    check(r["last"] == [0, -793, 205, 30], "t7: the reading is the device's counts and tilt (%s)" % r["last"])
    check(hung["readings"] <= 1 and hung["timeouts"] >= 3,
          "t7: unanswered, %d readings and %d timeouts (%d failures)"
          % (hung["readings"], hung["timeouts"], hung["failures"]))
    check(0 <= hung["events_p90_ms"] < 50, "t7: the events calls returned while it hung (p90 %.1f ms, max %.1f ms)"
          % (hung["events_p90_ms"], hung["events_max_ms"]))
    check(after["readings"] >= 10, "t7: %d readings once it answers again" % after["readings"])
    gadget = open(files.get("t7.gadget", os.devnull)).read()
    check("led 4" in gadget and "led 1" in gadget, "t7: the LED requests reached the device (blink, green)")


def check_gpio(text, files, check):
    """6: gpio-sim: MATCH waits with the cord in, runs from its pull (marked 7F2) and is over after 3 s; the
    colour is blue; the JSON Lines carry the match time; the LED flashes without a Kinect, is on with a pose."""
    marks = {k: float(v) for k, v in re.findall(r"VMTEST t6 (nosensor|dump|end) ([0-9.]+)", text)}
    check(len(marks) == 3, "t6: the guest marked its phases (%s)" % sorted(marks))
    check("VMTEST gpio-sim live" in text, "t6: gpio-sim chip live")
    msgs = read_can(files["t6.can"])
    pulls = [t for t, i, d in msgs if i == 0x7F2]
    matches = [(t, d[0] & 3, (d[0] >> 2) & 1, (d[0] >> 3) & 1, d[1] | (d[2] << 8), d[3])
               for t, i, d in msgs if i == 0x202 and len(d) == 4]
    check(len(pulls) == 1 and len(matches) >= 100, "t6: %d MATCH messages, the pull marked" % len(matches))
    if len(pulls) != 1 or not matches:
        return
    pull = pulls[0]
    # cansend's mark goes out after the line changed, up to a few tenths of a second later under emulation
    before = [m for m in matches if m[0] < pull - 0.4]
    check(before and all(m[1] == 0 and m[2] == 1 and m[3] == 1 for m in before),
          "t6: before the pull %d MATCH say waiting, cord in, blue" % len(before))
    running = [m for m in matches if pull + 0.4 < m[0] < pull + 2.6]
    ok = bool(running) and all(m[1] == 1 and m[2] == 0 for m in running)
    # the match's start on candump's clock, from each MATCH (its time less its match time): one moment, near
    # the mark
    starts = sorted(m[0] - m[4] / 10.0 for m in running)
    start = starts[len(starts) // 2] if starts else 0.0
    ok = ok and abs(start - pull) <= 0.4 and all(abs(x - start) <= 0.15 for x in starts)
    check(ok, "t6: %d MATCH running, the match time counting from the pull (start %+.3f s from the mark)"
          % (len(running), start - pull))
    over = [m for m in matches if m[0] > pull + 3.4]
    check(over and all(m[1] == 2 and m[4] == 30 and m[5] == 3 for m in over),
          "t6: %d MATCH over after the 3 s match, time 3.0 s" % len(over))
    times = [f.get("match_time_s") for f in (json.loads(l) for l in open(files["t6.jsonl"]))]
    check(times and all(t is not None for t in times) and max(times) >= 2.9,
          "t6: every JSON line has match_time_s (up to %s)" % (max(t for t in times if t is not None)
                                                             if any(t is not None for t in times) else None))
    samples = []
    for line in open(files["t6.led"]):
        p = line.split()
        if len(p) == 2 and p[1] in ("0", "1"):
            samples.append((float(p[0]), int(p[1])))
    if len(marks) == 3:
        share, n = lit_share(samples, marks["nosensor"] + 0.4, marks["dump"] - 0.1)
        check(n >= 8 and 0.0 < share <= 0.3, "t6: no Kinect: the LED lit in %.2f of %d samples (a flash a second)"
              % (share, n))
        share, n = lit_share(samples, marks["dump"] + 0.6, marks["end"] - 0.6)
        check(n >= 20 and share >= 0.95, "t6: running with a pose: the LED lit in %.2f of %d samples" % (share, n))


def main():
    console, dbc, outdir = sys.argv[1:4]
    files = split_files(console, outdir)
    text = open(console, errors="replace").read()
    failures = []

    def check(ok, what):
        print(("ok    " if ok else "FAIL  ") + what)
        if not ok:
            failures.append(what)

    for t in ("t1", "t2a", "t2b", "t3", "t4", "t5", "t6a", "t6b"):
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
    check_gpio(text, files, check)
    check_motor(text, files, check)
    print("vm-test: %d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
