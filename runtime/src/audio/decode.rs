//! Decode an audio file (wav, flac, mp3, ogg/vorbis) to mono f32 at its own sample rate.
//!
//! Symphonia does the demuxing and decoding. This module adds what a dance robot's ears need
//! on top: one error per kind of bad file, each naming the file; packets the decoder rejects
//! are skipped (symphonia resyncs on the next one) and reported as [`DecodeWarning::Resynced`];
//! a stream shorter than its header declares is reported as [`DecodeWarning::Truncated`].
//! Warnings are values, so a caller chooses: [`super::load_mono`] refuses them, the CLI prints
//! them. No NaN or infinity is ever passed on.

use std::fs::File;
use std::io::Read;
use std::path::Path;
use std::time::Duration;

use super::limits::{MAX_ABS_SAMPLE, SUPPORTED_CHANNELS, SUPPORTED_RATES_HZ};
use symphonia::core::audio::{AudioBufferRef, SampleBuffer};
use symphonia::core::codecs::{CODEC_TYPE_NULL, CodecType, DecoderOptions};
use symphonia::core::errors::Error as SymError;
use symphonia::core::formats::{FormatOptions, FormatReader};
use symphonia::core::io::MediaSourceStream;
use symphonia::core::meta::MetadataOptions;
use symphonia::core::probe::Hint;
use symphonia::core::units::TimeBase;

use super::AudioError;

/// Consecutive demuxer errors after which the stream is declared unreadable (no resync).
const MAX_CONSECUTIVE_DEMUX_ERRORS: u32 = 16;
/// A skipped stretch longer than this is a broken timestamp, not lost packets.
const MAX_GAP_SECONDS: u64 = 600;

/// The container a file turned out to be, by its magic bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Container {
    /// RIFF/WAVE.
    Wav,
    /// Native FLAC.
    Flac,
    /// Ogg (vorbis inside, for this build).
    Ogg,
    /// MPEG audio elementary stream (with or without ID3).
    Mp3,
    /// Something symphonia accepted that the magic check does not name.
    Other,
}

impl Container {
    /// Short lower-case name, as the CLI prints it.
    pub fn name(self) -> &'static str {
        match self {
            Container::Wav => "wav",
            Container::Flac => "flac",
            Container::Ogg => "ogg",
            Container::Mp3 => "mp3",
            Container::Other => "other",
        }
    }
}

/// What a file's headers say about its audio track, before decoding.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamInfo {
    /// The container.
    pub container: Container,
    /// The codec's short name, e.g. "flac", "mp3", "vorbis", "pcm_s16le".
    pub codec: String,
    /// Sample rate of the track, Hz.
    pub sample_rate_hz: u32,
    /// Channel count of the track.
    pub channels: u16,
    /// Frames (samples per channel) the header declares, if it declares any.
    pub declared_frames: Option<u64>,
}

impl StreamInfo {
    /// The declared length as time, if the header declares one.
    pub fn declared_duration(&self) -> Option<Duration> {
        self.declared_frames
            .map(|n| Duration::from_secs_f64(n as f64 / f64::from(self.sample_rate_hz)))
    }
}

/// Something wrong with a file that still decoded to usable audio.
#[derive(Debug, Clone, PartialEq)]
pub enum DecodeWarning {
    /// The stream ended before the frame count its header declares, or inside a packet;
    /// what was there is kept.
    Truncated {
        /// Frames decoded.
        decoded_frames: u64,
        /// Frames the header declares (`None`: it declares none, and the last packet was cut).
        expected_frames: Option<u64>,
    },
    /// Malformed packets were skipped and decoding resynced on the next good one. Where the
    /// stream's timestamps give the hole's length (flac, ogg, wav) it is filled with silence,
    /// so later audio keeps its time; where they do not (mp3 counts its own packets) the later
    /// audio comes early by `unrecovered_frames`.
    Resynced {
        /// How many packets (or demuxer resyncs) were skipped.
        count: u64,
        /// Index of the first skipped packet over the audio track.
        first_packet: u64,
        /// Stream time where the first skipped packet starts.
        first_at: Duration,
        /// Frames the header declares that neither decoded nor were filled (0 if unknown).
        unrecovered_frames: u64,
    },
}

impl DecodeWarning {
    /// The same fact as an error about `path`, for callers that refuse imperfect files.
    pub fn to_error(&self, path: &Path) -> AudioError {
        let path = path.to_path_buf();
        match *self {
            DecodeWarning::Truncated {
                decoded_frames,
                expected_frames,
            } => AudioError::Truncated {
                path,
                decoded_frames,
                expected_frames,
            },
            DecodeWarning::Resynced {
                count,
                first_packet,
                first_at,
                unrecovered_frames,
            } => AudioError::Resynced {
                path,
                count,
                first_packet,
                first_at,
                unrecovered_frames,
            },
        }
    }
}

/// A decoded file: mono samples at the file's own rate, with what was wrong with it.
#[derive(Debug, Clone)]
pub struct DecodedAudio {
    /// Mono samples (the mean of the channels), nominally in [-1, 1], all finite.
    pub samples: Vec<f32>,
    /// What the headers said.
    pub info: StreamInfo,
    /// Truncation and resync reports; empty for a clean file.
    pub warnings: Vec<DecodeWarning>,
}

impl DecodedAudio {
    /// Length of the decoded audio.
    pub fn duration(&self) -> Duration {
        Duration::from_secs_f64(self.samples.len() as f64 / f64::from(self.info.sample_rate_hz))
    }
}

/// Read a file's headers: container, codec, rate, channels, declared length.
pub fn probe(path: &Path) -> Result<StreamInfo, AudioError> {
    Ok(open(path)?.info)
}

/// Decode a whole file to mono at its own rate.
///
/// Errors: [`AudioError::Open`], [`AudioError::EmptyFile`], [`AudioError::UnsupportedFormat`],
/// [`AudioError::UnsupportedCodec`], [`AudioError::NoAudioTrack`], [`AudioError::NoSamples`],
/// [`AudioError::Corrupt`] (the demuxer cannot go on, or no packet decodes),
/// [`AudioError::NonFinite`], [`AudioError::OutOfRange`], [`AudioError::BadParameters`].
pub fn decode_mono(path: &Path) -> Result<DecodedAudio, AudioError> {
    let Opened {
        mut reader,
        track_id,
        time_base,
        info,
    } = open(path)?;
    let mut decoder = symphonia::default::get_codecs()
        .make(
            &reader
                .tracks()
                .iter()
                .find(|t| t.id == track_id)
                .map(|t| t.codec_params.clone())
                .ok_or_else(|| AudioError::NoAudioTrack {
                    path: path.to_path_buf(),
                })?,
            &DecoderOptions::default(),
        )
        .map_err(|e| match e {
            SymError::Unsupported(_) => AudioError::UnsupportedCodec {
                path: path.to_path_buf(),
                codec: info.codec.clone(),
            },
            other => AudioError::Corrupt {
                path: path.to_path_buf(),
                at: Duration::ZERO,
                packet: 0,
                detail: format!("cannot set up the {} decoder: {other}", info.codec),
            },
        })?;

    let rate = info.sample_rate_hz;
    let at = |frames: u64| Duration::from_secs_f64(frames as f64 / f64::from(rate));
    let to_frames = |ts: u64| match time_base {
        Some(tb) if tb.numer > 0 && tb.denom > 0 => {
            (u128::from(ts) * u128::from(tb.numer) * u128::from(rate) / u128::from(tb.denom)) as u64
        }
        _ => ts,
    };
    let max_gap = u64::from(rate) * MAX_GAP_SECONDS;
    let corrupt = |at_frame: u64, packet: u64, detail: String| AudioError::Corrupt {
        path: path.to_path_buf(),
        at: at(at_frame),
        packet,
        detail,
    };
    // The header's frame count is a hint, not a promise: reserve at most 10 minutes from it.
    let reserve = info.declared_frames.unwrap_or(0).min(u64::from(rate) * 600);
    let mut out = MonoOut::with_capacity(reserve);
    let mut decoded_any = false;
    let mut packet_index: u64 = 0;
    // Where the next packet should start on the track's timeline, in frames.
    let mut expected_start: Option<u64> = None;
    let mut resync: Option<DecodeWarning> = None;
    let mut demux_errors = 0u32;
    let mut demux_trouble = false;
    let mut cut_mid_packet = false;

    loop {
        let packet = match reader.next_packet() {
            Ok(p) => {
                demux_errors = 0;
                p
            }
            Err(SymError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => break,
            // A chained stream (new parameters) ends the track as far as this decoder goes.
            Err(SymError::ResetRequired) => break,
            Err(SymError::DecodeError(msg)) => {
                demux_errors += 1;
                if demux_errors >= MAX_CONSECUTIVE_DEMUX_ERRORS {
                    let detail = format!("the demuxer cannot resync: {msg}");
                    return Err(corrupt(out.frames(), packet_index, detail));
                }
                // Noted (and the gap filled) when the next good packet comes.
                demux_trouble = true;
                continue;
            }
            Err(e) => return Err(corrupt(out.frames(), packet_index, e.to_string())),
        };
        if packet.track_id() != track_id {
            continue;
        }
        let this_packet = packet_index;
        packet_index += 1;
        let start = to_frames(packet.ts());
        let length = to_frames(packet.dur());
        let gap = expected_start.map_or(0, |expected| start.saturating_sub(expected));
        if demux_trouble && gap == 0 {
            // The demuxer resynced but its timestamps do not show how much it skipped.
            note_resync(&mut resync, this_packet, at(out.frames()));
        }
        demux_trouble = false;
        if gap > 0 {
            // The demuxer skipped data to resync: keep the timeline with silence.
            if gap > max_gap {
                let detail = format!("timestamp jumps ahead by {gap} frames");
                return Err(corrupt(out.frames(), this_packet, detail));
            }
            note_resync(&mut resync, this_packet, at(out.frames()));
            out.silence(gap);
        }
        expected_start = Some(start.saturating_add(length));
        let decoded = match decoder.decode(&packet) {
            Ok(d) => d,
            Err(SymError::DecodeError(_)) => {
                // Symphonia's contract: a decode error spoils this packet only. Its length of
                // silence keeps the later audio at its time.
                note_resync(&mut resync, this_packet, at(out.frames()));
                out.silence(length.min(max_gap));
                continue;
            }
            Err(SymError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                // The last packet was cut off inside: a truncated file.
                cut_mid_packet = true;
                break;
            }
            Err(e) => return Err(corrupt(out.frames(), this_packet, e.to_string())),
        };
        let spec = *decoded.spec();
        if spec.rate != rate {
            return Err(AudioError::BadParameters {
                path: path.to_path_buf(),
                detail: format!(
                    "sample rate changes from {rate} Hz to {} Hz at packet {this_packet}",
                    spec.rate
                ),
            });
        }
        if let Some((frame, value)) = out.push(decoded) {
            let path = path.to_path_buf();
            return Err(if value.is_finite() {
                AudioError::OutOfRange { path, frame, value }
            } else {
                AudioError::NonFinite { path, frame }
            });
        }
        decoded_any = true;
    }
    let frames = out.frames();
    let samples = out.samples;

    let mut warnings = Vec::new();
    if !decoded_any {
        return Err(match resync {
            Some(DecodeWarning::Resynced {
                first_packet,
                first_at,
                ..
            }) => AudioError::Corrupt {
                path: path.to_path_buf(),
                at: first_at,
                packet: first_packet,
                detail: "no packet of the audio track decodes".into(),
            },
            _ => AudioError::NoSamples {
                path: path.to_path_buf(),
            },
        });
    }
    let shortfall = info
        .declared_frames
        .map_or(0, |expected| expected.saturating_sub(frames));
    if let Some(DecodeWarning::Resynced {
        count,
        first_packet,
        first_at,
        ..
    }) = resync
    {
        // After a resync a shortfall is audio lost in the middle, not a cut-off end.
        warnings.push(DecodeWarning::Resynced {
            count,
            first_packet,
            first_at,
            unrecovered_frames: shortfall,
        });
        return Ok(DecodedAudio {
            samples,
            info,
            warnings,
        });
    }
    match info.declared_frames {
        Some(expected) if frames < expected => warnings.push(DecodeWarning::Truncated {
            decoded_frames: frames,
            expected_frames: Some(expected),
        }),
        None if cut_mid_packet => warnings.push(DecodeWarning::Truncated {
            decoded_frames: frames,
            expected_frames: None,
        }),
        _ => {}
    }
    Ok(DecodedAudio {
        samples,
        info,
        warnings,
    })
}

/// The mono output: decoded samples plus silence standing in for skipped data, so its length
/// is the position on the track's timeline.
struct MonoOut {
    samples: Vec<f32>,
    scratch: Option<SampleBuffer<f32>>,
}

impl MonoOut {
    fn with_capacity(frames: u64) -> Self {
        let capacity = usize::try_from(frames.min(1 << 28)).unwrap_or(0);
        MonoOut {
            samples: Vec::with_capacity(capacity),
            scratch: None,
        }
    }

    fn frames(&self) -> u64 {
        self.samples.len() as u64
    }

    fn silence(&mut self, frames: u64) {
        let n = usize::try_from(frames).unwrap_or(0);
        self.samples.extend(std::iter::repeat_n(0.0, n));
    }

    /// Append the channel mean of `decoded`; `Some((frame, mean))` at the first frame whose
    /// mean is non-finite or beyond [`MAX_ABS_SAMPLE`].
    fn push(&mut self, decoded: AudioBufferRef<'_>) -> Option<(u64, f32)> {
        let spec = *decoded.spec();
        let channels = spec.channels.count();
        if channels == 0 || decoded.frames() == 0 {
            return None;
        }
        let needed = decoded.capacity();
        let buf = match &mut self.scratch {
            Some(b) if b.capacity() >= needed * channels => b,
            _ => self.scratch.insert(SampleBuffer::new(needed as u64, spec)),
        };
        buf.copy_interleaved_ref(decoded);
        let inv = 1.0 / channels as f32;
        for frame in buf.samples().chunks_exact(channels) {
            let mean = frame.iter().sum::<f32>() * inv;
            if !mean.is_finite() || mean.abs() > MAX_ABS_SAMPLE {
                return Some((self.samples.len() as u64, mean));
            }
            self.samples.push(mean);
        }
        None
    }
}

fn note_resync(slot: &mut Option<DecodeWarning>, packet: u64, at: Duration) {
    match slot {
        Some(DecodeWarning::Resynced { count, .. }) => *count += 1,
        _ => {
            *slot = Some(DecodeWarning::Resynced {
                count: 1,
                first_packet: packet,
                first_at: at,
                unrecovered_frames: 0,
            })
        }
    }
}

struct Opened {
    reader: Box<dyn FormatReader>,
    track_id: u32,
    time_base: Option<TimeBase>,
    info: StreamInfo,
}

fn open(path: &Path) -> Result<Opened, AudioError> {
    let owned = || path.to_path_buf();
    let mut file = File::open(path).map_err(|source| AudioError::Open {
        path: owned(),
        source,
    })?;
    let len = file
        .metadata()
        .map_err(|source| AudioError::Open {
            path: owned(),
            source,
        })?
        .len();
    if len == 0 {
        return Err(AudioError::EmptyFile { path: owned() });
    }
    let mut head = [0u8; 4096];
    let got = read_up_to(&mut file, &mut head).map_err(|source| AudioError::Open {
        path: owned(),
        source,
    })?;
    let magic = &head[..got];
    // Before symphonia reads the header: its WAV reader panics on a stated rate of 0 and on
    // more channels than a channel mask holds.
    if let Some(rate) = wav_stated_rate(magic) {
        check_rate(path, rate, "the fmt chunk's ")?;
    }
    if let Some(channels) = wav_stated_channels(magic)
        && !SUPPORTED_CHANNELS.contains(&channels)
    {
        return Err(AudioError::BadParameters {
            path: owned(),
            detail: format!(
                "the fmt chunk states {channels} channels; pamd reads {} to {}",
                SUPPORTED_CHANNELS.start(),
                SUPPORTED_CHANNELS.end()
            ),
        });
    }
    let file = File::open(path).map_err(|source| AudioError::Open {
        path: owned(),
        source,
    })?;

    let mut hint = Hint::new();
    if let Some(ext) = path.extension().and_then(|e| e.to_str()) {
        hint.with_extension(ext);
    }
    let stream = MediaSourceStream::new(Box::new(file), Default::default());
    let probed = symphonia::default::get_probe()
        .format(
            &hint,
            stream,
            &FormatOptions::default(),
            &MetadataOptions::default(),
        )
        .map_err(|e| probe_error(path, magic, e))?;
    let reader = probed.format;
    let track = reader
        .tracks()
        .iter()
        .find(|t| t.codec_params.codec != CODEC_TYPE_NULL && t.codec_params.sample_rate.is_some())
        .ok_or_else(|| AudioError::NoAudioTrack { path: owned() })?;
    let params = &track.codec_params;
    let sample_rate_hz = params.sample_rate.unwrap_or(0);
    check_rate(path, sample_rate_hz, "")?;
    let channels = params.channels.map(|c| c.count()).unwrap_or(0);
    let channels = u16::try_from(channels).map_err(|_| AudioError::BadParameters {
        path: owned(),
        detail: format!("{channels} channels"),
    })?;
    let info = StreamInfo {
        container: sniff(magic),
        codec: codec_name(params.codec),
        sample_rate_hz,
        channels,
        declared_frames: params.n_frames,
    };
    Ok(Opened {
        track_id: track.id,
        time_base: params.time_base,
        reader,
        info,
    })
}

/// A stream at `rate_hz` is refused, naming the file and `field`, outside
/// [`SUPPORTED_RATES_HZ`].
fn check_rate(path: &Path, rate_hz: u32, field: &str) -> Result<(), AudioError> {
    if SUPPORTED_RATES_HZ.contains(&rate_hz) {
        return Ok(());
    }
    Err(AudioError::BadParameters {
        path: path.to_path_buf(),
        detail: format!(
            "{field}sample rate {rate_hz} Hz is outside the {}-{} Hz pamd reads",
            SUPPORTED_RATES_HZ.start(),
            SUPPORTED_RATES_HZ.end()
        ),
    })
}

/// The body of a RIFF/WAVE file's `fmt ` chunk (format tag, channels, rate, ...), if `head`
/// (the file's first bytes) reaches it.
fn wav_fmt_chunk(head: &[u8]) -> Option<&[u8]> {
    if head.get(..4)? != b"RIFF" || head.get(8..12)? != b"WAVE" {
        return None;
    }
    let mut at = 12usize;
    loop {
        let id = head.get(at..at + 4)?;
        let size = u32::from_le_bytes(head.get(at + 4..at + 8)?.try_into().ok()?);
        let size = usize::try_from(size).ok()?;
        if id == b"fmt " {
            return head.get(at + 8..(at + 8).saturating_add(size).min(head.len()));
        }
        at = at
            .checked_add(8)?
            .checked_add(size)?
            .checked_add(size & 1)?;
    }
}

/// The channel count a WAV file's `fmt ` chunk states.
fn wav_stated_channels(head: &[u8]) -> Option<u16> {
    Some(u16::from_le_bytes(
        wav_fmt_chunk(head)?.get(2..4)?.try_into().ok()?,
    ))
}

/// The sample rate a WAV file's `fmt ` chunk states.
fn wav_stated_rate(head: &[u8]) -> Option<u32> {
    Some(u32::from_le_bytes(
        wav_fmt_chunk(head)?.get(4..8)?.try_into().ok()?,
    ))
}

fn read_up_to(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match file.read(&mut buf[got..])? {
            0 => break,
            n => got += n,
        }
    }
    Ok(got)
}

fn probe_error(path: &Path, magic: &[u8], e: SymError) -> AudioError {
    let path = path.to_path_buf();
    match e {
        SymError::Unsupported(msg) => {
            let detail = match wav_format_tag(magic) {
                Some(tag) => format!("{msg} (WAVE format tag {tag:#06x})"),
                None => msg.to_string(),
            };
            AudioError::UnsupportedFormat { path, detail }
        }
        SymError::IoError(io)
            if io.kind() == std::io::ErrorKind::UnexpectedEof
                && sniff(magic) == Container::Other =>
        {
            AudioError::UnsupportedFormat {
                path,
                detail: "no known audio format found in the file".into(),
            }
        }
        SymError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            AudioError::Corrupt {
                path,
                at: Duration::ZERO,
                packet: 0,
                detail: "the file ends inside its header".into(),
            }
        }
        other => AudioError::Corrupt {
            path,
            at: Duration::ZERO,
            packet: 0,
            detail: format!("bad header: {other}"),
        },
    }
}

/// The `fmt ` chunk's format tag of a RIFF/WAVE file whose `fmt ` chunk comes first.
fn wav_format_tag(magic: &[u8]) -> Option<u16> {
    Some(u16::from_le_bytes(
        wav_fmt_chunk(magic)?.get(..2)?.try_into().ok()?,
    ))
}

fn sniff(magic: &[u8]) -> Container {
    match magic {
        [
            b'R',
            b'I',
            b'F',
            b'F',
            _,
            _,
            _,
            _,
            b'W',
            b'A',
            b'V',
            b'E',
            ..,
        ] => Container::Wav,
        [b'f', b'L', b'a', b'C', ..] => Container::Flac,
        [b'O', b'g', b'g', b'S', ..] => Container::Ogg,
        [b'I', b'D', b'3', ..] => Container::Mp3,
        [0xff, b, ..] if b & 0xe0 == 0xe0 => Container::Mp3,
        _ => Container::Other,
    }
}

/// A codec's short name: symphonia's own for codecs this build decodes, else from a table of
/// the ids symphonia knows but this build does not decode.
pub fn codec_name(codec: CodecType) -> String {
    use symphonia::core::codecs as c;
    if let Some(d) = symphonia::default::get_codecs().get_codec(codec) {
        return d.short_name.to_string();
    }
    const KNOWN: &[(CodecType, &str)] = &[
        (c::CODEC_TYPE_AAC, "aac"),
        (c::CODEC_TYPE_ALAC, "alac"),
        (c::CODEC_TYPE_OPUS, "opus"),
        (c::CODEC_TYPE_SPEEX, "speex"),
        (c::CODEC_TYPE_MP1, "mp1"),
        (c::CODEC_TYPE_MP2, "mp2"),
        (c::CODEC_TYPE_ADPCM_MS, "adpcm_ms"),
        (c::CODEC_TYPE_ADPCM_IMA_WAV, "adpcm_ima_wav"),
        (c::CODEC_TYPE_ADPCM_IMA_QT, "adpcm_ima_qt"),
        (c::CODEC_TYPE_ADPCM_G722, "adpcm_g722"),
        (c::CODEC_TYPE_ADPCM_G726, "adpcm_g726"),
        (c::CODEC_TYPE_WMA, "wma"),
        (c::CODEC_TYPE_EAC3, "eac3"),
        (c::CODEC_TYPE_DCA, "dca"),
        (c::CODEC_TYPE_WAVPACK, "wavpack"),
        (c::CODEC_TYPE_MONKEYS_AUDIO, "ape"),
        (c::CODEC_TYPE_TTA, "tta"),
        (c::CODEC_TYPE_MUSEPACK, "musepack"),
    ];
    KNOWN
        .iter()
        .find(|(id, _)| *id == codec)
        .map(|(_, n)| n.to_string())
        .unwrap_or_else(|| format!("unknown (symphonia codec id {codec})"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::wav::{WavFormat, wav_bytes};

    #[test]
    fn containers_are_named_by_their_magic() {
        assert_eq!(
            sniff(&wav_bytes(8000, 1, WavFormat::Pcm16, &[0.0])),
            Container::Wav
        );
        assert_eq!(sniff(b"fLaC\0\0\0\x22"), Container::Flac);
        assert_eq!(sniff(b"OggS\0\x02"), Container::Ogg);
        assert_eq!(sniff(b"ID3\x04\0"), Container::Mp3);
        assert_eq!(sniff(&[0xff, 0xfb, 0x90, 0x64]), Container::Mp3);
        assert_eq!(sniff(b"hello"), Container::Other);
        assert_eq!(sniff(b""), Container::Other);
    }

    #[test]
    fn wave_format_tag_is_read_from_the_fmt_chunk() {
        let mut b = wav_bytes(8000, 1, WavFormat::Float32, &[0.0]);
        assert_eq!(wav_format_tag(&b), Some(3));
        b[20..22].copy_from_slice(&0x0055u16.to_le_bytes());
        assert_eq!(wav_format_tag(&b), Some(0x55));
        assert_eq!(wav_format_tag(&b[..20]), None);
        assert_eq!(
            wav_format_tag(b"RIFF\0\0\0\0AVI LIST\0\0\0\0\0\0\0\0\0\0"),
            None
        );
    }

    #[test]
    fn codec_names_cover_decodable_and_known_undecodable_codecs() {
        use symphonia::core::codecs as c;
        assert_eq!(codec_name(c::CODEC_TYPE_FLAC), "flac");
        assert_eq!(codec_name(c::CODEC_TYPE_VORBIS), "vorbis");
        assert_eq!(codec_name(c::CODEC_TYPE_AAC), "aac");
        assert_eq!(codec_name(c::CODEC_TYPE_OPUS), "opus");
        let odd = c::decl_codec_type(b"zzzz");
        assert!(codec_name(odd).starts_with("unknown (symphonia codec id 0x"));
    }
}
