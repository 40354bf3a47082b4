//! The online beat tracker on music with exact beats: mma grooves rendered by fluidsynth at
//! test time, the MIDI file's tempo and first note-on as truth, scored by mir_eval's
//! F-measure (+-70 ms, beats after 4 s). Skips without mma/fluidsynth unless CI is set.

mod common;

use std::path::Path;

use pamd::audio::{FEATURE_RATE, load_mono};
use pamd::eval::beat_f::f_measure;
use pamd::features::{BEAT, Extractor, FRAME_RATE, HOP, StreamingExtractor};
use pamd::rhythm::{Octave, TrackerConfig};

/// Grooves in styles and tempi across the range (tests/python/beat_eval.py scores ten).
const GROOVES: [(&str, u32); 3] = [("SoftRock", 84), ("Twist", 126), ("Trance", 138)];

fn vlq(data: &[u8], at: &mut usize) -> u64 {
    let mut v = 0u64;
    loop {
        let b = data[*at];
        *at += 1;
        v = (v << 7) | u64::from(b & 0x7f);
        if b & 0x80 == 0 {
            return v;
        }
    }
}

/// (tempo in BPM, time of the first note-on in seconds) of a constant-tempo MIDI file.
fn midi_truth(path: &Path) -> (f64, f64) {
    let data = std::fs::read(path).expect("read midi");
    assert_eq!(&data[..4], b"MThd");
    let division = u16::from_be_bytes([data[12], data[13]]) as f64;
    let mut at = 14;
    let (mut tempo_us, mut first_tick) = (None::<u32>, u64::MAX);
    while at + 8 <= data.len() {
        let len =
            u32::from_be_bytes([data[at + 4], data[at + 5], data[at + 6], data[at + 7]]) as usize;
        let (start, end) = (at + 8, at + 8 + len);
        at = end;
        let mut i = start;
        let (mut tick, mut status) = (0u64, 0u8);
        while i < end {
            tick += vlq(&data, &mut i);
            if data[i] & 0x80 != 0 {
                status = data[i];
                i += 1;
            }
            match status {
                0xff => {
                    let kind = data[i];
                    i += 1;
                    let n = vlq(&data, &mut i) as usize;
                    if kind == 0x51 {
                        let t = u32::from_be_bytes([0, data[i], data[i + 1], data[i + 2]]);
                        assert!(tempo_us.is_none_or(|u| u == t), "tempo changes");
                        tempo_us = Some(t);
                    }
                    i += n;
                }
                0xf0 | 0xf7 => {
                    let n = vlq(&data, &mut i) as usize;
                    i += n;
                }
                s => {
                    let n = if matches!(s & 0xf0, 0xc0 | 0xd0) {
                        1
                    } else {
                        2
                    };
                    if s & 0xf0 == 0x90 && data[i + 1] > 0 {
                        first_tick = first_tick.min(tick);
                    }
                    i += n;
                }
            }
        }
    }
    let spq = tempo_us.unwrap_or(500_000) as f64 / 1e6;
    (60.0 / spq, first_tick as f64 / division * spq)
}

/// The median gap between `beats`, seconds.
fn median_gap(beats: &[f64]) -> f64 {
    let mut d: Vec<f64> = beats.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    d.get(d.len() / 2).copied().unwrap_or(f64::NAN)
}

/// With [`Octave::KickBand`] the tracker finds the played beats (the MIDI file's); with the
/// default [`Octave::Offline`] it finds the offline beat track's, whose tempo on SoftRock
/// is the played one doubled.
#[test]
fn online_tracker_f_measure_on_mma_grooves() {
    if !common::groove_tools("online_tracker_f_measure_on_mma_grooves") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("pamd-beat-accuracy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let mut failures = Vec::new();
    for (style, bpm) in GROOVES {
        let (mid, wav) = common::render_groove(&dir, style, bpm, 16);
        let (true_bpm, first) = midi_truth(&mid);
        assert!(
            (true_bpm - bpm as f64).abs() < 0.01,
            "{style}: MIDI tempo {true_bpm}"
        );
        let audio = load_mono(&wav, FEATURE_RATE).expect("decode render");
        let end = audio.len() as f64 / FEATURE_RATE as f64;
        let period = 60.0 / true_bpm;
        let truth: Vec<f64> = (0..)
            .map(|k| first + k as f64 * period)
            .take_while(|&t| t < end)
            .filter(|&t| t >= 4.0)
            .collect();
        let mut kick_band = TrackerConfig::default();
        kick_band.tempo.octave = Octave::KickBand;
        let (beats, rows, to_confident) = stream(&audio, kick_band);
        let f = f_measure(&truth, &beats, 0.07);
        let ratio = period / median_gap(&beats);
        let octave = (ratio - 2.0).abs() < 0.16 || (ratio - 0.5).abs() < 0.04;
        println!(
            "{style:>9} {bpm:>3} BPM: F = {f:.3} ({} beats vs {} true after 4 s), tempo ratio {ratio:.3}{}, first confident beat {to_confident:.2} s after music start",
            beats.len(),
            truth.len(),
            if octave { " (octave error)" } else { "" },
        );
        if f < 0.85 || octave {
            failures.push(format!("{style} {bpm}: F = {f:.3}, tempo ratio {ratio:.3}"));
        }
        assert_eq!(rows, 1 + audio.len() / HOP, "{style}: streamed rows");

        // The default octave against the offline beat track, once a tempogram window
        // (8 s) and the switch after it have passed. The offline track marks the envelope's
        // peaks, which the tracker's beat times precede by the onset lag; its frames are
        // whole, so its median gap is within half a frame of the period. F >= 0.75 is
        // above the 0.67 that every other beat would score, below the tracker-to-MIDI 0.85:
        // the offline track is not the truth, it wanders on Trance by itself.
        let lag = TrackerConfig::default().onset_lag_frames;
        let offline: Vec<f64> = Extractor::new()
            .offline(&audio)
            .expect("offline features")
            .events(BEAT.start)
            .into_iter()
            .map(|f| (f as f64 - lag) / FRAME_RATE)
            .filter(|&t| t >= 12.0)
            .collect();
        let (beats, _, _) = stream(&audio, TrackerConfig::default());
        let beats: Vec<f64> = beats.into_iter().filter(|&t| t >= 12.0).collect();
        let ratio = median_gap(&offline) / median_gap(&beats);
        let f = f_measure(&offline, &beats, 0.07);
        println!(
            "{style:>9} {bpm:>3} BPM, offline octave: F = {f:.3} against the offline beat track after 12 s, tempo ratio {ratio:.3}"
        );
        if f < 0.75 || (ratio - 1.0).abs() > 0.1 {
            failures.push(format!(
                "{style} {bpm} against offline: F = {f:.3}, tempo ratio {ratio:.3}"
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        failures.is_empty(),
        "below F 0.85 (0.75 against offline) or octave errors: {failures:?}"
    );
}

/// Streams `audio` through a tracker made with `config`: its beats after 4 s, the feature
/// rows streamed, and seconds from the music's start to the first confident beat.
fn stream(audio: &[f32], config: TrackerConfig) -> (Vec<f64>, usize, f64) {
    let mut stream = StreamingExtractor::new(config);
    let mut rows = Vec::new();
    for chunk in audio.chunks(HOP) {
        stream.push(chunk, &mut rows).expect("push");
    }
    stream.finish(&mut rows).expect("finish");
    let tracker = stream.tracker();
    let beats = tracker
        .beats()
        .iter()
        .map(|b| b.time.0)
        .filter(|&t| t >= 4.0)
        .collect();
    let to_confident = tracker.time_to_confident_beat().map_or(f64::NAN, |s| s.0);
    (beats, rows.len(), to_confident)
}

/// A thrash-style pattern synthesised here at the feature rate: a kick (a 60 Hz tone
/// falling to 45 Hz, 150 ms) on every beat and a louder noise burst (snare and hat, 80 ms)
/// on every half-beat, so the full band's strongest pulse is the off-beat.
fn kick_and_off_beat_snare(bpm: f64, seconds: f64) -> Vec<f32> {
    let rate = FEATURE_RATE as f64;
    let period = 60.0 / bpm;
    let mut out = vec![0.0f32; (seconds * rate) as usize];
    let mut noise = 0x2545_f491u32;
    for (i, y) in out.iter_mut().enumerate() {
        let t = i as f64 / rate;
        let since_beat = t % period;
        let kick = if since_beat < 0.15 {
            let f = 45.0 + 15.0 * (-since_beat / 0.03).exp();
            (std::f64::consts::TAU * f * since_beat).sin() * (-since_beat / 0.05).exp()
        } else {
            0.0
        };
        noise ^= noise << 13;
        noise ^= noise >> 17;
        noise ^= noise << 5;
        let white = noise as f64 / u32::MAX as f64 * 2.0 - 1.0;
        let since_half = (t + period / 2.0) % period;
        let snare = if since_half < 0.08 {
            white * (-since_half / 0.02).exp()
        } else {
            0.0
        };
        *y = (0.5 * kick + 0.6 * snare) as f32;
    }
    out
}

#[test]
fn a_louder_off_beat_snare_does_not_pull_the_beat_off_the_kick() {
    let (bpm, seconds) = (150.0, 30.0);
    let audio = kick_and_off_beat_snare(bpm, seconds);
    let period = 60.0 / bpm;
    let kicks: Vec<f64> = (0..)
        .map(|k| k as f64 * period)
        .take_while(|&t| t < seconds)
        .filter(|&t| t >= 4.0)
        .collect();
    let snares: Vec<f64> = kicks.iter().map(|t| t + period / 2.0).collect();
    let (beats, _, _) = stream(&audio, TrackerConfig::default());
    let (on_kick, on_snare) = (
        f_measure(&kicks, &beats, 0.07),
        f_measure(&snares, &beats, 0.07),
    );
    println!(
        "kick {bpm} BPM, snare between: F = {on_kick:.3} on the kicks, {on_snare:.3} on the snares"
    );
    assert!(
        on_kick >= 0.85,
        "F on the kicks {on_kick:.3}, on the snares {on_snare:.3}"
    );
    // The full band alone (the kick/snare check switched off) locks to the snares: the
    // pattern is one the check must resolve.
    let mut full_only = TrackerConfig::default();
    full_only.phase.kick_lead = f64::INFINITY;
    let (beats, _, _) = stream(&audio, full_only);
    let (on_kick, on_snare) = (
        f_measure(&kicks, &beats, 0.07),
        f_measure(&snares, &beats, 0.07),
    );
    println!("full band only: F = {on_kick:.3} on the kicks, {on_snare:.3} on the snares");
    assert!(
        on_snare > on_kick,
        "full band only: kicks {on_kick:.3}, snares {on_snare:.3}"
    );
}
