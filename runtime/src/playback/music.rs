//! The music of a playback, out through cpal, started on the dance's first tick.
//!
//! The output callback copies from a decoded buffer behind an atomic read position: it never
//! allocates, locks or blocks, so the sound cannot stall the servo loop or the other way round.

use crate::audio::{AudioError, load};
use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Why the music cannot play.
#[derive(Debug, thiserror::Error)]
pub enum MusicError {
    /// The file could not be decoded.
    #[error(transparent)]
    Audio(#[from] AudioError),
    /// This machine has no usable audio output.
    #[error("no audio output device ({0}); is a sound card or PulseAudio/PipeWire available?")]
    NoOutput(String),
    /// The device refused the stream.
    #[error("audio output: {0}")]
    Stream(String),
}

#[derive(Debug)]
struct Shared {
    samples: Vec<f32>,
    position: AtomicUsize,
    playing: AtomicBool,
}

/// A song ready to play on the default output device.
pub struct Music {
    stream: cpal::Stream,
    shared: Arc<Shared>,
    rate_hz: u32,
}

impl std::fmt::Debug for Music {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Music")
            .field("rate_hz", &self.rate_hz)
            .finish_non_exhaustive()
    }
}

impl Music {
    /// Decode `path` at the default output device's rate and open a paused stream.
    pub fn open(path: &Path) -> Result<Self, MusicError> {
        // A file that cannot be played is the file's fault, whatever the sound card.
        crate::audio::decode::probe(path)?;
        let host = cpal::default_host();
        let device = host
            .default_output_device()
            .ok_or_else(|| MusicError::NoOutput("the host reports none".into()))?;
        let config = device
            .default_output_config()
            .map_err(|e| MusicError::NoOutput(e.to_string()))?;
        let rate_hz = config.sample_rate().0;
        let channels = usize::from(config.channels()).max(1);
        let shared = Arc::new(Shared {
            samples: load(path, rate_hz)?.samples,
            position: AtomicUsize::new(0),
            playing: AtomicBool::new(false),
        });
        let feed = Arc::clone(&shared);
        let on_error = |e: cpal::StreamError| eprintln!("audio output: {e}");
        let stream = match config.sample_format() {
            cpal::SampleFormat::F32 => device.build_output_stream(
                &config.into(),
                move |out: &mut [f32], _: &cpal::OutputCallbackInfo| {
                    fill(&feed, out, channels, |v| v)
                },
                on_error,
                None,
            ),
            cpal::SampleFormat::I16 => device.build_output_stream(
                &config.into(),
                move |out: &mut [i16], _: &cpal::OutputCallbackInfo| {
                    fill(&feed, out, channels, |v| {
                        (v.clamp(-1.0, 1.0) * 32767.0) as i16
                    })
                },
                on_error,
                None,
            ),
            other => {
                return Err(MusicError::Stream(format!(
                    "unsupported sample format {other}"
                )));
            }
        }
        .map_err(|e| MusicError::Stream(e.to_string()))?;
        stream
            .play()
            .map_err(|e| MusicError::Stream(e.to_string()))?;
        Ok(Music {
            stream,
            shared,
            rate_hz,
        })
    }

    /// Start the song from its beginning (the stream is already running, silent until now).
    pub fn start(&self) {
        self.shared.position.store(0, Ordering::Release);
        self.shared.playing.store(true, Ordering::Release);
    }

    /// Seconds of music played so far.
    pub fn position_s(&self) -> f64 {
        self.shared.position.load(Ordering::Acquire) as f64 / f64::from(self.rate_hz)
    }

    /// Silence the output.
    pub fn stop(&self) {
        self.shared.playing.store(false, Ordering::Release);
        let _ = self.stream.pause();
    }
}

/// Fill an interleaved output buffer from the shared samples (silence before start and after
/// the end).
fn fill<T: Copy>(shared: &Shared, out: &mut [T], channels: usize, convert: impl Fn(f32) -> T) {
    let playing = shared.playing.load(Ordering::Acquire);
    let mut pos = shared.position.load(Ordering::Acquire);
    for frame in out.chunks_mut(channels) {
        let v = if playing {
            let v = shared.samples.get(pos).copied().unwrap_or(0.0);
            pos += 1;
            v
        } else {
            0.0
        };
        frame.fill(convert(v));
    }
    if playing {
        shared
            .position
            .store(pos.min(shared.samples.len()), Ordering::Release);
    }
}
