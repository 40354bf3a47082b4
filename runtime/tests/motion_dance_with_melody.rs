//! Every dance-with-melody file through the readers, resampling, FK and contacts.

mod common;

use std::path::Path;

use pamd::motion::contacts::foot_contacts;
use pamd::motion::fk::joint_positions;
use pamd::motion::io::{LoadOptions, MotionError, load};
use pamd::motion::resample::to_fps;
use pamd::motion::skeleton::Joint;
use pamd::motion::{Fps, Motion};

/// INDEX.tsv rows: (name, frames, fps, non-finite frames).
fn index(dir: &Path) -> Vec<(String, usize, f64, usize)> {
    let text = std::fs::read_to_string(dir.join("INDEX.tsv")).expect("INDEX.tsv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .expect("INDEX.tsv header")
        .split('\t')
        .collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .expect("INDEX.tsv column")
    };
    let (n, fr, fps, nf) = (
        col("name"),
        col("frames"),
        col("fps"),
        col("nonfinite_frames"),
    );
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split('\t').collect();
            (
                c[n].to_string(),
                c[fr].parse().expect("frames"),
                c[fps].parse().expect("fps"),
                c[nf].parse().expect("nonfinite_frames"),
            )
        })
        .collect()
}

fn fraction(n: usize, of: usize) -> f64 {
    n as f64 / of.max(1) as f64
}

/// Up-axis, floor and contact checks on a 30 fps motion.
///
/// The floor is checked locally: these fits drift in height over a dance (the pelvis of
/// DANCE_C_1 rises 0.6 m over 166 s while the legs stay straight), so the world height of
/// the floor is not one number; the lowest foot joint sits a leg's length below the pelvis
/// and, within any one second, at nearly one height.
fn check_body(name: &str, m: &Motion) {
    let n = m.len();
    let (mut head_up, mut feet_down, mut leg_below) = (0, 0, 0);
    let mut lowest = Vec::with_capacity(n);
    for pose in &m.poses {
        let p = joint_positions(pose);
        let z = |j: Joint| p[j.index()].z;
        let pelvis = z(Joint::Pelvis);
        head_up += usize::from(z(Joint::Head) > pelvis + 0.3);
        feet_down +=
            usize::from(z(Joint::LAnkle) < pelvis - 0.4 && z(Joint::RAnkle) < pelvis - 0.4);
        let low = [Joint::LAnkle, Joint::RAnkle, Joint::LFoot, Joint::RFoot]
            .map(z)
            .into_iter()
            .fold(f32::INFINITY, f32::min);
        leg_below += usize::from((0.8..1.05).contains(&(pelvis - low)));
        lowest.push(low);
    }
    assert!(
        fraction(head_up, n) > 0.9,
        "{name}: head above the pelvis in {head_up} of {n} frames"
    );
    assert!(
        fraction(feet_down, n) > 0.9,
        "{name}: both ankles below the pelvis in {feet_down} of {n} frames"
    );
    assert!(
        fraction(leg_below, n) > 0.9,
        "{name}: lowest foot a leg below the pelvis in {leg_below} of {n} frames"
    );
    let mut spans: Vec<f32> = lowest
        .chunks_exact(30)
        .map(|w| {
            w.iter().copied().fold(f32::NEG_INFINITY, f32::max)
                - w.iter().copied().fold(f32::INFINITY, f32::min)
        })
        .collect();
    spans.sort_by(f32::total_cmp);
    let median = spans[spans.len() / 2];
    assert!(
        median < 0.1,
        "{name}: the lowest foot moves {median} m within a second (median)"
    );
    // Contacts: a dancer has a foot on the floor most of the time but is not always still.
    let contacts = foot_contacts(&m.poses, m.fps);
    let any = contacts
        .iter()
        .filter(|c| c.iter().any(|&v| v > 0.5))
        .count();
    let all = contacts
        .iter()
        .filter(|c| c.iter().all(|&v| v > 0.5))
        .count();
    assert!(
        fraction(any, n) > 0.3,
        "{name}: a foot in contact in only {any} of {n} frames"
    );
    assert!(
        fraction(all, n) < 0.9,
        "{name}: all four foot joints still in {all} of {n} frames"
    );
    eprintln!(
        "{name}: {n} frames at 30 fps, a foot in contact in {:.0}%, all four in {:.0}%",
        100.0 * fraction(any, n),
        100.0 * fraction(all, n)
    );
}

#[test]
fn every_file_loads_resamples_and_stands_up() {
    let Some(dir) = common::dance_with_melody("every_file_loads_resamples_and_stands_up") else {
        return;
    };
    let rows = index(&dir);
    assert_eq!(rows.len(), 61, "INDEX.tsv lists 61 captures");
    let thirty = Fps::CONTRACT;
    for (name, frames, fps, non_finite) in rows {
        let path = dir.join(format!("{name}.npz"));
        let m = match load(&path, &LoadOptions::default()) {
            Ok(m) => {
                assert_eq!(non_finite, 0, "{name} has non-finite frames but loaded");
                m
            }
            Err(MotionError::NonFinite {
                path: p,
                first_frame,
                frames: bad,
            }) => {
                assert_eq!((p, bad), (path.clone(), non_finite), "{name}");
                assert!(first_frame < frames);
                let m = load(
                    &path,
                    &LoadOptions {
                        trim_non_finite: true,
                        ..LoadOptions::default()
                    },
                )
                .unwrap();
                let t = m.meta.trimmed.clone().unwrap();
                assert_eq!(t.source_frames, frames);
                assert_eq!(m.len(), t.kept_end - t.kept_start);
                assert!(m.poses.iter().all(|p| p.is_finite()));
                m
            }
            Err(e) => panic!("{name}: {e}"),
        };
        if non_finite == 0 {
            assert_eq!(m.len(), frames, "{name} frames");
        }
        assert!(
            (m.fps.get() - fps).abs() < 1e-3,
            "{name}: {} against INDEX {fps}",
            m.fps
        );
        assert_eq!(m.meta.source_format.as_deref(), Some("dance-with-melody"));

        let r = to_fps(&m, thirty);
        let want = m.duration().as_secs_f64() * 30.0;
        assert!(
            r.len() as f64 >= want - 1e-6 && (r.len() as f64) < want + 1.0,
            "{name}: {} frames for {want}",
            r.len()
        );
        assert!((r.duration().as_secs_f64() - m.duration().as_secs_f64()).abs() < 1.0 / 30.0);
        check_body(&name, &r);
    }
}

#[test]
fn dance_r_1_names_its_first_nan_frame() {
    let Some(dir) = common::dance_with_melody("dance_r_1_names_its_first_nan_frame") else {
        return;
    };
    let path = dir.join("DANCE_R_1.npz");
    let e = load(&path, &LoadOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(
            e,
            MotionError::NonFinite {
                first_frame: 2769,
                frames: 606,
                ..
            }
        ),
        "{msg}"
    );
    assert!(
        msg.contains("DANCE_R_1.npz") && msg.contains("frame 2769"),
        "{msg}"
    );
    let m = load(
        &path,
        &LoadOptions {
            trim_non_finite: true,
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(m.len(), 2769);
    let t = m.meta.trimmed.unwrap();
    assert_eq!(
        (
            t.kept_start,
            t.kept_end,
            t.non_finite_frames,
            t.source_frames
        ),
        (0, 2769, 606, 3375)
    );
}
