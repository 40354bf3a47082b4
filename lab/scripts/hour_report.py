#!/usr/bin/env python3
"""Per 10 minutes of an hour-long `pamd live` run: peak RSS, generation headroom and the output
loop's jitter, from the log `lab/scripts/hour_run.sh` keeps (the status line every 5 s and
the process's VmRSS every 10 s).

    .venv/bin/python lab/scripts/hour_report.py RUN_DIR
"""
import re
import sys
from pathlib import Path

import numpy as np

BIN_S = 600


def main():
    run = Path(sys.argv[1])
    rss = [line.split() for line in (run / "rss.txt").read_text().splitlines() if line.strip()]
    rss = [(float(t), int(kb)) for t, kb in rss]
    t0 = rss[0][0]
    status = []
    pattern = re.compile(r"headroom ([+-][0-9.]+) s .* jitter ([0-9]+) µs \(max ([0-9.]+) ms\) \| held ([0-9]+)")
    for line in (run / "status.log").read_text().splitlines():
        if m := pattern.search(line):
            status.append([float(v) for v in m.groups()])
    status = np.array(status)
    print("| minutes | peak RSS MB | headroom min / median s | jitter samples p50 / p99 µs | max jitter so far ms | held ticks so far | states seen |")
    print("|---|---|---|---|---|---|---|")
    per_bin = BIN_S // 5
    for b in range(int(np.ceil(len(status) / per_bin))):
        s = status[b * per_bin:(b + 1) * per_bin]
        r = [kb for t, kb in rss if b * BIN_S <= t - t0 < (b + 1) * BIN_S]
        lines = (run / "status.log").read_text().splitlines()[b * per_bin:(b + 1) * per_bin]
        states = sorted({l.split(" | ")[0] for l in lines if " | " in l})
        print(f"| {b * 10}-{b * 10 + 10} | {max(r) / 1024 if r else float('nan'):.1f} | {s[:, 0].min():+.2f} / {np.median(s[:, 0]):+.2f} | "
              f"{np.percentile(s[:, 1], 50):.0f} / {np.percentile(s[:, 1], 99):.0f} | {s[-1, 2]:.1f} | {s[-1, 3]:.0f} | {', '.join(states)} |")


if __name__ == "__main__":
    main()
