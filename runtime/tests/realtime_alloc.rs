//! The real-time paths allocate nothing: the capture callback's work (convert, down-mix,
//! push into the ring) and the output loop's targets in live mode (the hop buffer blending
//! the dance with the idle sway). A counting global allocator watches this thread while
//! they run.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use pamd::audio::capture::Downmixer;
use pamd::audio::ring::sample_ring;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; only counts calls on the current thread.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn the_callback_path_does_not_allocate() {
    let (mut writer, mut reader) = sample_ring(48_000);
    let mut mix = Downmixer::new(2);
    let i16_block: Vec<i16> = (0..2048).map(|i| (i * 13) as i16).collect();
    let f32_block: Vec<f32> = (0..20_000).map(|i| (i as f32 * 0.01).sin()).collect(); // > scratch
    let u8_block: Vec<u8> = (0..512).map(|i| i as u8).collect();
    let mut out = vec![0f32; 48_000];

    let before = allocations();
    let mut taken = 0;
    for _ in 0..4 {
        taken += mix.push(&i16_block, &mut writer);
        taken += mix.push(&f32_block, &mut writer);
        taken += mix.push(&u8_block, &mut writer);
        reader.read(&mut out);
    }
    // Overflow is counted, not allocated for.
    for _ in 0..10 {
        mix.push(&f32_block, &mut writer);
    }
    let after = allocations();
    assert_eq!(after - before, 0, "the callback path allocated");
    assert_eq!(taken, 4 * (1024 + 10_000 + 256));
    assert!(reader.dropped() > 0);
}

#[test]
fn down_mix_averages_the_channels() {
    let (mut writer, mut reader) = sample_ring(16);
    let mut mix = Downmixer::new(2);
    assert_eq!(
        mix.push(&[0.5f32, -0.5, 1.0, 0.0, 0.25, 0.25, 0.9], &mut writer),
        3
    );
    let mut out = [0f32; 16];
    assert_eq!(reader.read(&mut out), 3);
    assert_eq!(out[..3], [0.0, 0.5, 0.25]);
    assert_eq!(mix.push(&[i16::MIN, i16::MIN], &mut writer), 1);
    assert_eq!(reader.read(&mut out), 1);
    assert_eq!(out[0], -1.0);
}

#[test]
fn the_hop_buffer_blends_dance_and_idle_without_allocating() {
    use pamd::clock::{ManualClock, MusicClock};
    use pamd::live::hops::{Hop, HopBuffer, HopMessage};
    use pamd::live::idle::IdleCycle;
    use pamd::live::presence::{Presence, Transition};
    use pamd::playback::Targets;
    use std::sync::Arc;

    let robot = pamd::robot::load("op3").expect("op3");
    let n = robot.joints.len();
    let joints = robot.joints.iter().map(|j| j.name.clone()).collect();
    let idle = IdleCycle::new(&robot, pamd::retarget::LegMode::Stance);
    let (hops, incoming) = crossbeam_channel::bounded(8);
    let (recycle, _spent) = crossbeam_channel::bounded(8);
    let (changes, presence) = crossbeam_channel::bounded(8);
    let music = MusicClock::start(Arc::new(ManualClock::new()));
    let mut buffer =
        HopBuffer::new(joints, 30.0, 0.0, music, incoming, recycle).with_presence(idle, presence);
    let mut out = vec![0.0f32; n];
    buffer.at(0.0, &mut out);
    for (k, start) in [0usize, 150].into_iter().enumerate() {
        let angles = vec![0.1 * k as f32; 150 * n];
        hops.send(HopMessage::Hop(Hop {
            start_frame: start,
            angles,
        }))
        .expect("send");
    }
    for (frame, to) in [
        (30, Presence::Music),
        (150, Presence::Silent),
        (200, Presence::Music),
    ] {
        changes.send(Transition { frame, to }).expect("send");
    }

    let before = allocations();
    for tick in 1..1000 {
        buffer.at(f64::from(tick) / 100.0, &mut out);
    }
    assert_eq!(
        allocations() - before,
        0,
        "the hop buffer allocated while serving"
    );
    assert!(out.iter().all(|v| v.is_finite()));
}
