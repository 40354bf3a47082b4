//! The motion readers against committed fixtures (tests/fixtures/motion, written by
//! tests/python/make_motion_fixtures.py), round trips through the writers, and bad files.

use std::path::{Path, PathBuf};

use glam::{Mat3, Quat, Vec3};
use pamd::motion::fk::joint_positions;
use pamd::motion::io::{LoadOptions, MotionError, load, save};
use pamd::motion::{Fps, Metadata, Motion, Pose};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures/motion")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pamd-motion-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir.join(name)
}

/// Compare a loaded motion with the script's expected z-up joints and rotation matrices.
fn check_against_expected(m: &Motion, family: &str) {
    let joints = pamd::npy::read(&fixture(&format!("{family}_expected_joints.npy")))
        .expect("expected joints fixture");
    let rotmats = pamd::npy::read(&fixture(&format!("{family}_expected_rotmats.npy")))
        .expect("expected rotations fixture");
    assert_eq!(joints.shape, vec![m.len(), 24, 3], "{family}");
    let (joints, rotmats) = (joints.to_f32(), rotmats.to_f32());
    for (f, pose) in m.poses.iter().enumerate() {
        let p = joint_positions(pose);
        for j in 0..24 {
            let want = Vec3::from_slice(&joints[(f * 24 + j) * 3..]);
            assert!(
                (p[j] - want).length() < 1e-5,
                "{family} frame {f} joint {j}: {} vs {want}",
                p[j]
            );
            let r = &rotmats[(f * 24 + j) * 9..];
            let want = Mat3::from_cols_slice(r).transpose();
            assert!(
                Mat3::from_quat(pose.rotations[j]).abs_diff_eq(want, 1e-5),
                "{family} frame {f} joint {j} rotation"
            );
        }
    }
}

#[test]
fn aist_pickles_in_every_protocol() {
    for p in [2, 4, 5] {
        let m = load(&fixture(&format!("aist_p{p}.pkl")), &LoadOptions::default()).unwrap();
        assert_eq!(m.fps, Fps::new(60.0).unwrap());
        assert_eq!(m.meta.source_format.as_deref(), Some("aist"));
        assert_eq!(m.len(), 5);
        // The script's metres: y-up (0.1 i, 0.9 + 0.01 i, -0.05 i) is z-up (0.1 i, 0.05 i, 0.9 + 0.01 i).
        let r = m.poses[2].root;
        assert!((r - Vec3::new(0.2, 0.1, 0.92)).length() < 1e-5, "{r}");
        check_against_expected(&m, "aist");
    }
}

/// Column-major arrays in both pickle forms (BUILD with is_fortran; `_frombuffer` order 'F').
#[test]
fn fortran_order_pickles() {
    for p in [2, 5] {
        let m = load(
            &fixture(&format!("aist_fortran_p{p}.pkl")),
            &LoadOptions::default(),
        )
        .unwrap();
        check_against_expected(&m, "aist");
    }
}

/// Files written with numpy 1.x name `numpy.core`, not `numpy._core` (AIST++ is one).
#[test]
fn numpy_1_module_names() {
    for p in [2, 4, 5] {
        let bytes = std::fs::read(fixture(&format!("aist_p{p}.pkl"))).unwrap();
        let (from, to) = (&b"numpy._core."[..], &b"numpy.core."[..]);
        let mut out: Vec<u8> = Vec::new();
        let mut i = 0;
        let mut replaced = 0;
        while i < bytes.len() {
            if bytes[i..].starts_with(from) {
                // Protocol 4 and 5 name modules with SHORT_BINUNICODE: fix its length byte.
                if p > 2 {
                    let len = out.last_mut().unwrap();
                    *len -= 1;
                }
                out.extend_from_slice(to);
                i += from.len();
                replaced += 1;
            } else {
                out.push(bytes[i]);
                i += 1;
            }
        }
        assert!(replaced > 0, "protocol {p}");
        let path = scratch(&format!("numpy1_p{p}.pkl"));
        std::fs::write(&path, out).unwrap();
        let m = load(&path, &LoadOptions::default()).unwrap();
        check_against_expected(&m, "aist");
    }
}

#[test]
fn edge_pickles_in_every_protocol() {
    for p in [2, 4, 5] {
        let path = fixture(&format!("edge_p{p}.pkl"));
        let m = load(&path, &LoadOptions::default()).unwrap();
        assert_eq!((m.fps, m.len()), (Fps::CONTRACT, 5));
        assert_eq!(m.meta.source_format.as_deref(), Some("edge"));
        check_against_expected(&m, "edge");
    }
}

#[test]
fn amass_npz_deflated_and_stored() {
    for name in ["amass_deflated.npz", "amass_stored.npz"] {
        let m = load(&fixture(name), &LoadOptions::default()).unwrap();
        assert_eq!((m.fps, m.len()), (Fps::new(120.0).unwrap(), 5), "{name}");
        assert_eq!(m.meta.source_format.as_deref(), Some("amass"));
        assert_eq!(m.meta.betas.as_ref().map(Vec::len), Some(16));
        check_against_expected(&m, "amass");
    }
}

#[test]
fn bad_fixtures_name_file_and_field() {
    let e = load(&fixture("bad_aist_no_trans.pkl"), &LoadOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(&e, MotionError::MissingField { field, .. } if field == "smpl_trans"),
        "{msg}"
    );
    assert!(
        msg.contains("bad_aist_no_trans.pkl") && msg.contains("smpl_poses"),
        "{msg}"
    );

    let e = load(&fixture("bad_edge_full_pose.pkl"), &LoadOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("bad_edge_full_pose.pkl")
            && msg.contains("'full_pose'")
            && msg.contains("(5, 24, 3)")
            && msg.contains("[3, 24, 3]"),
        "{msg}"
    );
}

#[test]
fn truncated_files_are_errors_naming_the_file() {
    for (name, ext) in [
        ("edge_p4.pkl", "pkl"),
        ("edge_p2.pkl", "pkl"),
        ("amass_deflated.npz", "npz"),
    ] {
        let bytes = std::fs::read(fixture(name)).unwrap();
        for cut in [bytes.len() - 1, bytes.len() / 2, 10] {
            let path = scratch(&format!("cut_{cut}_{name}"));
            std::fs::write(&path, &bytes[..cut]).unwrap();
            let e = load(&path, &LoadOptions::default()).unwrap_err();
            assert!(e.to_string().contains(&format!("cut_{cut}_{name}")), "{e}");
            match ext {
                "pkl" => assert!(matches!(e, MotionError::Pickle { .. }), "{e}"),
                _ => assert!(matches!(e, MotionError::Zip { .. }), "{e}"),
            }
        }
    }
}

#[test]
fn wrong_shapes_and_missing_keys_in_npz() {
    use pamd::motion::io::npz::{Member, write};
    let path = scratch("short_poses.npz");
    write(
        &path,
        &[
            ("smpl_poses", Member::F32(&[2, 69], &[0.0; 138])),
            ("smpl_trans", Member::F32(&[2, 3], &[0.0; 6])),
            ("fps", Member::F64(&[], &[25.0])),
        ],
    )
    .unwrap();
    let msg = load(&path, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("short_poses.npz")
            && msg.contains("'smpl_poses'")
            && msg.contains("(N, 72)")
            && msg.contains("[2, 69]"),
        "{msg}"
    );

    let path = scratch("no_fps.npz");
    write(
        &path,
        &[
            ("smpl_poses", Member::F32(&[2, 72], &[0.0; 144])),
            ("smpl_trans", Member::F32(&[2, 3], &[0.0; 6])),
        ],
    )
    .unwrap();
    let msg = load(&path, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("no_fps.npz") && msg.contains("no 'fps'"),
        "{msg}"
    );

    let path = scratch("mismatched.npz");
    write(
        &path,
        &[
            ("poses", Member::F64(&[2, 156], &[0.0; 312])),
            ("trans", Member::F64(&[3, 3], &[0.0; 9])),
            ("mocap_framerate", Member::F64(&[], &[60.0])),
        ],
    )
    .unwrap();
    let msg = load(&path, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("'trans'") && msg.contains("N = 2"), "{msg}");

    let path = scratch("unknown.npz");
    write(&path, &[("x", Member::U8(b"1"))]).unwrap();
    let msg = load(&path, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("unknown.npz") && msg.contains("keys: x"),
        "{msg}"
    );
    let msg = load(Path::new("dance.fbx"), &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("dance.fbx") && msg.contains("FBX is not read"),
        "{msg}"
    );
}

fn dance(frames: usize) -> Motion {
    let poses = (0..frames)
        .map(|i| {
            let t = i as f32 / 10.0;
            let mut p = Pose::standing();
            p.root = Vec3::new(0.3 * t, -0.1 * t, 0.9 + 0.05 * t.sin());
            p.rotations[0] = Quat::from_rotation_z(0.4 * t) * p.rotations[0];
            for j in 1..24 {
                let a = Vec3::new(
                    (t + j as f32).sin(),
                    (2.0 * t - j as f32).cos(),
                    0.3 * (t * j as f32).sin(),
                );
                p.rotations[j] = pamd::motion::rotation::axis_angle_to_quat(a * 0.6);
            }
            p
        })
        .collect();
    Motion {
        fps: Fps::CONTRACT,
        poses,
        contacts: None,
        meta: Metadata {
            generator: Some("motion_files test".into()),
            seed: Some(7),
            ..Metadata::default()
        },
    }
}

fn assert_same_positions(a: &Motion, b: &Motion, tol: f32) {
    assert_eq!(a.len(), b.len());
    for (f, (pa, pb)) in a.poses.iter().zip(&b.poses).enumerate() {
        let (ja, jb) = (joint_positions(pa), joint_positions(pb));
        for j in 0..24 {
            assert!(
                (ja[j] - jb[j]).length() < tol,
                "frame {f} joint {j}: {} vs {}",
                ja[j],
                jb[j]
            );
        }
    }
}

#[test]
fn pamd_file_round_trip() {
    let m = dance(40);
    let path = scratch("dance.npz");
    save(&path, &m).unwrap();
    let back = load(&path, &LoadOptions::default()).unwrap();
    assert_eq!(back.fps, m.fps);
    assert_eq!(back.meta, m.meta);
    assert_eq!(back.contacts.as_ref().map(Vec::len), Some(40));
    assert_same_positions(&m, &back, 1e-5);
}

#[test]
fn bvh_round_trip() {
    let mut m = dance(25);
    m.fps = Fps::new(24.0).unwrap();
    let path = scratch("dance.bvh");
    save(&path, &m).unwrap();
    let back = load(&path, &LoadOptions::default()).unwrap();
    assert!((back.fps.get() - 24.0).abs() < 1e-6);
    assert_eq!(back.meta.source_format.as_deref(), Some("bvh"));
    assert_same_positions(&m, &back, 1e-4);
    // End joints' own rotations do not move any joint: compare them directly.
    for (a, b) in m.poses.iter().zip(&back.poses) {
        for j in [10, 11, 15, 22, 23] {
            assert!(a.rotations[j].dot(b.rotations[j]).abs() > 1.0 - 1e-6);
        }
    }
}

#[test]
fn bvh_in_metres_and_another_channel_order() {
    // A two-frame file by hand: metres, XYZ channels, capitalised SMPL names.
    let bvh = pamd::motion::io::bvh::to_string(&dance(2));
    let mut text = String::new();
    for line in bvh.lines() {
        let line = line.replace(
            "Zrotation Xrotation Yrotation",
            "Xrotation Yrotation Zrotation",
        );
        text.push_str(&line.replace("l_knee", "L_Knee"));
        text.push('\n');
    }
    // Rewrite the motion values: every joint zero, root at 1 m height (y-up) in metres.
    let header_end = text.find("Frame Time").unwrap();
    let mut out = text[..header_end].to_string();
    // Offsets to metres.
    out = out
        .lines()
        .map(|l| match l.trim_start().strip_prefix("OFFSET ") {
            Some(v) => {
                let nums: Vec<f32> = v
                    .split_whitespace()
                    .map(|x| x.parse::<f32>().unwrap() / 100.0)
                    .collect();
                format!("OFFSET {} {} {}\n", nums[0], nums[1], nums[2])
            }
            None => format!("{l}\n"),
        })
        .collect();
    out.push_str("Frame Time: 0.05\n");
    let zeros = vec!["0"; 69].join(" ");
    out.push_str(&format!("0 1 0 90 0 0 {zeros}\n0.5 1 0 0 0 0 {zeros}\n"));
    let path = scratch("metres.bvh");
    std::fs::write(&path, out).unwrap();
    let m = load(&path, &LoadOptions::default()).unwrap();
    assert_eq!(m.len(), 2);
    assert!((m.fps.get() - 20.0).abs() < 1e-4);
    // y-up (0, 1, 0) metres is z-up (0, 0, 1).
    assert!((m.poses[0].root - Vec3::new(0.0, 0.0, 1.0)).length() < 1e-6);
    assert!((m.poses[1].root - Vec3::new(0.5, 0.0, 1.0)).length() < 1e-6);
    // Frame 0 turned the pelvis 90 degrees about the file's x (first channel now X).
    let want = pamd::motion::skeleton::Y_UP_TO_Z_UP * Quat::from_rotation_x(90f32.to_radians());
    assert!(m.poses[0].rotations[0].dot(want).abs() > 1.0 - 1e-6);
    let p = joint_positions(&m.poses[1]);
    assert!(p[15].z > p[0].z + 0.4, "standing up in z");
}

#[test]
fn bvh_errors_name_line_and_joint() {
    let bvh = pamd::motion::io::bvh::to_string(&dance(2));
    let path = scratch("renamed.bvh");
    // Another rig's name for the knee is read as the knee; a name no rig uses is not.
    std::fs::write(&path, bvh.replace("JOINT l_knee", "JOINT LeftKnee")).unwrap();
    let m = load(&path, &LoadOptions::default()).unwrap();
    assert_eq!(m.len(), 2);
    std::fs::write(&path, bvh.replace("JOINT l_knee", "JOINT Gizmo")).unwrap();
    let msg = load(&path, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("renamed.bvh: line 2: the skeleton has no l knee")
            && msg.contains("--skeleton-map"),
        "{msg}"
    );

    let cut = &bvh[..bvh.len() - 40];
    std::fs::write(&path, cut).unwrap();
    let msg = load(&path, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("frame 1"), "{msg}");

    let lines: Vec<&str> = bvh.lines().collect();
    let frame0 = lines
        .iter()
        .position(|l| l.starts_with("Frame Time"))
        .unwrap()
        + 1;
    let mut bad: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    bad[frame0] = bad[frame0].replacen(' ', " 0 ", 1);
    // One value too many on the first frame line: the values run past the declared frames.
    std::fs::write(&path, bad.join("\n")).unwrap();
    let msg = load(&path, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("past the 2 frames"), "{msg}");
    let mut bad: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    let mut vals: Vec<&str> = bad[frame0].split(' ').collect();
    vals[4] = "NaN";
    bad[frame0] = vals.join(" ");
    std::fs::write(&path, bad.join("\n")).unwrap();
    let e = load(&path, &LoadOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            MotionError::NonFinite {
                first_frame: 0,
                frames: 1,
                ..
            }
        ),
        "{e}"
    );
    let m = load(
        &path,
        &LoadOptions {
            trim_non_finite: true,
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(m.len(), 1);
    assert_eq!(
        m.meta.trimmed.map(|t| (t.kept_start, t.kept_end)),
        Some((1, 2))
    );
}

#[test]
fn non_finite_frames_in_a_pamd_file() {
    use pamd::motion::frame::{FRAME_LEN, encode};
    use pamd::motion::io::npz::{Member, write};
    let m = dance(10);
    let mut frames: Vec<f32> = m.poses.iter().flat_map(|p| encode(p, [0.0; 4])).collect();
    for f in [2, 3, 8] {
        frames[f * FRAME_LEN + 20] = f32::NAN;
    }
    let path = scratch("nan.npz");
    write(
        &path,
        &[
            ("motion", Member::F32(&[10, FRAME_LEN], &frames)),
            ("fps", Member::F64(&[], &[30.0])),
        ],
    )
    .unwrap();
    let e = load(&path, &LoadOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(
            e,
            MotionError::NonFinite {
                first_frame: 2,
                frames: 3,
                ..
            }
        ),
        "{msg}"
    );
    assert!(msg.contains("nan.npz") && msg.contains("frame 2"), "{msg}");
    let t = load(
        &path,
        &LoadOptions {
            trim_non_finite: true,
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(t.len(), 4);
    let trimmed = t.meta.trimmed.clone().unwrap();
    assert_eq!(
        (
            trimmed.kept_start,
            trimmed.kept_end,
            trimmed.non_finite_frames,
            trimmed.source_frames
        ),
        (4, 8, 3, 10)
    );
    assert_same_positions(
        &Motion {
            poses: m.poses[4..8].to_vec(),
            ..m.clone()
        },
        &t,
        1e-5,
    );
}
