#!/usr/bin/env python3
"""The tables of `pamd-lab --bin live_set` folded by condition (clean, 10 dB, 0 dB SNR): beat
F-measure of the online and offline trackers, seconds to idle after the music stops and to
dance fully again after it returns, and the robot's BAS over the 8 bars after each change
against the same groove alone.

    target/release/live_set --seeds 0,1 SET0 SET1 > runs.md
    python3 lab/scripts/live_set_summary.py runs.md
"""
import re
import statistics as st
import sys
from collections import defaultdict


def snr_of(name):
    return "0 dB" if "snr0" in name else "10 dB" if "snr10" in name else "clean"


def main():
    rows = [l.split("|")[1:-1] for l in open(sys.argv[1]) if l.startswith("| /")]
    f_on, f_off = defaultdict(list), defaultdict(list)
    idle, back, idle_miss, back_miss = defaultdict(list), defaultdict(list), defaultdict(int), defaultdict(int)
    ratio, ok, fast = defaultdict(list), defaultdict(lambda: [0, 0]), defaultdict(int)
    for r in rows:
        name, cond = r[1].strip(), snr_of(r[1])
        kind = name.rsplit("_", 1)[0]
        f_on[cond].append(float(r[3]))
        f_off[cond].append(float(r[4]))
        # The gaps between songs; the last silence of a file is its 2 s release tail, shorter
        # than a noisy room's idle takes, and has no return.
        pairs = [p.strip() for p in r[6].split(";") if p.strip()]
        for pair in pairs[:-1] if kind == "gaps" else []:
            i, b = (v.strip() for v in pair.split(","))
            if i == "-":
                idle_miss[cond] += 1
            else:
                idle[cond].append(float(i))
            if b == "-":
                back_miss[cond] += 1
            else:
                back[cond].append(float(b))
        for m in re.finditer(r"(\w+) ([0-9.]+|-)/([0-9.]+|-) \((\d+)\)", r[7]):
            change, after, alone, n = m.groups()
            fast[cond] += int(n)
            if after != "-" and alone != "-":
                q = float(after) / float(alone)
                ratio[(change, cond)].append(q)
                ok[cond][0] += q >= 0.9
                ok[cond][1] += 1
    print("| condition | online F mean | offline F mean | files | gaps: idle after the music stops, s (median, max; never) | gaps: dancing again after it returns, s (median, max; never) | changes with BAS ≥ 90% of alone | goal steps past a velocity limit within 3 s of a change |")
    print("|---|---|---|---|---|---|---|---|")
    for c in ["clean", "10 dB", "0 dB"]:
        fmt = lambda v: f"{st.median(v):.1f}, {max(v):.1f}" if v else "-"
        print(f"| {c} | {st.mean(f_on[c]):.3f} | {st.mean(f_off[c]):.3f} | {len(f_on[c])} | {fmt(idle[c])}; {idle_miss[c]} | "
              f"{fmt(back[c])}; {back_miss[c]} | {ok[c][0]} of {ok[c][1]} | {fast[c]} |")
    print()
    print("| change | clean | 10 dB | 0 dB |  (BAS after ÷ alone, median over files and seeds)")
    print("|---|---|---|---|")
    for change in sorted({k[0] for k in ratio}):
        cells = [f"{st.median(ratio[(change, c)]):.2f} ({len(ratio[(change, c)])})" if ratio[(change, c)] else "-" for c in ["clean", "10 dB", "0 dB"]]
        print(f"| {change} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
