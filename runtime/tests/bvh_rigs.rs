//! BVH and glTF files of other rigs: real captures of five BVH naming families and a glTF
//! character read, played on the three shipped robots and rendered; SMPL dances re-rigged
//! onto synthetic skeletons of six families, written as BVH and glTF and read back against
//! the known answer; bad skeletons refused by joint and line.

#![allow(clippy::unwrap_used)] // a test: a failed step should fail loudly

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use pamd::motion::io::{LoadOptions, MotionError, bvh, gltf, load};
use pamd::motion::resample::to_fps;
use pamd::motion::rig::SkeletonMap;
use pamd::motion::rig::rerig::{
    RestStyle, as_written, carried, compare, known_answer_rigs, to_bvh, to_gltf,
};
use pamd::motion::{Fps, Motion};

const PAMD: &str = env!("CARGO_BIN_EXE_pamd");

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures/motion/bvh")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pamd-bvh-rigs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn pamd(args: &[&str]) -> (bool, String) {
    let out = Command::new(PAMD).args(args).output().unwrap();
    (
        out.status.success(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
    )
}

/// Each real file, the family `motion info` must name and a mapping line it must show.
const REAL: [(&str, &str, &str); 5] = [
    ("cmu_12_03_walk.bvh", "CMU names", "l_knee      <- LeftLeg"),
    (
        "makehuman_mhx_zombie_walk.bvh",
        "MakeHuman MHX names",
        "pelvis      <- Root",
    ),
    (
        "makehuman_benchmark_pose.bvh",
        "MakeHuman names",
        "l_elbow     <- lowerarm01.L",
    ),
    (
        "poser_cmu_02_02_walk.bvh",
        "Poser/DAZ names",
        "l_shoulder  <- lShldr",
    ),
    (
        "bvh_anim_mocapbank.bvh",
        "(3ds Max, MocapBank) names",
        "l_knee      <- LeftKnee",
    ),
];

#[test]
fn real_files_of_five_families_are_recognised() {
    for (file, family, line) in REAL {
        let path = fixture(file);
        let (ok, out) = pamd(&["motion", "info", path.to_str().unwrap()]);
        assert!(ok, "{file}: {out}");
        assert!(out.contains(family), "{file}: {out}");
        assert!(out.contains(line), "{file}: {out}");
        assert!(
            out.contains("rest pose:   T-pose") || out.contains("arms lowered"),
            "{file}: {out}"
        );
        // The retargeted dance is upright, z-up: the head well above the pelvis in the median
        // frame (the MakeHuman pose sits on a bench, the Motion Analysis take ends in a bow).
        let m = load(&path, &LoadOptions::default()).unwrap();
        let mut rise: Vec<f32> = m
            .poses
            .iter()
            .map(|p| {
                let j = pamd::motion::fk::joint_positions(p);
                j[15].z - j[0].z
            })
            .collect();
        rise.sort_by(f32::total_cmp);
        assert!(
            rise[rise.len() / 2] > 0.45,
            "{file}: head over pelvis {rise:?}"
        );
    }
}

fn gltf_fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures/motion/gltf")
        .join(name)
}

/// Cesium Man (Khronos' glTF sample, CC-BY 4.0): an embedded-buffer glTF whose joint names
/// no family uses, read through its skeleton map; without the map, the error says so.
#[test]
fn a_real_gltf_character_reads_through_its_map_plays_and_renders() {
    let file = gltf_fixture("cesium_man.gltf");
    let map = gltf_fixture("cesium_man.map.toml");
    let (f, m) = (file.to_str().unwrap(), map.to_str().unwrap());
    let (ok, out) = pamd(&["motion", "info", f]);
    assert!(
        !ok && out.contains("has no hips") && out.contains("--skeleton-map"),
        "{out}"
    );
    let (ok, out) = pamd(&["motion", "info", f, "--skeleton-map", m]);
    assert!(ok, "{out}");
    assert!(
        out.contains("format:      gltf") && out.contains("l_knee      <- leg_joint_L_2"),
        "{out}"
    );
    assert!(
        out.contains("units:       metres") && out.contains("up axis:     y"),
        "{out}"
    );
    for robot in ["op3", "sts3215_humanoid", "poppy_humanoid"] {
        let (ok, out) = pamd(&[
            "play",
            f,
            "--skeleton-map",
            m,
            "--robot",
            robot,
            "--sim",
            "--fast",
        ]);
        assert!(ok, "Cesium Man on {robot}: {out}");
    }
    let html = scratch("cesium_man.html");
    let (ok, out) = pamd(&[
        "render",
        f,
        "--skeleton-map",
        m,
        "-o",
        html.to_str().unwrap(),
        "--force",
    ]);
    assert!(ok, "{out}");
    let (ok, out) = pamd(&["motion", "info", f, "--skeleton-map", m, "--animation", "3"]);
    assert!(
        !ok && out.contains("no animation 3 (the file has 1)"),
        "{out}"
    );
}

#[test]
fn real_files_play_on_every_shipped_robot_and_render() {
    for (file, _, _) in REAL {
        if file.contains("pose") {
            continue; // one frame: nothing to play
        }
        let path = fixture(file);
        for robot in ["op3", "sts3215_humanoid", "poppy_humanoid"] {
            let (ok, out) = pamd(&[
                "play",
                path.to_str().unwrap(),
                "--robot",
                robot,
                "--sim",
                "--fast",
            ]);
            assert!(ok, "{file} on {robot}: {out}");
            assert!(
                out.contains("bus failures  0 writes"),
                "{file} on {robot}: {out}"
            );
        }
        let html = scratch(&format!("{file}.html"));
        let (ok, out) = pamd(&[
            "render",
            path.to_str().unwrap(),
            "-o",
            html.to_str().unwrap(),
            "--force",
        ]);
        assert!(ok, "render {file}: {out}");
        assert!(std::fs::metadata(&html).unwrap().len() > 10_000);
    }
}

/// The first `seconds` of a few dance-with-melody files at 30 fps.
fn shared_dances(test: &str, seconds: f64) -> Vec<(String, Motion)> {
    let Some(dir) = common::dance_with_melody(test) else {
        return Vec::new();
    };
    ["DANCE_C_2", "DANCE_R_3", "DANCE_W_12", "DANCE_T_2"]
        .iter()
        .map(|n| {
            let m = load(
                &dir.join(format!("{n}.npz")),
                &LoadOptions {
                    trim_non_finite: true,
                    ..LoadOptions::default()
                },
            )
            .unwrap();
            let mut m = to_fps(&m, Fps::CONTRACT);
            m.poses.truncate((seconds * 30.0) as usize);
            (n.to_string(), m)
        })
        .collect()
}

/// Known answer: real SMPL dances re-rigged onto each synthetic family and read back. Rigs
/// whose rest pose stands come back within 2° (mean) and 1 cm; rigs with bones along their
/// own axes come back within 1 cm (their bone rolls are fitted to the motion; the figures
/// are in docs/results.md).
#[test]
fn smpl_dances_re_rigged_read_back_to_the_known_answer() {
    let dances = shared_dances("bvh_rigs known answer", 20.0);
    for (name, m) in &dances {
        for (rig, spec) in known_answer_rigs() {
            let text = to_bvh(m, &spec);
            let read = bvh::parse(&text, Path::new("rig.bvh"), &LoadOptions::default())
                .unwrap_or_else(|e| panic!("{name} on {rig}: {e}"));
            let doc = to_gltf(m, &spec);
            let read_gltf = gltf::parse(
                doc.as_bytes(),
                Path::new("rig.gltf"),
                &LoadOptions::default(),
            )
            .unwrap_or_else(|e| panic!("{name} on {rig} as glTF: {e}"));
            for (what, read) in [("BVH", read), ("glTF", read_gltf)] {
                let e = compare(&as_written(m, &spec), &read, &carried(spec.family));
                eprintln!("{name} on {rig} as {what}: {e:?}");
                assert!(e.position_mean_m < 0.01, "{name} on {rig} as {what}: {e:?}");
                if spec.rest != RestStyle::BonesAlongX || spec.tpose_first_frame {
                    assert!(
                        e.rotation_mean_deg < 2.0,
                        "{name} on {rig} as {what}: {e:?}"
                    );
                }
            }
        }
    }
}

fn parse_err(text: &str, map: Option<&str>) -> MotionError {
    let options = LoadOptions {
        skeleton_map: map.map(|m| SkeletonMap::parse(m, Path::new("map.toml")).unwrap()),
        ..LoadOptions::default()
    };
    bvh::parse(text, Path::new("bad.bvh"), &options).unwrap_err()
}

fn renamed(from: &str, to: &str) -> String {
    let m = to_fps(&swaying(), Fps::CONTRACT);
    let spec = known_answer_rigs()[0].1;
    to_bvh(&m, &spec).replace(from, to)
}

fn swaying() -> Motion {
    let mut poses = vec![pamd::motion::Pose::standing(); 20];
    for (i, p) in poses.iter_mut().enumerate() {
        p.rotations[4] = glam::Quat::from_rotation_x(0.3 + 0.02 * i as f32);
        p.root.z = 0.9;
    }
    Motion {
        fps: Fps::CONTRACT,
        poses,
        contacts: None,
        meta: Default::default(),
    }
}

#[test]
fn bad_skeletons_are_refused_naming_the_joint_and_line() {
    // No hips, and nothing to find them from.
    let text = renamed("mixamorig:Hips", "Torso").replace("UpLeg", "Thing");
    let e = parse_err(&text, None).to_string();
    assert!(
        e.contains("bad.bvh: line 2: the skeleton has no hips"),
        "{e}"
    );
    // No legs.
    let text = renamed("LeftLeg", "LeftStick");
    let e = parse_err(&text, None).to_string();
    assert!(e.contains("no l knee"), "{e}");
    assert!(e.contains("--skeleton-map"), "{e}");
    // A map that names a joint the file lacks: the map's line.
    let text = renamed("", "");
    let e = parse_err(&text, Some("# knees\nl_knee = \"Knee_L\"\n")).to_string();
    assert!(
        e.contains("map.toml: line 2: 'Knee_L' (for l_knee) is not a joint"),
        "{e}"
    );
    // A map that puts the knee above the hip.
    let e = parse_err(&text, Some("l_knee = \"mixamorig:Spine\"\n")).to_string();
    assert!(
        e.contains("taken as the l knee, is not below 'mixamorig:LeftUpLeg'"),
        "{e}"
    );
    // An unrecognised rig read through a map.
    let mut text = renamed("", "");
    let names = pamd::motion::rig::rerig::Family::Mixamo.names();
    let mut map = String::new();
    for (j, n) in names.iter().enumerate() {
        let n = n.as_deref().unwrap();
        text = text.replace(&format!(" {n}\n"), &format!(" J{j}\n"));
        map += &format!("{} = \"J{j}\"\n", pamd::motion::skeleton::NAMES[j]);
    }
    assert!(!text.contains("mixamorig"), "{text}");
    let options = LoadOptions {
        skeleton_map: Some(SkeletonMap::parse(&map, Path::new("map.toml")).unwrap()),
        ..LoadOptions::default()
    };
    let read = bvh::parse(&text, Path::new("j.bvh"), &options).unwrap();
    let e = compare(
        &swaying(),
        &read,
        &carried(pamd::motion::rig::rerig::Family::Mixamo),
    );
    assert!(
        e.rotation_mean_deg < 0.1 && e.position_mean_m < 1e-3,
        "{e:?}"
    );
}

#[test]
fn convert_writes_smpl_npz_and_bvh_that_read_back() {
    let src = fixture("poser_cmu_02_02_walk.bvh");
    let original = to_fps(&load(&src, &LoadOptions::default()).unwrap(), Fps::CONTRACT);
    for (out, format) in [("w.smpl.npz", "smpl"), ("w.bvh", "bvh"), ("w.npz", "pamd")] {
        let path = scratch(out);
        let (ok, msg) = pamd(&[
            "motion",
            "convert",
            src.to_str().unwrap(),
            path.to_str().unwrap(),
            "--format",
            format,
            "--force",
        ]);
        assert!(ok, "{msg}");
        let back = load(&path, &LoadOptions::default()).unwrap();
        assert_eq!(back.len(), original.len(), "{out}");
        let e = compare(&original, &back, &pamd::motion::skeleton::Joint::ALL);
        assert!(
            e.rotation_mean_deg < 0.05 && e.position_mean_m < 1e-3,
            "{out}: {e:?}"
        );
    }
}

#[test]
fn bad_gltf_documents_are_refused_naming_the_node() {
    let base = |nodes: &str| {
        format!(
            r#"{{"asset": {{"version": "2.0"}}, "nodes": {nodes}, "skins": [{{"joints": [0, 1]}}]}}"#
        )
    };
    let cases = [
        (
            base(r#"[{"name": "A", "children": [1]}, {"name": "B", "children": [0]}]"#),
            "form a cycle",
        ),
        (
            base(
                r#"[{"name": "A", "children": [2]}, {"name": "B", "children": [2]}, {"name": "C"}]"#,
            ),
            "node 2 'C' is a child of both node 0 'A' and node 1 'B'",
        ),
        (
            base(r#"[{"name": "A", "children": [1]}, {"name": "B"}]"#),
            "no animation",
        ),
        (r#"{"asset": {"version": "2.0"}}"#.to_string(), "no skin"),
        ("{not json".to_string(), "bad.gltf: "),
    ];
    for (doc, want) in cases {
        let e = gltf::parse(
            doc.as_bytes(),
            Path::new("bad.gltf"),
            &LoadOptions::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(want), "{want}: {e}");
    }
    // A GLB cut short, and bytes that are nothing.
    let glb = scratch("short.glb");
    std::fs::write(&glb, b"glTF\x02\x00\x00\x00\xff\xff\x00\x00").unwrap();
    let (ok, out) = pamd(&["motion", "info", glb.to_str().unwrap()]);
    assert!(!ok && out.contains("short.glb"), "{out}");
    let fbx = scratch("dance.fbx");
    std::fs::write(&fbx, b"Kaydara FBX Binary").unwrap();
    let (ok, out) = pamd(&["motion", "info", fbx.to_str().unwrap()]);
    assert!(
        !ok && out.contains("export the animation from Blender as glTF"),
        "{out}"
    );
}
