//! The audio and motion readers on generated headers: sample rates, channel counts, sizes,
//! frame counts, frame rates, array shapes and dtypes, compression ratios. Every file is read
//! or refused with a message, never a panic; what is read is no larger than the file can
//! hold. Then the binary itself, on the worst of them, under an address-space limit
//! (`prlimit --as`): a clean refusal, never an allocation past the stated bounds.

use proptest::collection::vec;
use proptest::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pamd-crafted-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

/// A RIFF/WAVE file from its header fields and however much data it really has.
#[allow(clippy::too_many_arguments)]
fn wav(tag: u16, channels: u16, rate: u32, bits: u16, claimed_data: u32, data: &[u8]) -> Vec<u8> {
    let block = channels.wrapping_mul(bits / 8);
    let mut fmt = Vec::new();
    fmt.extend(tag.to_le_bytes());
    fmt.extend(channels.to_le_bytes());
    fmt.extend(rate.to_le_bytes());
    fmt.extend(rate.wrapping_mul(u32::from(block)).to_le_bytes());
    fmt.extend(block.to_le_bytes());
    fmt.extend(bits.to_le_bytes());
    if tag == 0xFFFE {
        // WAVE_FORMAT_EXTENSIBLE: valid bits, channel mask, the PCM subformat GUID.
        fmt.extend(22u16.to_le_bytes());
        fmt.extend(bits.to_le_bytes());
        fmt.extend(0u32.to_le_bytes());
        fmt.extend([
            1, 0, 0, 0, 0, 0, 0x10, 0, 0x80, 0, 0, 0xAA, 0, 0x38, 0x9B, 0x71,
        ]);
    }
    let mut out = Vec::new();
    out.extend(b"RIFF");
    out.extend((4 + 8 + fmt.len() as u32 + 8 + data.len() as u32).to_le_bytes());
    out.extend(b"WAVE");
    out.extend(b"fmt ");
    out.extend((fmt.len() as u32).to_le_bytes());
    out.extend(&fmt);
    out.extend(b"data");
    out.extend(claimed_data.to_le_bytes());
    out.extend(data);
    out
}

/// An `.npy` member: a header stating `descr` and `shape`, then `data`.
fn npy(descr: &str, fortran: bool, shape: &[u64], data: &[u8]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(u64::to_string).collect();
    let shape = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(data);
    out
}

/// An `.npz` of `members`, each stored or deflated.
fn npz(path: &Path, members: &[(&str, Vec<u8>)], deflate: bool) {
    let file = std::fs::File::create(path).expect("create npz");
    let mut zip = zip::ZipWriter::new(file);
    let method = if deflate {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(method)
        .large_file(true);
    for (name, bytes) in members {
        zip.start_file(format!("{name}.npy"), options)
            .expect("member");
        zip.write_all(bytes).expect("member bytes");
    }
    zip.finish().expect("finish npz");
}

fn rate() -> impl Strategy<Value = u32> {
    prop_oneof![
        0u32..=8,
        3_990u32..=4_010,
        22_050u32..=22_050,
        767_990u32..=768_010,
        any::<u32>(),
    ]
}

fn dim() -> impl Strategy<Value = u64> {
    prop_oneof![
        0u64..=4,
        60u64..=80,
        Just(1u64 << 31),
        Just(1u64 << 40),
        any::<u64>()
    ]
}

fn descr() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "<f4", "<f8", ">f8", "<i4", "<i8", "|u1", "|b1", "<f2", "<c8", "|O", "<U5", "what",
    ])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn crafted_wav_headers_are_read_or_refused(
        tag in prop_oneof![Just(1u16), Just(3u16), Just(0xFFFEu16), any::<u16>()],
        channels in prop_oneof![0u16..=3, 250u16..=260, any::<u16>()],
        rate in rate(),
        bits in prop_oneof![Just(8u16), Just(16u16), Just(24u16), Just(32u16), Just(64u16), any::<u16>()],
        claimed in prop_oneof![Just(0u32), Just(u32::MAX), any::<u32>()],
        data in vec(any::<u8>(), 0..512),
    ) {
        let path = temp(&format!("h-{tag}-{channels}-{rate}-{bits}-{claimed}-{}.wav", data.len()));
        std::fs::write(&path, wav(tag, channels, rate, bits, claimed, &data)).unwrap();
        match pamd::audio::load_mono(&path, 22_050) {
            Ok(samples) => {
                // Never more than the bytes there are can hold, at the feature rate.
                let most = (data.len() as f64 * 22_050.0 / 4_000.0) as usize + 4_096;
                prop_assert!(samples.len() <= most, "{} samples from {} bytes", samples.len(), data.len());
                prop_assert!(samples.iter().all(|s| s.is_finite()));
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn crafted_npy_members_are_read_or_refused(
        field in prop::sample::select(vec!["motion", "poses", "smpl_poses", "trans"]),
        descr in descr(),
        fortran in any::<bool>(),
        shape in vec(dim(), 0..4),
        data in vec(any::<u8>(), 0..600),
        fps in prop_oneof![Just(0.0f64), Just(-30.0), Just(1e-6), Just(1e9), Just(f64::NAN), Just(30.0), any::<f64>()],
        deflate in any::<bool>(),
    ) {
        let path = temp(&format!("m-{field}-{}-{}.npz", shape.len(), data.len()));
        let fps_member = npy("<f8", false, &[], &fps.to_le_bytes());
        // AMASS states its rate as mocap_framerate, the others as fps.
        let rate_field = if field == "poses" { "mocap_framerate" } else { "fps" };
        npz(&path, &[(field, npy(descr, fortran, &shape, &data)), (rate_field, fps_member)], deflate);
        if let Err(e) = pamd::motion::io::load(&path, &Default::default()) {
            prop_assert!(!e.to_string().is_empty());
        }
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn crafted_bvh_headers_are_read_or_refused(
        frames in prop_oneof![0u64..=3, Just(1u64 << 40), any::<u64>()],
        frame_time in prop_oneof![Just("0"), Just("-0.01"), Just("1e-300"), Just("1e300"), Just("nan"), Just("0.0333333"), Just("x")],
        channels in prop_oneof![0usize..=7, Just(1000usize)],
        rows in 0usize..4,
    ) {
        let path = temp(&format!("b-{frames}-{channels}-{rows}.bvh"));
        let names = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"];
        let list: Vec<&str> = (0..channels).map(|i| names[i % names.len()]).collect();
        let mut text = format!(
            "HIERARCHY\nROOT Hips\n{{\n OFFSET 0 0 0\n CHANNELS {channels} {}\n End Site\n {{\n  OFFSET 0 1 0\n }}\n}}\nMOTION\nFrames: {frames}\nFrame Time: {frame_time}\n",
            list.join(" ")
        );
        for _ in 0..rows {
            text += &vec!["0.5"; channels].join(" ");
            text += "\n";
        }
        std::fs::write(&path, text).unwrap();
        if let Err(e) = pamd::motion::io::load(&path, &Default::default()) {
            prop_assert!(!e.to_string().is_empty());
        }
        let _ = std::fs::remove_file(&path);
    }
}

/// Address space the binary is allowed: the npz bound (512 MiB) and the program's own.
const ADDRESS_SPACE: &str = "--as=1610612736";

/// Run the binary under the address-space limit; its exit status and stderr.
fn limited(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new("prlimit")
        .arg(ADDRESS_SPACE)
        .arg(env!("CARGO_BIN_EXE_pamd"))
        .args(args)
        .output()
        .expect("prlimit runs (util-linux)");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_binary_refuses_crafted_files_within_an_address_space_limit() {
    // A header that once asked for 40 GB: 1 Hz.
    let slow = temp("rate-1.wav");
    std::fs::write(&slow, wav(1, 1, 1, 16, u32::MAX, &[0; 64])).unwrap();
    // A member that states 7 TB of float64 over 64 bytes.
    let huge = temp("huge-shape.npz");
    npz(
        &huge,
        &[
            ("motion", npy("<f8", false, &[1 << 40, 72], &[0; 64])),
            ("fps", npy("<f8", false, &[], &30.0f64.to_le_bytes())),
        ],
        true,
    );
    // A zip bomb: 1 GiB of zeros deflated to about a megabyte, past the 512 MiB bound.
    let bomb = temp("bomb.npz");
    {
        let file = std::fs::File::create(&bomb).unwrap();
        let mut zip = zip::ZipWriter::new(file);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .large_file(true);
        zip.start_file("motion.npy", options).unwrap();
        let header = npy("<f4", false, &[(1 << 28) / 72, 72], &[]);
        zip.write_all(&header).unwrap();
        let zeros = vec![0u8; 1 << 20];
        for _ in 0..1024 {
            zip.write_all(&zeros).unwrap();
        }
        zip.finish().unwrap();
    }
    // A BVH stating a trillion frames at one frame a microsecond.
    let bvh = temp("frames.bvh");
    std::fs::write(
        &bvh,
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1000000000000\nFrame Time: 0.000001\n0 0 0\n",
    )
    .unwrap();

    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["audio", "info", slow.to_str().unwrap()], "rate-1.wav"),
        (
            vec!["features", slow.to_str().unwrap(), "-o", "/dev/null"],
            "rate-1.wav",
        ),
        (
            vec!["motion", "info", huge.to_str().unwrap()],
            "huge-shape.npz",
        ),
        (vec!["motion", "info", bomb.to_str().unwrap()], "bomb.npz"),
        (vec!["motion", "info", bvh.to_str().unwrap()], "frames.bvh"),
        (
            vec![
                "play",
                bvh.to_str().unwrap(),
                "--robot",
                "op3",
                "--sim",
                "--fast",
            ],
            "frames.bvh",
        ),
    ];
    for (args, file) in cases {
        let (code, err) = limited(&args);
        // 1 is a refusal; an allocation failure aborts (134) and a panic exits 101.
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(err.contains(file), "{args:?} does not name the file: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("memory allocation"),
            "{err}"
        );
    }
}

/// Found by the property above: symphonia's WAV reader shifted a channel mask past 32 bits
/// (a panic) for a WAVE_FORMAT_EXTENSIBLE file stating 250 channels.
#[test]
fn more_channels_than_a_mask_holds_are_refused_before_decoding() {
    let path = temp("channels-250.wav");
    std::fs::write(&path, wav(0xFFFE, 250, 22_050, 8, 0, &[])).unwrap();
    let e = pamd::audio::load_mono(&path, 22_050)
        .unwrap_err()
        .to_string();
    assert!(e.contains("channels-250.wav"), "{e}");
    assert!(e.contains("states 250 channels; pamd reads 1 to 32"), "{e}");
}
