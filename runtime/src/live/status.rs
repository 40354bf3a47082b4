//! The live status line: tempo, beats, latency, generation headroom and loop jitter, read
//! from the threads' lock-free counters and written to stderr: twice a second to a terminal,
//! every 5 s to a log.

use super::config::LiveMode;
use super::pipeline::LiveStats;
use super::presence::{Presence, TOO_QUIET_DB};
use crate::playback::LoopProgress;
use std::io::{IsTerminal, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// What the robot does and how loud the input is: "dancing | input -23 dBFS", or
/// "no music: idling | input -61 dBFS (too quiet)"; `clipping` when samples reached full
/// scale since the last line.
pub fn input(stats: &LiveStats, clipping: bool) -> String {
    let presence = stats.presence();
    let doing = match presence {
        Presence::Music => "dancing".to_string(),
        Presence::Listening => "listening".to_string(),
        other => format!("{}: idling", other.describe()),
    };
    let level = stats.level_db();
    let gain = if clipping {
        " (clipping: turn the input down)"
    } else if level < f64::from(TOO_QUIET_DB) {
        " (too quiet)"
    } else {
        ""
    };
    format!("{doing} | input {level:.0} dBFS{gain}")
}

/// One status line from the counters; `clipping` as [`input`] takes it.
pub fn line(
    stats: &LiveStats,
    progress: &LoopProgress,
    mode: LiveMode,
    delay_s: f64,
    clipping: bool,
) -> String {
    let input = input(stats, clipping);
    let tempo = stats
        .tempo()
        .map_or("tempo -".to_string(), |t| format!("tempo {t:.1} BPM"));
    let conf = stats.confidence_milli.load(Ordering::Relaxed) as f64 / 1000.0;
    let latency = match mode {
        LiveMode::Lookahead => "lookahead".to_string(),
        LiveMode::Delay => format!("delay {delay_s:.1} s"),
    };
    let headroom = stats
        .headroom_s()
        .map_or("headroom -".to_string(), |h| format!("headroom {h:+.2} s"));
    let scored = stats.scored_frames.load(Ordering::Relaxed);
    let plausibility = if scored == 0 {
        String::new()
    } else {
        format!(
            " | implausible {}/{scored} (pulled {})",
            stats.implausible_frames.load(Ordering::Relaxed),
            stats.pulled_frames.load(Ordering::Relaxed)
        )
    };
    let sync_beats = stats.sync_beats.load(Ordering::Relaxed);
    let sync = if sync_beats == 0 {
        String::new()
    } else {
        format!(
            " | synced {}/{sync_beats}",
            stats.synced_beats.load(Ordering::Relaxed)
        )
    };
    let missed = progress.missed_deadlines.load(Ordering::Relaxed);
    let lost = progress.lost_replies.load(Ordering::Relaxed);
    let every = progress.read_every.load(Ordering::Relaxed);
    let bus = if missed == 0 && lost == 0 && every <= 1 {
        String::new()
    } else {
        format!(" | bus slow: skipped {missed} ticks, {lost} replies lost, reading every {every}")
    };
    format!(
        "{input} | {tempo} | beats {} (conf {conf:.2}) | {latency} | {headroom} | windows {} ({:.0} ms) | jitter {} µs (max {:.1} ms) | held {}{sync}{plausibility}{bus}",
        stats.beats.load(Ordering::Relaxed),
        stats.windows.load(Ordering::Relaxed),
        stats.last_generation_us.load(Ordering::Relaxed) as f64 / 1000.0,
        progress.last_late_us.load(Ordering::Relaxed),
        progress.max_late_us.load(Ordering::Relaxed) as f64 / 1000.0,
        progress.held_ticks.load(Ordering::Relaxed),
    )
}

/// The monitor's totals for the closing summary; `None` when nothing was scored.
pub fn plausibility_summary(stats: &LiveStats, threshold_rad: f32) -> Option<String> {
    let scored = stats.scored_frames.load(Ordering::Relaxed);
    (scored > 0).then(|| {
        format!(
            "plausibility: {} of {scored} generated frames past the pose prior's {threshold_rad:.3} rad ({} pulled toward the last plausible pose)",
            stats.implausible_frames.load(Ordering::Relaxed),
            stats.pulled_frames.load(Ordering::Relaxed)
        )
    })
}

/// The music's comings and goings for the closing summary: how often it stopped, how many
/// songs or tempi followed, samples clipped; `None` when it played throughout, unclipped.
pub fn music_summary(stats: &LiveStats) -> Option<String> {
    let changes = stats.presence_changes.load(Ordering::Relaxed);
    // The first change is the music's start.
    let stops = changes / 2;
    let segments = stats.segments.load(Ordering::Relaxed);
    let clipped = stats.clipped_samples.load(Ordering::Relaxed);
    (stops > 0 || segments > 0 || clipped > 0).then(|| {
        format!(
            "stopped {stops} times (idled meanwhile); {segments} new songs or tempi followed; {clipped} samples clipped"
        )
    })
}

/// Beat sync's totals for the closing summaries ("N of M beats met ..."); `None` when it was
/// off or met no beats.
pub fn sync_summary(stats: &LiveStats) -> Option<String> {
    let beats = stats.sync_beats.load(Ordering::Relaxed);
    (beats > 0).then(|| {
        format!(
            "{} of {beats} beats met by a speed minimum of the dance",
            stats.synced_beats.load(Ordering::Relaxed)
        )
    })
}

/// The status line's period on a terminal, where it is rewritten in place.
const TERMINAL_EVERY: Duration = Duration::from_millis(500);

/// To a log or a pipe, where each status is a new line, one every 10 periods: 5 s.
const LOG_EVERY_TICKS: u32 = 10;

/// Print the status line until `stop` is set: every [`TERMINAL_EVERY`] to a terminal, every
/// [`LOG_EVERY_TICKS`] of them to a log.
pub fn spawn(
    stats: Arc<LiveStats>,
    progress: Arc<LoopProgress>,
    mode: LiveMode,
    delay_s: f64,
    stop: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name("pamd-live-status".into())
        .spawn(move || {
            let tty = std::io::stderr().is_terminal();
            let every = if tty { 1 } else { LOG_EVERY_TICKS };
            let mut tick = 0u32;
            let mut clipped = 0;
            while !stop.load(Ordering::Relaxed) {
                std::thread::sleep(TERMINAL_EVERY);
                tick += 1;
                if !tick.is_multiple_of(every) {
                    continue;
                }
                let now_clipped = stats.clipped_samples.load(Ordering::Relaxed);
                let clipping = now_clipped > clipped;
                clipped = now_clipped;
                let text = line(&stats, &progress, mode, delay_s, clipping);
                let mut err = std::io::stderr().lock();
                let _ = if tty {
                    write!(err, "\r\x1b[2K{text}")
                } else {
                    writeln!(err, "{text}")
                };
                let _ = err.flush();
            }
            if tty {
                let _ = writeln!(std::io::stderr());
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_says_what_the_robot_does_and_how_loud_the_input_is() {
        let stats = LiveStats::default();
        stats
            .presence
            .store(Presence::Silent.code(), Ordering::Relaxed);
        stats
            .level_centi_db
            .store(((-61.0f64 + 200.0) * 100.0) as u64, Ordering::Relaxed);
        assert_eq!(
            input(&stats, false),
            "no music: idling | input -61 dBFS (too quiet)"
        );
        stats
            .presence
            .store(Presence::Music.code(), Ordering::Relaxed);
        stats
            .level_centi_db
            .store(((-0.2f64 + 200.0) * 100.0) as u64, Ordering::Relaxed);
        assert_eq!(
            input(&stats, true),
            "dancing | input -0 dBFS (clipping: turn the input down)"
        );
        stats
            .presence
            .store(Presence::NoBeat.code(), Ordering::Relaxed);
        stats
            .level_centi_db
            .store(((-24.0f64 + 200.0) * 100.0) as u64, Ordering::Relaxed);
        assert_eq!(input(&stats, false), "no beat: idling | input -24 dBFS");
        assert_eq!(music_summary(&stats), None);
        stats.presence_changes.store(5, Ordering::Relaxed);
        stats.segments.store(2, Ordering::Relaxed);
        assert_eq!(
            music_summary(&stats).as_deref(),
            Some(
                "stopped 2 times (idled meanwhile); 2 new songs or tempi followed; 0 samples clipped"
            )
        );
    }
}
