#!/usr/bin/env python3
"""The shipped model on music whose beats are known exactly: mma grooves in ten styles (72 to
180 BPM) rendered by fluidsynth, each danced by `pamd generate` and scored by `pamd eval
--beats` against its MIDI beats (tempo and first note-on): BAS beside its chance level,
beat-phase locking of the kinematic beats and of the pelvis's lowest points, PFC and diversity.

    cargo build --release -p pamd
    .venv-analysis/bin/python lab/scripts/groove_quality.py [--pamd target/release/pamd] [--bars 16]
        [--out DIR] [-- GENERATE_OPTIONS...]

Needs mma, fluidsynth and the TimGM6mb soundfont (Debian: mma fluidsynth timgm6mb-soundfont)
and mido, numpy (tests/python/analysis-requirements.txt).
"""
import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "python"))
from beat_eval import STYLES, midi_truth, render_groove  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pamd", default="target/release/pamd")
    ap.add_argument("--bars", type=int, default=16)
    ap.add_argument("--out", type=Path, default=None, help="keep the songs and dances here")
    ap.add_argument("generate", nargs="*", help="options passed to pamd generate")
    a = ap.parse_args()
    out = a.out or Path(tempfile.mkdtemp(prefix="pamd-grooves-"))
    out.mkdir(parents=True, exist_ok=True)
    print("| groove | BPM | BAS (chance) | kinematic lock (chance) | pelvis lock (chance) | PFC | diversity m |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for style, bpm in STYLES:
        mid, wav = render_groove(style, bpm, out, bars=a.bars)
        seconds = a.bars * 4 * 60.0 / bpm
        _, beats = midi_truth(mid, seconds)
        beats_file = wav.with_suffix(".beats.txt")
        beats_file.write_text("# MIDI beats, seconds\n" + "".join(f"{b:.6f}\n" for b in beats))
        dance = wav.with_suffix(".dance.npz")
        subprocess.run([a.pamd, "generate", str(wav), "-o", str(dance), "--force", *a.generate], check=True,
                       capture_output=True)
        r = json.loads(subprocess.run([a.pamd, "eval", str(dance), "--music", str(wav), "--beats",
                                       str(beats_file), "--json"], check=True, capture_output=True,
                                      text=True).stdout)
        rows.append(r)
        lock = lambda k: (r["phase_lock"][k] and
                          f"{r['phase_lock'][k]['strength']:.3f} ({r['phase_lock'][k]['chance']:.3f})") or "-"
        print(f"| {style} | {bpm} | {r['bas']:.3f} ({r['bas_chance']:.3f}) | {lock('kinematic')} | "
              f"{lock('pelvis')} | {r['pfc']:.3f} | {r['diversity_m'] or 0:.3f} |", flush=True)
    mean = lambda f: sum(f(r) for r in rows) / len(rows)
    ml = lambda k, f: mean(lambda r: (r["phase_lock"][k] or {f: 0.0})[f])
    print(f"| mean | | {mean(lambda r: r['bas']):.3f} ({mean(lambda r: r['bas_chance']):.3f}) | "
          f"{ml('kinematic', 'strength'):.3f} ({ml('kinematic', 'chance'):.3f}) | "
          f"{ml('pelvis', 'strength'):.3f} ({ml('pelvis', 'chance'):.3f}) | "
          f"{mean(lambda r: r['pfc']):.3f} | {mean(lambda r: r['diversity_m'] or 0):.3f} |")


if __name__ == "__main__":
    main()
