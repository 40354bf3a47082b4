//! The bounds on what pamd reads from an audio file: sample rates, channel counts and sample
//! magnitudes.

/// The largest sample magnitude pamd reads, full scale being 1: 60 dB of headroom for float
/// files. Larger values are no recording, and near 1e18 they overflow the spectra to NaN.
pub const MAX_ABS_SAMPLE: f32 = 1000.0;

/// The sample rates pamd reads, Hz. Below 4 kHz is not music, and resampling it to the feature
/// rate would multiply the file's size (a crafted rate of 1 Hz asks for 40 GB); 768 kHz is the
/// highest rate audio interfaces record.
pub const SUPPORTED_RATES_HZ: std::ops::RangeInclusive<u32> = 4_000..=768_000;

/// The channel counts pamd reads: a WAVE_FORMAT_EXTENSIBLE mask names at most 32 speaker
/// positions, and symphonia's WAV reader panics on more (a shift past 32 bits).
pub const SUPPORTED_CHANNELS: std::ops::RangeInclusive<u16> = 1..=32;
