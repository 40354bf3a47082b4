#!/usr/bin/env python3
"""An hour of music as a party plays it, from the sets lab/scripts/live_set.py builds: their
joined files (gaps, cuts, crossfades, tempo steps and accelerandos, clean and at 10 and 0 dB
SNR) in turn, set after set, until an hour is reached; written at 16 kHz mono 16-bit (the
runtime hears 15.36 kHz) with a JSON of where each file starts.

    .venv-analysis/bin/python lab/scripts/hour_set.py --out hour.wav [--minutes 60] SET_DIR...
"""
import argparse
import json
import wave
from pathlib import Path

import numpy as np
from scipy.signal import resample_poly

RATE = 16000


def read(path):
    with wave.open(str(path)) as w:
        assert w.getnchannels() == 1 and w.getsampwidth() == 2, path
        x = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2").astype(np.float32) / 32768
        return resample_poly(x, RATE, w.getframerate()) if w.getframerate() != RATE else x


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("sets", nargs="+", type=Path)
    args = ap.parse_args()
    files = []
    for d in args.sets:
        entries = json.loads((d / "set.json").read_text())["files"]
        files += [d / e["path"] for e in entries if e["condition"] != "alone"]
    want = int(args.minutes * 60 * RATE)
    parts, placed, n, k = [], [], 0, 0
    while n < want:
        path = files[k % len(files)]
        x = read(path)
        placed.append({"file": str(path), "start_s": n / RATE, "duration_s": len(x) / RATE})
        parts.append(x)
        n += len(x)
        k += 1
    audio = np.clip(np.concatenate(parts)[:want], -1, 1)
    with wave.open(str(args.out), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(RATE)
        w.writeframes((audio * 32767).astype("<i2").tobytes())
    args.out.with_suffix(".json").write_text(json.dumps(placed, indent=1))
    print(f"{args.out}: {len(audio) / RATE / 60:.1f} min from {len(placed)} files of {len(args.sets)} sets")


if __name__ == "__main__":
    main()
