"""The progress line of the scripts (the sweep, the soak), as kp::Progress draws it for replay and the bench:
count, share, rate and time left on stderr when it is a terminal, at most ten times a second; nothing
otherwise. `python3 scripts/kp_progress.py WHAT UNIT TOTAL` reads counts (one per line) from stdin and draws them:
the soak, a shell script, uses it that way."""
import os
import sys
import time


def line(what, unit, done, total, elapsed_s):
    """The text kp::Progress::line gives for the same numbers."""
    rate = done / elapsed_s if elapsed_s > 0 else 0.0
    s = ("%s %d/%d %s (%.0f %%)" % (what, done, total, unit, 100.0 * done / total) if total > 0 else
         "%s %d %s" % (what, done, unit))
    s += ", %.1f %s/s" % (rate, unit)
    if total > 0 and done < total and rate > 0:
        left = int(round((total - done) / rate))
        s += ", %d:%02d left" % (left // 60, left % 60) if left >= 60 else ", %d s left" % left
    return s


class Progress:
    """A progress line on stream (stderr), shown only if it is a terminal."""

    def __init__(self, what, unit, total, stream=None):
        self.what, self.unit, self.total, self.done = what, unit, total, 0
        self.stream = stream or sys.stderr
        self.shown = self.stream.isatty()
        self.start = self.last = time.monotonic()

    def set(self, done):
        self.done = done
        now = time.monotonic()
        if not self.shown or (now - self.last < 0.1 and done != self.total):
            return
        self.last = now
        self.stream.write("\r%s\033[K" % line(self.what, self.unit, done, self.total, now - self.start))
        self.stream.flush()

    def step(self, n=1):
        self.set(self.done + n)

    def finish(self):
        if not self.shown:
            return
        self.last = 0.0
        self.set(self.done)
        self.stream.write("\n")
        self.stream.flush()


def main():
    what, unit, total = sys.argv[1], sys.argv[2], int(sys.argv[3])
    p = Progress(what, unit, total)
    for text in sys.stdin:
        if text.strip().isdigit():
            p.set(int(text))
    p.finish()
    return 0


if __name__ == "__main__":
    sys.exit(main())
