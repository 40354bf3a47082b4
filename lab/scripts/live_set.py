#!/usr/bin/env python3
"""Build a test set of music "as it really comes" for pamd's live beat tracker and live dancing.

Songs are mma grooves (Musical MIDI Accompaniment) rendered by fluidsynth with the TimGM6mb
soundfont, then joined the way music reaches a robot's microphone at a party:

    gaps        three songs (different styles and tempi) with 3-10 s of room noise between them
    cut         song A, then a hard cut (mid-beat) to song B at a tempo >= 15 % away
    crossfade   A fades into B over A's last 4 bars (equal power, both playing meanwhile)
    step_up     one groove whose tempo steps by +15 % at the bar line half way (step_down: -15 %)
    accel_up    one groove with a gradual +10 % accelerando over 8 bars in the middle (accel_down: -10 %)
    alone       every song/groove used, alone and clean (for a tempo-change groove: at its final
                tempo), so a score after a change can be compared with the same groove by itself

Every condition is written clean and at 10 dB and 0 dB SNR. Styles, tempi, bar counts, chords,
gap lengths, cut points and the noise are all drawn from numpy's RNG seeded with --seed.

Usage (needs numpy and mido, both pinned in tests/python/analysis-requirements.txt):

    python3 -m venv .venv-analysis && .venv-analysis/bin/pip install -r tests/python/analysis-requirements.txt
    .venv-analysis/bin/python lab/scripts/live_set.py --out /tmp/live_set0 [--seed 0] [--quick]

Output, in --out: 44.1 kHz mono 16-bit WAV files <condition>_{clean,snr10,snr0}.wav and
alone_<style>_<bpm>.wav, and set.json (seed 0: 32 files, ~29 min, ~150 MB, under a minute or
two on 2 cores; --quick: 18 files, ~9 min, ~45 MB):

    {seed, quick, sample_rate, soundfont, fluidsynth_probe_offsets_ms, fluidsynth_shift_ms,
     noise: {snr_definition, room, reverb, crowd, servo, peak_dbfs},   # the models below
     checks: {song name: {clock_err_ms, worst_beat_offset_ms, median_abs_beat_offset_ms,
                          beats_with_exact_note, beats_without_note, beats, first_note_s, audio_onset_ms}},
     files: [{path, sample_rate, duration_s, condition, snr_db (null = clean), reverb (null or
              {rt60_s, wet}), gain_db (normalisation), music_rms_dbfs, noise_rms_dbfs, snr_measured_db,
              songs: [{name, style, bars, bpm_start, bpm_end, chords, mma_seed}],
              segments: [{kind: music|silence, start_s, end_s, song (index into songs, null for
                          silence), style, bpm_start, bpm_end, beats, downbeats, tempo_map: [[t_s, bpm]]}],
              changes: [{time_s, kind, from_bpm, to_bpm}],  # kind: silence_start, music_start, cut,
                        # crossfade_start, crossfade_end, tempo_step, accel_start, accel_end
              beats (all music segments' beats, sorted), beat_song (song index of each beat)}]}

Music segments overlap only in a crossfade (A until its last bar line, B from 4 bars before it);
pick a song's beats there with beat_song. All times are seconds from the start of the file.

Truth. Beats are quarter notes from bar 1's downbeat (MIDI tick 0; mma writes no lead-in, which
is checked: the first note-on must lie within 1/8 beat of tick 0), at multiples of ticks_per_beat,
converted to seconds by integrating the MIDI tempo map, then shifted by where the song sits in the
joined file. mma writes integer tempi, and a ramp `Tempo N 8m` as one tempo event per beat, so the
grid is exact for the MIDI. Checks printed per render: (1) our tick->seconds agrees with mido's own
playback clock for every message; (2) the worst offset between a beat and the nearest drum/bass
note-on (mma's grooves humanise timing with RTime, so a few ms are expected); (3) fluidsynth's
delay, measured once on a probe file of clave hits at 0, 1 and 2 s: sound starts ~1.7 ms after
MIDI time 0 (one 64-sample block plus attack), and every render is advanced by that; events are
also rounded up to fluidsynth's 64-sample blocks, so audio may lag the truth by 0-1.45 ms more.
A song's music segment ends at the end of its last bar (or at the cut); its release tail rings
on, faded over TAIL_S, into the following silence segment.

Noise models (scaled together so that SNR = RMS(music over its music segments) / RMS(crowd +
servo over the same samples) is exactly 10 or 0 dB):
  room      pink noise, 20 Hz-4 kHz, at -60 dBFS RMS in every file (clean ones too), so silence
            is never digital zero;
  reverb    (noisy conditions only) the music is convolved with a synthetic room impulse
            response: 6 early reflections at 3-25 ms plus an exponentially decaying noise tail,
            RT60 0.6 s; mixed 0.7 dry + 0.3 wet (wet scaled to the dry RMS first);
  crowd     babble of 12 talkers, each white noise under a syllabic envelope (Hann bumps at
            3-6 Hz in phrases of 1-4 s with 0.3-1.5 s pauses), summed and shaped pink and
            band-passed to 300-3000 Hz; plus cheers (noise swells 0.6-1.5 s, 400-4000 Hz) and
            bursts of clapping (3-8 clappers at 3-5 claps/s for 1-3 s, 4 ms noise clicks,
            700-5000 Hz) about every 8 s, at +6 dB over the babble while they last;
  servo     3 Dynamixel/Feetech-like servos, moving 70 % of the time (moves of 0.5-3 s): gear
            whine = 4 harmonics of a tone whose frequency follows "motor speed" (300-1500 Hz,
            a new target every 0.2-1 s, 50 ms glide), louder when faster; plus gear rattle =
            Poisson noise clicks (2 ms decay, 1.5-10 kHz) at 20-60 per second with speed;
            servo is mixed 3 dB below the crowd.
Each output is normalised so that its peak is -1 dBFS (never clipped); the gain is recorded.
"""
import argparse
import json
import subprocess
import tempfile
import time
import wave
from dataclasses import dataclass, field
from pathlib import Path

import mido
import numpy as np

SR = 44100
SF2 = "/usr/share/sounds/sf2/TimGM6mb.sf2"
# 4/4 mma grooves with a plausible tempo range for each (all within 70-180 BPM).
STYLES = {
    "Ballad": (70, 96), "PopBallad": (70, 100), "SoftRock": (80, 120), "BossaNova": (80, 140),
    "8Beat": (90, 140), "R&B": (80, 120), "Twist": (120, 170), "Trance": (120, 150),
    "Samba": (90, 180), "Polka": (100, 160), "Ska": (100, 180), "Swing": (100, 180),
    "Rhumba": (90, 130), "Mambo": (140, 180), "Merengue": (110, 170), "ChaCha": (100, 130),
    "Salsa": (140, 180), "50sRock": (120, 180), "Jive": (130, 180), "Folk": (80, 130),
    "Tango": (110, 135), "Shuffleboggie": (100, 150), "BasicRock": (90, 150), "Blues": (70, 120),
    "CountrySwing": (100, 170), "FolkRock": (90, 140), "Calypso": (100, 150), "Beguine": (90, 130),
}
NOTE_NAMES = ["C", "Db", "D", "Eb", "E", "F", "Gb", "G", "Ab", "A", "Bb", "B"]
# One chord per bar: (semitones above the key, mma chord type).
PROGRESSIONS = [
    [(0, ""), (9, "m"), (5, ""), (7, "")],
    [(0, ""), (5, ""), (7, ""), (5, "")],
    [(2, "m7"), (7, "7"), (0, "maj7"), (0, "maj7")],
    [(9, "m"), (5, ""), (0, ""), (7, "")],
    [(0, ""), (7, ""), (9, "m"), (5, "")],
    [(0, "7"), (5, "7"), (0, "7"), (7, "7")],
]
SNRS_DB = [None, 10, 0]
TAIL_S = 2.0           # release tail kept after a song's last bar, faded out
SONG_RMS_DBFS = -20.0  # every song is brought to this RMS before songs are joined
ROOM_DBFS = -60.0
PEAK_DBFS = -1.0
REVERB = {"rt60_s": 0.6, "wet": 0.3, "early_reflections": 6, "length_s": 1.0}
SERVO_TO_CROWD_DB = -3.0
CONTROL_RATE = 1000    # Hz, for slow envelopes and motor-speed curves

# Bar counts are options, longest first: the longest that fits max_s at the drawn tempo is used
# (the shortest if none fits), which keeps slow songs from making the set large.
FULL = {"song_bars": [24, 20, 16], "gap_songs": 3, "step_bars": [24, 20, 16],
        "accel_bars": [(8, 8, 8), (6, 8, 6)], "max_song_s": 32.0, "max_groove_s": 52.0,
        "conditions": ["gaps", "cut", "crossfade", "step_up", "step_down", "accel_up", "accel_down"],
        "snrs": SNRS_DB}
QUICK = {"song_bars": [8], "gap_songs": 2, "step_bars": [12], "accel_bars": [(4, 8, 4)],
         "max_song_s": 0.0, "max_groove_s": 0.0,
         "conditions": ["gaps", "cut", "crossfade", "step_up", "accel_up"], "snrs": [None, 0]}


# ---------------------------------------------------------------- songs: choose, write, render


@dataclass
class Song:
    style: str
    bpm: int
    bars: int
    chords: list
    mma_seed: int
    tempo_lines: dict = field(default_factory=dict)  # bar number -> mma Tempo line before it
    name: str = ""
    # Filled by render():
    audio: np.ndarray = None
    beats: np.ndarray = None
    downbeats: np.ndarray = None
    bar_end_s: float = 0.0
    tempo_map: list = None
    check: dict = None

    def __post_init__(self):
        self.name = self.name or f"{self.style.replace('&', 'n')}_{self.bpm}"


def fit(options, seconds, max_s):
    """The first option whose duration seconds(option) is at most max_s, else the last one."""
    return next((o for o in options if seconds(o) <= max_s), options[-1])


def draw_chords(rng, bars):
    key = int(rng.integers(12))
    prog = PROGRESSIONS[int(rng.integers(len(PROGRESSIONS)))]
    return [NOTE_NAMES[(key + step) % 12] + kind for step, kind in (prog[i % len(prog)] for i in range(bars))]


class SongPicker:
    """Draws songs with distinct styles and tempi that satisfy each condition's constraints."""

    def __init__(self, rng, cfg):
        self.rng, self.cfg = rng, cfg
        self.styles = list(rng.permutation(sorted(STYLES)))

    def song(self, bars=None, lo=70, hi=180, avoid=(), min_ratio=1.0):
        """A song in an unused style with lo <= bpm <= hi and bpm/other >= min_ratio for all others.
        bars: a function of the drawn bpm, or None for the config's song length."""
        for style in self.styles:
            s_lo, s_hi = max(lo, STYLES[style][0]), min(hi, STYLES[style][1])
            ok = [b for b in range(s_lo, s_hi + 1)
                  if all(max(b, a) / min(b, a) >= min_ratio for a in avoid)]
            if ok:
                self.styles.remove(style)
                bpm = int(self.rng.choice(ok))
                n = bars(bpm) if bars else fit(self.cfg["song_bars"], lambda b: b * 240 / bpm,
                                               self.cfg["max_song_s"])
                return Song(style, bpm, n, draw_chords(self.rng, n), int(self.rng.integers(1, 10**6)))
        raise SystemExit("no style left that fits the tempo constraints")


def mma_source(song):
    lines = [f"RndSeed {song.mma_seed}", f"Tempo {song.bpm}", f"Groove {song.style}"]
    for bar, chord in enumerate(song.chords, start=1):
        if bar in song.tempo_lines:
            lines.append(song.tempo_lines[bar])
        lines.append(f"{bar} {chord}")
    return "\n".join(lines) + "\n"


def read_wav_mono(path):
    with wave.open(str(path)) as w:
        assert w.getsampwidth() == 2 and w.getframerate() == SR, path
        x = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2").astype(np.float64) / 32768.0
        return x.reshape(-1, w.getnchannels()).mean(axis=1)


def write_wav(path, x):
    pcm = np.round(np.clip(x, -1.0, 32767 / 32768) * 32768).astype("<i2")
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(SR)
        w.writeframes(pcm.tobytes())


def fluidsynth(mid, wav):
    subprocess.run(["fluidsynth", "-ni", "-F", str(wav), "-r", str(SR), SF2, str(mid)],
                   check=True, capture_output=True)
    return read_wav_mono(wav)


def first_onset_s(x, thresh_rel=1e-3):
    """Time of the first sample whose magnitude exceeds thresh_rel * the file's peak."""
    return np.flatnonzero(np.abs(x) > thresh_rel * np.abs(x).max())[0] / SR


def hit_onset_s(x, t):
    """Onset of a hit expected at t: first sample in [t - 20 ms, t + 80 ms] above 1 % of that window's peak."""
    i0 = max(0, int((t - 0.02) * SR))
    window = np.abs(x[i0:int((t + 0.08) * SR)])
    return (i0 + np.flatnonzero(window > 0.01 * window.max())[0]) / SR


def probe_fluidsynth_offset(work):
    """Audio onset - MIDI time of clave hits at 0, 1 and 2 s (s). fluidsynth starts events on
    64-sample blocks, so hits off a block boundary come up to 1.45 ms later than the one at 0."""
    mid = mido.MidiFile(ticks_per_beat=480)
    track = mido.MidiTrack([mido.MetaMessage("set_tempo", tempo=500000, time=0)])
    for i in range(3):
        track += [mido.Message("note_on", channel=9, note=75, velocity=120, time=0 if i == 0 else 720),
                  mido.Message("note_off", channel=9, note=75, velocity=0, time=240)]
    mid.tracks.append(track)
    path = Path(work) / "probe.mid"
    mid.save(path)
    x = fluidsynth(path, path.with_suffix(".wav"))
    return [hit_onset_s(x, t) - t for t in (0.0, 1.0, 2.0)]


def fluidsynth_shift(probe):
    """Sound starts a little after MIDI time 0 (one 64-sample block plus attack): the delay to remove."""
    return probe[0] if abs(probe[0]) > 0.0005 else 0.0


def tempo_events(mid):
    events = sorted((t, msg.tempo) for t, msg in abs_messages(mid) if msg.type == "set_tempo")
    if not events or events[0][0] > 0:
        events.insert(0, (0, 500000))
    ticks = np.array([t for t, _ in events], dtype=np.int64)
    us = np.array([u for _, u in events], dtype=np.float64)
    start_s = np.concatenate([[0.0], np.cumsum(np.diff(ticks) * us[:-1] / 1e6 / mid.ticks_per_beat)])
    return ticks, us, start_s


def ticks_to_s(ticks, tmap, tpb):
    """Integrate the tempo map: seconds at each tick."""
    ev_ticks, ev_us, ev_s = tmap
    i = np.searchsorted(ev_ticks, ticks, side="right") - 1
    return ev_s[i] + (np.asarray(ticks) - ev_ticks[i]) * ev_us[i] / 1e6 / tpb


def abs_messages(mid):
    """(absolute tick, message) for every message of every track."""
    out = []
    for track in mid.tracks:
        tick = 0
        for msg in track:
            tick += msg.time
            out.append((tick, msg))
    return out


def midi_truth(song, mid_path):
    mid = mido.MidiFile(mid_path)
    tpb = mid.ticks_per_beat
    sigs = {(m.numerator, m.denominator) for _, m in abs_messages(mid) if m.type == "time_signature"}
    assert sigs <= {(4, 4)}, f"{song.style}: time signature {sigs}"
    tmap = tempo_events(mid)
    first_note = min(t for t, m in abs_messages(mid) if m.type == "note_on" and m.velocity > 0)
    assert 0 <= first_note < tpb / 8, f"{song.style}: first note-on at tick {first_note} (lead-in?)"
    beat_ticks = np.arange(song.bars * 4) * tpb
    song.beats = ticks_to_s(beat_ticks, tmap, tpb)
    song.downbeats = song.beats[::4]
    bar_end_tick = song.bars * 4 * tpb
    song.bar_end_s = float(ticks_to_s([bar_end_tick], tmap, tpb)[0])
    keep = tmap[0] < bar_end_tick
    song.tempo_map = [[float(s), 60e6 / u] for s, u in zip(tmap[2][keep], tmap[1][keep])]
    song.check = check_grid(mid, tmap, song.beats)
    song.check["first_note_s"] = float(ticks_to_s([first_note], tmap, tpb)[0])


def check_grid(mid, tmap, beats):
    """Compare the beat grid with mido's playback clock and with the drum/bass note-ons."""
    tpb = mid.ticks_per_beat
    merged = mido.merge_tracks(mid.tracks)
    ticks = np.cumsum([m.time for m in merged])
    mido_s = np.cumsum([m.time for m in mid])  # mido's own tick->seconds conversion
    assert len(mido_s) == len(ticks)
    clock_err = float(np.max(np.abs(ticks_to_s(ticks, tmap, tpb) - mido_s)))
    rhythm_channels = {9}
    for track in mid.tracks:
        if track.name.startswith(("Bass", "Walk")):
            rhythm_channels |= {m.channel for m in track if m.type == "note_on"}
    notes = np.array([s for m, s in zip(mid, mido_s)
                      if m.type == "note_on" and m.velocity > 0 and m.channel in rhythm_channels])
    period = np.diff(beats, append=2 * beats[-1] - beats[-2])
    j = np.clip(np.searchsorted(notes, beats), 1, len(notes) - 1)
    nearest = np.where(np.abs(notes[j] - beats) < np.abs(notes[j - 1] - beats), notes[j], notes[j - 1])
    off = nearest - beats
    hit = np.abs(off) < period / 8
    return {"clock_err_ms": clock_err * 1e3, "worst_beat_offset_ms": float(np.max(np.abs(off[hit])) * 1e3),
            "median_abs_beat_offset_ms": float(np.median(np.abs(off[hit])) * 1e3),
            "beats_with_exact_note": int((np.abs(off) < 1e-4).sum()),
            "beats_without_note": int((~hit).sum()), "beats": len(beats)}


def render(song, work, fs_offset_s):
    src = Path(work) / f"{song.name}.mma"
    src.write_text(mma_source(song))
    mid = src.with_suffix(".mid")
    subprocess.run(["mma", str(src), "-f", str(mid)], check=True, capture_output=True)
    midi_truth(song, mid)
    x = fluidsynth(mid, src.with_suffix(".wav"))
    shift = int(round(fs_offset_s * SR))
    x = x[shift:] if shift > 0 else np.concatenate([np.zeros(-shift), x])
    song.check["audio_onset_ms"] = (first_onset_s(x) - song.check["first_note_s"]) * 1e3
    n_end, n_tail = int(round(song.bar_end_s * SR)), int(TAIL_S * SR)
    x = np.pad(x, (0, max(0, n_end + n_tail - len(x))))[: n_end + n_tail]
    x[n_end:] *= 0.5 + 0.5 * np.cos(np.linspace(0, np.pi, n_tail))
    song.audio = x * 10 ** (SONG_RMS_DBFS / 20) / rms(x[:n_end])
    return song


# ---------------------------------------------------------------- joining songs into conditions


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


@dataclass
class Piece:
    """Music laid out on a timeline, with its truth."""
    songs: list = field(default_factory=list)
    music: np.ndarray = field(default_factory=lambda: np.zeros(0))
    segments: list = field(default_factory=list)
    changes: list = field(default_factory=list)

    def add(self, song, at_s, gain=None, until_s=None):
        """Place song at at_s (seconds), optionally under a gain curve or cut at until_s."""
        idx = len(self.songs)
        self.songs.append(song)
        x = song.audio
        if until_s is not None:
            n = int(round((until_s - at_s) * SR))
            x = x[:n] * np.concatenate([np.ones(n - 88), np.linspace(1, 0, 88)])  # 2 ms declick
        if gain is not None:
            x = x * gain(np.arange(len(x)) / SR + at_s)
        i0 = int(round(at_s * SR))
        if len(self.music) < i0 + len(x):
            self.music = np.pad(self.music, (0, i0 + len(x) - len(self.music)))
        self.music[i0:i0 + len(x)] += x
        end_s = at_s + song.bar_end_s if until_s is None else until_s
        beats = song.beats + at_s
        self.segments.append({
            "kind": "music", "start_s": at_s, "end_s": end_s, "song": idx, "style": song.style,
            "bpm_start": bpm_at(song, 0.0), "bpm_end": bpm_at(song, end_s - at_s),
            "beats": beats[beats < end_s - 1e-9].tolist(),
            "downbeats": (song.downbeats + at_s)[song.downbeats + at_s < end_s - 1e-9].tolist(),
            "tempo_map": [[t + at_s, b] for t, b in song.tempo_map if t + at_s < end_s]})
        return idx

    def silence(self, start_s, end_s):
        self.segments.append({"kind": "silence", "start_s": start_s, "end_s": end_s, "song": None,
                              "style": None, "bpm_start": None, "bpm_end": None, "beats": [],
                              "downbeats": [], "tempo_map": []})
        if len(self.music) < int(round(end_s * SR)):
            self.music = np.pad(self.music, (0, int(round(end_s * SR)) - len(self.music)))

    def change(self, t, kind, from_bpm=None, to_bpm=None):
        self.changes.append({"time_s": t, "kind": kind, "from_bpm": from_bpm, "to_bpm": to_bpm})

    def end_with_tail(self, last_song_end_s, bpm):
        self.change(last_song_end_s, "silence_start", bpm, None)
        self.silence(last_song_end_s, len(self.music) / SR)

    def music_mask(self):
        mask = np.zeros(len(self.music), dtype=bool)
        for s in self.segments:
            if s["kind"] == "music":
                mask[int(round(s["start_s"] * SR)):int(round(s["end_s"] * SR))] = True
        return mask


def bpm_at(song, t):
    """Tempo in force at time t (seconds from the song's start)."""
    return [b for s, b in song.tempo_map if s <= t + 1e-9][-1]


def build_gaps(pick, cfg, rng, r):
    piece, at, avoid = Piece(), 0.0, []
    for k in range(cfg["gap_songs"]):
        song = r(pick.song(avoid=avoid, min_ratio=1.10))
        avoid.append(song.bpm)
        if k:
            piece.change(at, "music_start", None, bpm_at(song, 0))
        piece.add(song, at)
        end = at + song.bar_end_s
        if k + 1 < cfg["gap_songs"]:
            gap = float(rng.uniform(3, 10))
            piece.change(end, "silence_start", bpm_at(song, song.bar_end_s), None)
            piece.silence(end, end + gap)
            at = end + gap
    piece.end_with_tail(end, bpm_at(song, song.bar_end_s))
    return piece


def build_cut(pick, cfg, rng, r):
    a = r(pick.song())
    b = r(pick.song(avoid=[a.bpm], min_ratio=1.15))
    # Cut mid-beat, 0.2-0.8 of a beat before A's last bar line, so phase jumps as well as tempo.
    cut = a.bar_end_s - float(rng.uniform(0.2, 0.8)) * 60 / a.bpm
    piece = Piece()
    piece.add(a, 0.0, until_s=cut)
    piece.change(cut, "cut", bpm_at(a, cut), bpm_at(b, 0))
    piece.add(b, cut)
    piece.end_with_tail(cut + b.bar_end_s, bpm_at(b, b.bar_end_s))
    return piece


def build_crossfade(pick, cfg, rng, r):
    a = r(pick.song())
    b = r(pick.song(avoid=[a.bpm], min_ratio=1.15))
    x0, x1 = float(a.downbeats[-4]), a.bar_end_s  # A's last 4 bars

    def phase(t):
        return np.clip((t - x0) / (x1 - x0), 0, 1) * np.pi / 2

    piece = Piece()
    piece.add(a, 0.0, gain=lambda t: np.cos(phase(t)))
    piece.add(b, x0, gain=lambda t: np.sin(phase(t)))
    piece.change(x0, "crossfade_start", bpm_at(a, x0), bpm_at(b, 0))
    piece.change(x1, "crossfade_end", bpm_at(a, x1), bpm_at(b, x1 - x0))
    piece.end_with_tail(x0 + b.bar_end_s, bpm_at(b, b.bar_end_s))
    return piece


def tempo_groove(pick, r, ratio, bars_for, plan):
    """One groove going from bpm to bpm * ratio (an integer, as mma writes), both within 70-180;
    bars_for(bpm) gives its length, plan(bpm, target) its mma Tempo lines."""
    lo, hi = (70, int(180 / ratio)) if ratio > 1 else (int(np.ceil(70 / ratio)), 180)
    song = pick.song(bars=bars_for, lo=lo, hi=hi)
    target = int(round(song.bpm * ratio))
    song.tempo_lines = plan(song.bpm, target)
    song.name = f"{song.name}to{target}"
    alone = Song(song.style, target, song.bars, song.chords, song.mma_seed)
    return r(song), target, r(alone)


def build_step(pick, cfg, rng, r, ratio):
    def bars_for(bpm):
        return fit(cfg["step_bars"], lambda b: b * 240 / min(bpm, bpm * ratio), cfg["max_groove_s"])

    song, target, alone = tempo_groove(pick, r, ratio, bars_for,
                                       lambda bpm, t: {bars_for(bpm) // 2 + 1: f"Tempo {t}"})
    half = song.bars // 2 + 1
    piece = Piece()
    piece.add(song, 0.0)
    t_step = float(song.downbeats[half - 1])
    assert abs(bpm_at(song, t_step) - target) < 0.01 and abs(bpm_at(song, t_step - 0.01) - song.bpm) < 0.01
    piece.change(t_step, "tempo_step", bpm_at(song, t_step - 0.01), bpm_at(song, t_step))
    piece.end_with_tail(song.bar_end_s, bpm_at(song, song.bar_end_s))
    return piece, alone


def build_accel(pick, cfg, rng, r, ratio):
    def layout(bpm):  # bars before, during and after the ramp
        return fit(cfg["accel_bars"], lambda l: sum(l) * 240 / min(bpm, bpm * ratio), cfg["max_groove_s"])

    def plan(bpm, target):  # mma 21.09: "8m" = over 8 bars, a plain 8 = over 8 beats
        before, ramp, _ = layout(bpm)
        return {before + 1: f"Tempo {target} {ramp}m"}

    song, target, alone = tempo_groove(pick, r, ratio, lambda bpm: sum(layout(bpm)), plan)
    before, ramp, _ = layout(song.bpm)
    t0 = float(song.downbeats[before])
    steps = [(t, b) for t, b in song.tempo_map if t >= t0 - 1e-9]
    bpms = np.array([b for _, b in steps])
    # The ramp must be one tempo event per beat, monotonic, from the first ramp beat to the target.
    assert len(steps) == ramp * 4, f"ramp has {len(steps)} tempo events, expected {ramp * 4}"
    assert np.all(np.sign(np.diff(bpms)) * np.sign(ratio - 1) >= 0) and abs(bpms[-1] - target) < 0.01
    piece = Piece()
    piece.add(song, 0.0)
    piece.change(t0, "accel_start", bpm_at(song, t0 - 0.01), steps[-1][1])
    piece.change(steps[-1][0], "accel_end", bpm_at(song, t0 - 0.01), steps[-1][1])
    piece.end_with_tail(song.bar_end_s, bpm_at(song, song.bar_end_s))
    print(f"ramp {song.name}: {len(steps)} tempo events, one per beat, {steps[0][0]:.2f}-{steps[-1][0]:.2f} s, "
          f"bpm {bpm_at(song, t0 - 0.01):.1f} -> " + ",".join(f"{b:.0f}" for b in bpms))
    return piece, alone


# ---------------------------------------------------------------- noise


def fast_len(n):
    """Smallest 2^a * 3^b * 5^c >= n (FFTs of such sizes are fast)."""
    best, p5 = 1 << (n - 1).bit_length(), 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            size = p35 * (1 << max(0, (-(-n // p35) - 1).bit_length()))
            best = min(best, size)
            p35 *= 3
        p5 *= 5
    return best


def fft_filter(x, gain_of_freq):
    """Zero-phase filter by a magnitude response given as a function of frequency in Hz."""
    size = fast_len(len(x))
    f = np.fft.rfftfreq(size, 1 / SR)
    f[0] = f[1]
    return np.fft.irfft(np.fft.rfft(x, size) * gain_of_freq(f), size)[: len(x)]


def band(lo, hi, pink=False):
    """Smooth band-pass magnitude response (4th-order edges), optionally with a pink 1/sqrt(f) tilt."""
    def g(f):
        resp = 1 / np.sqrt(1 + (lo / f) ** 8) / np.sqrt(1 + (f / hi) ** 8)
        return resp * np.sqrt(lo / f) if pink else resp
    return g


def fft_convolve(x, h):
    size = fast_len(len(x) + len(h) - 1)
    return np.fft.irfft(np.fft.rfft(x, size) * np.fft.rfft(h, size), size)[: len(x)]


def control_to_audio(curve, n):
    return np.interp(np.arange(n) / SR, np.arange(len(curve)) / CONTROL_RATE, curve)


def syllabic_envelope(rng, dur_s):
    """Hann bumps at 3-6 Hz with random heights, in phrases of 1-4 s separated by pauses."""
    env = np.zeros(int(dur_s * CONTROL_RATE) + 1)
    rate = rng.uniform(3, 6)
    t = rng.uniform(0, 1.5)
    while t < dur_s:
        phrase_end = t + rng.uniform(1, 4)
        while t < min(phrase_end, dur_s):
            bump = np.hanning(max(3, int(rng.uniform(0.6, 0.9) / rate * CONTROL_RATE)))
            i = int(t * CONTROL_RATE)
            seg = env[i:i + len(bump)]
            seg += rng.lognormal(0, 0.4) * bump[: len(seg)]
            t += rng.uniform(0.7, 1.3) / rate
        t += rng.uniform(0.3, 1.5)
    return env


def babble(rng, n, talkers=12):
    # The envelopes are slow (< 10 Hz), so shaping the sum equals shaping each talker.
    x = np.zeros(n)
    for _ in range(talkers):
        env = control_to_audio(syllabic_envelope(rng, n / SR), n)
        x += rng.lognormal(0, 0.35) * env * rng.standard_normal(n)
    return fft_filter(x, band(300, 3000, pink=True))


def crowd_events(rng, n):
    """Cheers and bursts of clapping, about one every 8 s; returns (audio, active mask)."""
    claps, cheers, active = np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool)
    t = rng.exponential(8.0)
    while t < n / SR - 1:
        if rng.random() < 0.6:
            dur = rng.uniform(1, 3)
            for _ in range(int(rng.integers(3, 9))):
                rate = rng.uniform(3, 5)
                for c in np.arange(t + rng.uniform(0, 0.3), t + dur, 1 / rate):
                    i = int((c + rng.normal(0, 0.01)) * SR)
                    if 0 <= i < n:
                        claps[i] += rng.lognormal(0, 0.3)
        else:
            dur = rng.uniform(0.6, 1.5)
            i, m = int(t * SR), int(dur * SR)
            env = np.minimum(1, np.arange(m) / (0.15 * SR)) * np.exp(-np.arange(m) / (0.4 * dur * SR))
            seg = cheers[i:i + m]
            seg += rng.lognormal(0, 0.3) * env[: len(seg)] * rng.standard_normal(len(seg))
        active[int(t * SR):int((t + dur) * SR)] = True
        t += dur + rng.exponential(8.0)
    click = np.exp(-np.arange(int(0.02 * SR)) / (0.004 * SR))
    claps = fft_filter(fft_convolve(claps, click) * rng.standard_normal(n), band(700, 5000))
    cheers = fft_filter(cheers, band(400, 4000, pink=True))
    claps *= rms(cheers[active]) / max(rms(claps[active]), 1e-12) if cheers.any() else 1.0
    return claps + cheers, active


def crowd(rng, n):
    x = babble(rng, n)
    x /= rms(x)
    ev, active = crowd_events(rng, n)
    if active.any():
        x += ev * 10 ** (6 / 20) / rms(ev[active])
    return x


def moving_mask(rng, n_ctrl):
    """1 while the robot moves (moves 0.5-3 s, rests 0.2-1.3 s: ~70 % moving), 30 ms ramps."""
    mask, i, moving = np.zeros(n_ctrl), 0, rng.random() < 0.7
    while i < n_ctrl:
        d = int((rng.uniform(0.5, 3.0) if moving else rng.uniform(0.2, 1.3)) * CONTROL_RATE)
        mask[i:i + d] = moving
        i, moving = i + d, not moving
    ramp = np.hanning(30)
    return np.convolve(mask, ramp / ramp.sum(), mode="same")


def motor_speed(rng, n_ctrl):
    """Whine fundamental in Hz: a new target in 300-1500 Hz every 0.2-1 s, 50 ms one-pole glide."""
    target, i = np.zeros(n_ctrl), 0
    while i < n_ctrl:
        d = int(rng.uniform(0.2, 1.0) * CONTROL_RATE)
        target[i:i + d] = rng.uniform(300, 1500)
        i += d
    a = np.exp(-1 / (0.05 * CONTROL_RATE))
    out, y = np.empty(n_ctrl), target[0]
    for k, v in enumerate(target):
        y = a * y + (1 - a) * v
        out[k] = y
    return out


def servo(rng, n, servos=3):
    n_ctrl = int(n / SR * CONTROL_RATE) + 2
    moving = control_to_audio(moving_mask(rng, n_ctrl), n)
    whine, impulses = np.zeros(n), np.zeros(n)
    for _ in range(servos):
        f = control_to_audio(motor_speed(rng, n_ctrl), n)
        speed = (f - 300) / 1200
        phase = 2 * np.pi * np.cumsum(f) / SR
        tone = sum(a * np.sin(k * phase + rng.uniform(0, 2 * np.pi))
                   for k, a in zip(range(1, 5), (1.0, 0.6, 0.35, 0.2)))
        whine += rng.lognormal(0, 0.3) * moving * (0.5 + 0.5 * speed) * tone
        click_rate = (20 + 40 * speed) * moving
        hits = rng.random(n) < click_rate / SR
        impulses[hits] += rng.lognormal(0, 0.5, hits.sum())
    click = np.exp(-np.arange(int(0.01 * SR)) / (0.002 * SR))
    rattle = fft_filter(fft_convolve(impulses, click) * rng.standard_normal(n), band(1500, 10000))
    on = moving > 0.5
    return whine / rms(whine[on]) + rattle / rms(rattle[on])


def room_noise(rng, n):
    x = fft_filter(rng.standard_normal(n), band(20, 4000, pink=True))
    return x / rms(x)


def room_impulse_response(rng):
    p = REVERB
    n = int(p["length_s"] * SR)
    t = np.arange(n) / SR
    tail = rng.standard_normal(n) * np.exp(-6.91 * t / p["rt60_s"]) * np.clip((t - 0.008) / 0.005, 0, 1)
    tail = np.convolve(tail, [0.25, 0.5, 0.25], mode="same")  # a little air absorption
    h = 0.3 * tail / rms(tail[: int(0.05 * SR)])
    for d, a in zip(rng.uniform(0.003, 0.025, p["early_reflections"]), rng.uniform(0.2, 0.7, p["early_reflections"])):
        h[int(d * SR)] += a * rng.choice([-1, 1])
    return h / np.sqrt(np.sum(h ** 2))


def reverberate(x, rng):
    wet = fft_convolve(x, room_impulse_response(rng))
    wet *= rms(x) / rms(wet)
    return (1 - REVERB["wet"]) * x + REVERB["wet"] * wet


# ---------------------------------------------------------------- writing files and truth


def finish(music, mask, noise, snr_db, rng):
    """Mix at the given SNR, add room noise at -60 dBFS and normalise the peak to -1 dBFS."""
    mix, noise_rms = music, None
    if snr_db is not None:
        g = rms(music[mask]) / (rms(noise[mask]) * 10 ** (snr_db / 20))
        mix = music + g * noise
        noise_rms = rms(g * noise[mask])
    peak = 10 ** (PEAK_DBFS / 20)
    pre_gain = peak / np.abs(mix).max()
    out = mix + room_noise(rng, len(mix)) * 10 ** (ROOM_DBFS / 20) / pre_gain
    gain = peak / np.abs(out).max()
    info = {"gain_db": 20 * np.log10(gain), "music_rms_dbfs": 20 * np.log10(gain * rms(music[mask]))}
    if noise_rms is not None:
        info["noise_rms_dbfs"] = 20 * np.log10(gain * noise_rms)
        info["snr_measured_db"] = 20 * np.log10(rms(music[mask]) / noise_rms)
    return out * gain, info


def rounded(obj, nd=6):
    if isinstance(obj, float):
        return round(obj, nd)
    if isinstance(obj, dict):
        return {k: rounded(v, nd) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [rounded(v, nd) for v in obj]
    if isinstance(obj, np.generic):
        return rounded(obj.item(), nd)
    return obj


def file_entry(path, x, condition, snr_db, piece, info, reverb):
    beats = sorted((b, s["song"]) for s in piece.segments for b in s["beats"])
    return {
        "path": path.name, "sample_rate": SR, "duration_s": len(x) / SR, "condition": condition,
        "snr_db": snr_db, "reverb": reverb, **info,
        "songs": [{"name": s.name, "style": s.style, "bars": s.bars, "bpm_start": s.tempo_map[0][1],
                   "bpm_end": s.tempo_map[-1][1], "chords": s.chords, "mma_seed": s.mma_seed}
                  for s in piece.songs],
        "segments": piece.segments, "changes": piece.changes,
        "beats": [b for b, _ in beats], "beat_song": [s for _, s in beats],
    }


def write_condition(out, name, piece, snrs, rng, entries):
    n = len(piece.music)
    mask = piece.music_mask()
    noise = None
    if any(s is not None for s in snrs):
        c, s = crowd(rng, n), servo(rng, n)
        noise = c / rms(c) + s / rms(s) * 10 ** (SERVO_TO_CROWD_DB / 20)  # RMS over the whole file
        wet = reverberate(piece.music, rng)
    for snr in snrs:
        music = piece.music if snr is None else wet
        x, info = finish(music, mask, noise, snr, rng)
        path = out / f"{name}_{'clean' if snr is None else f'snr{snr}'}.wav"
        write_wav(path, x)
        reverb = None if snr is None else {k: REVERB[k] for k in ("rt60_s", "wet")}
        entries.append(file_entry(path, x, name, snr, piece, info, reverb))


def write_alone(out, song, rng, entries):
    piece = Piece()
    piece.add(song, 0.0)
    piece.end_with_tail(song.bar_end_s, song.tempo_map[-1][1])
    x, info = finish(piece.music, piece.music_mask(), None, None, rng)
    path = out / f"alone_{song.name}.wav"
    write_wav(path, x)
    entries.append(file_entry(path, x, "alone", None, piece, info, None))


def noise_description():
    return {
        "snr_definition": "RMS of the music (reverberated in noisy files) over its music segments / "
                          "RMS of crowd+servo over the same samples",
        "room": {"model": "pink noise 20-4000 Hz in every file", "rms_dbfs": ROOM_DBFS},
        "reverb": {**REVERB, "model": "early reflections 3-25 ms + exponentially decaying noise tail; "
                   "out = (1-wet)*dry + wet*conv(dry, rir) scaled to the dry RMS; noisy files only"},
        "crowd": {"model": "12 talkers: white noise x syllabic envelope (Hann bumps 3-6 Hz, phrases 1-4 s, "
                  "pauses 0.3-1.5 s), summed, pink, band-passed 300-3000 Hz; plus cheers (0.6-1.5 s "
                  "swells, 400-4000 Hz) and clapping (3-8 clappers, 3-5 claps/s, 1-3 s, 700-5000 Hz) "
                  "about every 8 s at +6 dB over the babble"},
        "servo": {"model": "3 servos moving 70% of the time: whine = 4 harmonics of a 300-1500 Hz tone "
                  "following motor speed (new target every 0.2-1 s, 50 ms glide); rattle = Poisson clicks "
                  "(2 ms decay, 1.5-10 kHz) at 20-60/s with speed; whine and rattle at equal RMS",
                  "level_vs_crowd_db": SERVO_TO_CROWD_DB},
        "peak_dbfs": PEAK_DBFS,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="short songs, fewer files")
    args = ap.parse_args()
    t_start = time.perf_counter()
    cfg = QUICK if args.quick else FULL
    rng = np.random.default_rng(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="live_set_") as work:
        entries, rendered, probe = build_set(args, cfg, rng, work)
    report(args, entries, rendered, probe, time.perf_counter() - t_start)


def build_set(args, cfg, rng, work):
    """Render every song, write every condition's files; returns (file entries, songs, probe)."""
    probe = probe_fluidsynth_offset(work)
    shift = fluidsynth_shift(probe)
    print("fluidsynth onset - MIDI time on a clave probe at 0/1/2 s: "
          + " ".join(f"{p * 1e3:.2f}" for p in probe) + f" ms -> audio advanced by {shift * 1e3:.2f} ms")
    rendered = []

    def r(song):
        rendered.append(render(song, work, shift))
        return song

    pick = SongPicker(rng, cfg)
    entries, alone = [], []
    for cond in cfg["conditions"]:
        if cond in ("gaps", "cut", "crossfade"):
            piece = {"gaps": build_gaps, "cut": build_cut, "crossfade": build_crossfade}[cond](pick, cfg, rng, r)
            alone += piece.songs
        else:
            ratio = {"step_up": 1.15, "step_down": 1 / 1.15, "accel_up": 1.10, "accel_down": 1 / 1.10}[cond]
            build = build_step if cond.startswith("step") else build_accel
            piece, after = build(pick, cfg, rng, r, ratio)
            alone.append(after)
        write_condition(args.out, cond, piece, cfg["snrs"], rng, entries)
    for song in alone:
        write_alone(args.out, song, rng, entries)
    return entries, rendered, probe


def report(args, entries, rendered, probe, elapsed_s):
    """Print the render checks and the file table, and write set.json."""
    print(f"\n{'render':<26} {'bars':>4} {'bpm':>11} {'clock err':>9} {'worst beat':>10} {'median':>7} "
          f"{'exact':>7} {'no note':>7} {'onset':>7}")
    for s in rendered:
        c = s.check
        print(f"{s.name:<26} {s.bars:>4} {s.tempo_map[0][1]:>5.1f}>{s.tempo_map[-1][1]:<5.1f} "
              f"{c['clock_err_ms']:>7.4f}ms {c['worst_beat_offset_ms']:>8.2f}ms "
              f"{c['median_abs_beat_offset_ms']:>5.2f}ms {c['beats_with_exact_note']:>3}/{c['beats']:<3} "
              f"{c['beats_without_note']:>3}/{c['beats']:<3} "
              f"{c['audio_onset_ms']:>5.2f}ms")
    worst = max(rendered, key=lambda s: s.check["worst_beat_offset_ms"])
    set_json = {
        "generator": "lab/scripts/live_set.py", "seed": args.seed, "quick": args.quick, "sample_rate": SR,
        "soundfont": SF2, "fluidsynth_probe_offsets_ms": [p * 1e3 for p in probe], "fluidsynth_shift_ms": fluidsynth_shift(probe) * 1e3,
        "noise": noise_description(),
        "checks": {s.name: s.check for s in rendered},
        "files": entries,
    }
    (args.out / "set.json").write_text(json.dumps(rounded(set_json), indent=1))

    print(f"\n{'file':<30} {'cond':<10} {'snr':>5} {'dur s':>7} {'beats':>5} {'segs':>4} {'changes':>7} {'gain dB':>7}")
    for e in entries:
        snr = "clean" if e["snr_db"] is None else f"{e['snr_db']}"
        print(f"{e['path']:<30} {e['condition']:<10} {snr:>5} {e['duration_s']:>7.1f} {len(e['beats']):>5} "
              f"{len(e['segments']):>4} {len(e['changes']):>7} {e['gain_db']:>7.2f}")
    size = sum((args.out / e["path"]).stat().st_size for e in entries)
    total = sum(e["duration_s"] for e in entries)
    print(f"SUMMARY seed={args.seed} files={len(entries)} audio={total / 60:.1f} min size={size / 1e6:.1f} MB "
          f"renders={len(rendered)} worst_beat_offset={worst.check['worst_beat_offset_ms']:.2f} ms ({worst.name}) "
          f"max_clock_err={max(s.check['clock_err_ms'] for s in rendered):.2e} ms "
          f"time={elapsed_s:.1f} s -> {args.out}/set.json")


if __name__ == "__main__":
    main()
