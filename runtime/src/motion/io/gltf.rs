//! glTF 2.0 (`.gltf`, `.glb`) skinned animations, the usual export of Mixamo characters
//! through Blender and of web animation tools, read as a source skeleton and retargeted
//! like a BVH ([`crate::motion::rig`]).
//!
//! The skeleton is the first skin's joints and the nodes above them (an `Armature` or a
//! `Z_UP` node's fixed transform is part of the kinematics); its rest pose is each node's
//! own translation and rotation. The first animation (or `--animation N`) is sampled at its
//! key rate (30 fps where keys are uneven): linear keys interpolate (rotations by slerp),
//! step keys hold, cubic-spline keys follow their tangents. Uniform node scales (a
//! centimetre armature) scale what is below them; animated scale is not read. Buffers come
//! from the GLB's binary chunk, `data:` URIs or `.bin` files beside the document.

use std::path::{Path, PathBuf};

use base64::Engine as _;
use glam::{Quat, Vec3};
use gltf::animation::util::ReadOutputs;
use gltf::animation::{Interpolation, Property};

use super::LoadOptions;
use super::error::MotionError;
use crate::motion::pose::{Fps, Motion};
use crate::motion::rig::{Rig, RigJoint, RigPose, SourceMotion};

/// The longest animation read: its keys' times are not trusted to size the frames.
const MAX_SECONDS: f32 = 4.0 * 3600.0;

fn err(path: &Path, reason: impl Into<String>) -> MotionError {
    MotionError::Gltf {
        path: path.into(),
        reason: reason.into(),
    }
}

/// The document's buffers, resolved.
fn buffers(
    doc: &gltf::Document,
    blob: Option<&[u8]>,
    path: &Path,
) -> Result<Vec<Vec<u8>>, MotionError> {
    doc.buffers()
        .map(|b| {
            let data = match b.source() {
                gltf::buffer::Source::Bin => blob
                    .ok_or_else(|| {
                        err(
                            path,
                            format!(
                                "buffer {} is the GLB binary chunk, which is missing",
                                b.index()
                            ),
                        )
                    })?
                    .to_vec(),
                gltf::buffer::Source::Uri(uri) => {
                    if let Some(rest) = uri.strip_prefix("data:") {
                        let (_, data) = rest.split_once(";base64,").ok_or_else(|| {
                            err(
                                path,
                                format!("buffer {}: a data URI that is not base64", b.index()),
                            )
                        })?;
                        base64::engine::general_purpose::STANDARD
                            .decode(data)
                            .map_err(|e| err(path, format!("buffer {}: {e}", b.index())))?
                    } else {
                        let file: PathBuf = path.parent().unwrap_or(Path::new(".")).join(uri);
                        std::fs::read(&file).map_err(|e| {
                            err(
                                path,
                                format!("buffer {} '{}': {e}", b.index(), file.display()),
                            )
                        })?
                    }
                }
            };
            if data.len() < b.length() {
                return Err(err(
                    path,
                    format!(
                        "buffer {} holds {} bytes, {} declared",
                        b.index(),
                        data.len(),
                        b.length()
                    ),
                ));
            }
            Ok(data)
        })
        .collect()
}

/// Every index the reader follows points at something: the `gltf` crate's validation leaves
/// some unchecked and its accessors unwrap them.
fn check_indices(root: &gltf::json::Root, path: &Path) -> Result<(), MotionError> {
    let n = root.nodes.len();
    let bad = |what: String| Err(err(path, what));
    for (i, node) in root.nodes.iter().enumerate() {
        if let Some(c) = node.children.iter().flatten().find(|c| c.value() >= n) {
            return bad(format!(
                "node {i} has child {}, which does not exist",
                c.value()
            ));
        }
    }
    for (i, skin) in root.skins.iter().enumerate() {
        if let Some(j) = skin.joints.iter().find(|j| j.value() >= n) {
            return bad(format!(
                "skin {i} names joint node {}, which does not exist",
                j.value()
            ));
        }
    }
    for (i, anim) in root.animations.iter().enumerate() {
        for (k, ch) in anim.channels.iter().enumerate() {
            if ch.target.node.value() >= n || ch.sampler.value() >= anim.samplers.len() {
                return bad(format!(
                    "animation {i} channel {k} names a node or sampler that does not exist"
                ));
            }
        }
        for (k, s) in anim.samplers.iter().enumerate() {
            if s.input.value() >= root.accessors.len() || s.output.value() >= root.accessors.len() {
                return bad(format!(
                    "animation {i} sampler {k} names an accessor that does not exist"
                ));
            }
        }
    }
    for (i, a) in root.accessors.iter().enumerate() {
        if a.buffer_view
            .is_some_and(|v| v.value() >= root.buffer_views.len())
        {
            return bad(format!(
                "accessor {i} names a buffer view that does not exist"
            ));
        }
    }
    for (i, v) in root.buffer_views.iter().enumerate() {
        if v.buffer.value() >= root.buffers.len() {
            return bad(format!(
                "buffer view {i} names a buffer that does not exist"
            ));
        }
    }
    Ok(())
}

/// Refuse what the `gltf` crate accepts but would panic on when read: an unknown channel
/// path or interpolation, an accessor of an unknown component type or shape, and sparse
/// accessors (not read here).
fn check_animation(
    root: &gltf::json::Root,
    animation: usize,
    path: &Path,
) -> Result<(), MotionError> {
    use gltf::json::accessor::{ComponentType as C, GenericComponentType, Type as T};
    use gltf::json::animation::Property as P;
    use gltf::json::validation::Checked::Valid;
    let Some(anim) = root.animations.get(animation) else {
        return Err(err(path, format!("no animation {animation}")));
    };
    // The accessor exists, is dense, has one of the shapes `allowed` (type, component type,
    // bytes an element), and its view's stride holds an element.
    let accessor = |i: usize, allowed: &[(T, C, usize)]| -> Result<(), MotionError> {
        let bad = |why: &str| err(path, format!("animation {animation}: accessor {i} {why}"));
        let a = root.accessors.get(i).ok_or_else(|| bad("does not exist"))?;
        if a.sparse.is_some() {
            return Err(bad("is sparse, which pamd does not read"));
        }
        let (Valid(kind), Valid(GenericComponentType(component))) = (a.type_, a.component_type)
        else {
            return Err(bad("has an unknown type or component type"));
        };
        let Some(&(_, _, size)) = allowed
            .iter()
            .find(|(t, c, _)| *t == kind && *c == component)
        else {
            return Err(bad(&format!(
                "holds {kind:?} of {component:?}, not what its channel needs"
            )));
        };
        let stride = a
            .buffer_view
            .and_then(|v| root.buffer_views.get(v.value()))
            .and_then(|v| v.byte_stride)
            .map_or(size, |s| s.0);
        if stride < size {
            return Err(bad(&format!(
                "has a stride of {stride} bytes for {size}-byte elements"
            )));
        }
        Ok(())
    };
    for (k, ch) in anim.channels.iter().enumerate() {
        let Valid(property) = ch.target.path else {
            return Err(err(
                path,
                format!("animation {animation} channel {k}: an unknown target path"),
            ));
        };
        let sampler = anim.samplers.get(ch.sampler.value()).ok_or_else(|| {
            err(
                path,
                format!(
                    "animation {animation} channel {k}: no sampler {}",
                    ch.sampler.value()
                ),
            )
        })?;
        if !matches!(sampler.interpolation, Valid(_)) {
            return Err(err(
                path,
                format!(
                    "animation {animation} sampler {}: an unknown interpolation",
                    ch.sampler.value()
                ),
            ));
        }
        let output: &[(T, C, usize)] = match property {
            P::Translation => &[(T::Vec3, C::F32, 12)],
            P::Rotation => &[
                (T::Vec4, C::F32, 16),
                (T::Vec4, C::I16, 8),
                (T::Vec4, C::U16, 8),
                (T::Vec4, C::I8, 4),
                (T::Vec4, C::U8, 4),
            ],
            // Scale and morph weights are not read.
            _ => continue,
        };
        accessor(sampler.input.value(), &[(T::Scalar, C::F32, 4)])?;
        accessor(sampler.output.value(), output)?;
    }
    Ok(())
}

/// One animated property of one node.
struct Track {
    times: Vec<f32>,
    values: Vec<[f32; 4]>,
    interpolation: Interpolation,
    rotation: bool,
}

impl Track {
    /// The value at time `t`.
    fn at(&self, t: f32) -> [f32; 4] {
        let n = self.times.len();
        let cubic = self.interpolation == Interpolation::CubicSpline;
        let value = |k: usize| {
            if cubic {
                self.values[3 * k + 1]
            } else {
                self.values[k]
            }
        };
        if n == 1 || t <= self.times[0] {
            return value(0);
        }
        if t >= self.times[n - 1] {
            return value(n - 1);
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let u = if dt > 0.0 { (t - t0) / dt } else { 0.0 };
        match self.interpolation {
            Interpolation::Step => value(k),
            Interpolation::Linear if self.rotation => {
                let (a, b) = (Quat::from_array(value(k)), Quat::from_array(value(k + 1)));
                a.slerp(b, u).to_array()
            }
            Interpolation::Linear => {
                let (a, b) = (value(k), value(k + 1));
                std::array::from_fn(|i| a[i] + u * (b[i] - a[i]))
            }
            Interpolation::CubicSpline => {
                let (p0, m0) = (self.values[3 * k + 1], self.values[3 * k + 2]);
                let (p1, m1) = (self.values[3 * (k + 1) + 1], self.values[3 * (k + 1)]);
                let (u2, u3) = (u * u, u * u * u);
                let h = [
                    2.0 * u3 - 3.0 * u2 + 1.0,
                    u3 - 2.0 * u2 + u,
                    -2.0 * u3 + 3.0 * u2,
                    u3 - u2,
                ];
                let v: [f32; 4] = std::array::from_fn(|i| {
                    h[0] * p0[i] + h[1] * dt * m0[i] + h[2] * p1[i] + h[3] * dt * m1[i]
                });
                if self.rotation {
                    Quat::from_array(v).normalize().to_array()
                } else {
                    v
                }
            }
        }
    }
}

/// Read a glTF or GLB file's skeleton and animation.
pub fn read_source(path: &Path, options: &LoadOptions) -> Result<SourceMotion, MotionError> {
    let bytes = std::fs::read(path).map_err(|source| MotionError::Io {
        path: path.into(),
        source,
    })?;
    parse_source(&bytes, path, options)
}

/// A glTF or GLB document's skeleton and animation; `path` names it in errors and places
/// its external buffers.
pub fn parse_source(
    bytes: &[u8],
    path: &Path,
    options: &LoadOptions,
) -> Result<SourceMotion, MotionError> {
    let gltf::Gltf {
        document: doc,
        blob,
    } = gltf::Gltf::from_slice(bytes).map_err(|e| err(path, e.to_string()))?;
    check_indices(doc.as_json(), path)?;
    let data = buffers(&doc, blob.as_deref(), path)?;
    let skin = doc.skins().next().ok_or_else(|| {
        err(
            path,
            "no skin: pamd reads the skeleton of a skinned character",
        )
    })?;
    let nodes: Vec<gltf::Node<'_>> = doc.nodes().collect();
    let name = |i: usize| {
        nodes[i]
            .name()
            .map_or_else(|| format!("node{i}"), str::to_string)
    };
    let mut parent = vec![None; nodes.len()];
    for n in &nodes {
        for c in n.children() {
            if let Some(p) = parent[c.index()].replace(n.index()) {
                return Err(err(
                    path,
                    format!(
                        "node {} '{}' is a child of both node {p} '{}' and node {} '{}'",
                        c.index(),
                        name(c.index()),
                        name(p),
                        n.index(),
                        name(n.index())
                    ),
                ));
            }
        }
    }
    for start in 0..nodes.len() {
        let (mut at, mut steps) = (Some(start), 0);
        while let Some(i) = at {
            steps += 1;
            if steps > nodes.len() {
                return Err(err(
                    path,
                    format!(
                        "node {start} '{}' is its own ancestor: the nodes form a cycle",
                        name(start)
                    ),
                ));
            }
            at = parent[i];
        }
    }
    // The skeleton: the skin's joints and every node above them, parents first.
    let mut wanted = vec![false; nodes.len()];
    for j in skin.joints() {
        let mut at = Some(j.index());
        while let Some(i) = at {
            if std::mem::replace(&mut wanted[i], true) {
                break;
            }
            at = parent[i];
        }
    }
    let mut order = Vec::new();
    let mut stack: Vec<usize> = (0..nodes.len())
        .filter(|&i| wanted[i] && parent[i].is_none())
        .rev()
        .collect();
    while let Some(i) = stack.pop() {
        order.push(i);
        stack.extend(
            nodes[i]
                .children()
                .map(|c| c.index())
                .filter(|&c| wanted[c])
                .collect::<Vec<_>>()
                .into_iter()
                .rev(),
        );
    }
    let mut index = vec![usize::MAX; nodes.len()];
    for (k, &i) in order.iter().enumerate() {
        index[i] = k;
    }
    // Uniform scale accumulated above each node scales its translation.
    let mut scale_above = vec![1.0f32; nodes.len()];
    let mut joints = Vec::with_capacity(order.len());
    for &i in &order {
        let (t, r, s) = nodes[i].transform().decomposed();
        let above = parent[i].map_or(1.0, |p| scale_above[p]);
        scale_above[i] = above * (s[0] + s[1] + s[2]) / 3.0;
        joints.push(RigJoint {
            name: nodes[i]
                .name()
                .map_or_else(|| format!("node{i}"), str::to_string),
            line: i,
            parent: parent[i].map(|p| index[p]),
            offset: Vec3::from_array(t) * above,
            rest_rotation: Quat::from_array(r).normalize(),
        });
    }
    let rig = Rig { joints };

    let animation = match options.animation {
        Some(k) => doc.animations().nth(k).ok_or_else(|| {
            err(
                path,
                format!(
                    "no animation {k} (the file has {})",
                    doc.animations().count()
                ),
            )
        })?,
        None => doc
            .animations()
            .next()
            .ok_or_else(|| err(path, "no animation"))?,
    };
    let mut tracks: Vec<[Option<Track>; 2]> = (0..order.len()).map(|_| [None, None]).collect();
    check_animation(doc.as_json(), animation.index(), path)?;
    for ch in animation.channels() {
        let node = ch.target().node().index();
        if !wanted[node] {
            continue;
        }
        let slot = match ch.target().property() {
            Property::Translation => 0,
            Property::Rotation => 1,
            _ => continue,
        };
        let reader = ch.reader(|b| data.get(b.index()).map(Vec::as_slice));
        let times: Vec<f32> = reader
            .read_inputs()
            .ok_or_else(|| err(path, "an animation channel without times"))?
            .collect();
        let values: Vec<[f32; 4]> = match reader.read_outputs() {
            Some(ReadOutputs::Translations(t)) => t.map(|v| [v[0], v[1], v[2], 0.0]).collect(),
            Some(ReadOutputs::Rotations(r)) => r.into_f32().collect(),
            _ => return Err(err(path, "an animation channel without values")),
        };
        let interpolation = ch.sampler().interpolation();
        let per_key = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        if times.is_empty()
            || values.len() != times.len() * per_key
            || times.iter().any(|t| !t.is_finite())
            || times.windows(2).any(|w| w[1] < w[0])
        {
            return Err(err(
                path,
                format!(
                    "node {node}: {} keys and {} values (keys must rise, one value a key, three for cubic splines)",
                    times.len(),
                    values.len()
                ),
            ));
        }
        if values.iter().flatten().any(|v| !v.is_finite()) {
            return Err(err(
                path,
                format!("node {node}: a non-finite animation value"),
            ));
        }
        tracks[index[node]][slot] = Some(Track {
            times,
            values,
            interpolation,
            rotation: slot == 1,
        });
    }
    let all_times = || {
        tracks
            .iter()
            .flatten()
            .flatten()
            .flat_map(|t| t.times.iter().copied())
    };
    let start = all_times().fold(f32::INFINITY, f32::min);
    let end = all_times().fold(f32::NEG_INFINITY, f32::max);
    if !start.is_finite() || !end.is_finite() {
        return Err(err(path, "the animation moves no joint of the skeleton"));
    }
    // The key rate where keys are even, else the project's 30 fps.
    let mut steps: Vec<f32> = tracks
        .iter()
        .flatten()
        .flatten()
        .flat_map(|t| t.times.windows(2).map(|w| w[1] - w[0]))
        .filter(|d| *d > 1e-6)
        .collect();
    steps.sort_by(f32::total_cmp);
    let rate = steps
        .get(steps.len() / 2)
        .map_or(30.0, |d| (1.0 / d).round());
    let fps = Fps::new(f64::from(rate).clamp(1.0, 240.0)).unwrap_or(Fps::CONTRACT);
    if end - start > MAX_SECONDS {
        return Err(err(
            path,
            format!(
                "the animation lasts {:.0} s, more than the {MAX_SECONDS:.0} s pamd reads from one file",
                end - start
            ),
        ));
    }
    let frames = ((end - start) * fps.get() as f32).floor() as usize + 1;
    let rest = rig.rest();
    let poses = (0..frames)
        .map(|f| {
            let t = start + f as f32 / fps.get() as f32;
            let mut pose = RigPose {
                locals: rest.locals.clone(),
                translations: rest.translations.clone(),
            };
            for (k, [tr, rot]) in tracks.iter().enumerate() {
                let above = rig.joints[k].parent.map_or(1.0, |p| scale_above[order[p]]);
                if let Some(tr) = tr {
                    let v = tr.at(t);
                    pose.translations[k] = Vec3::new(v[0], v[1], v[2]) * above;
                }
                if let Some(rot) = rot {
                    pose.locals[k] = Quat::from_array(rot.at(t)).normalize();
                }
            }
            pose
        })
        .collect();
    Ok(SourceMotion {
        rig,
        fps,
        frames: poses,
        trimmed: None,
    })
}

/// Read a glTF or GLB file as an SMPL motion.
pub fn read(path: &Path, options: &LoadOptions) -> Result<Motion, MotionError> {
    let source = read_source(path, options)?;
    super::retarget_source(&source, path, "gltf", options)
}

/// Parse a glTF or GLB document as an SMPL motion.
pub fn parse(bytes: &[u8], path: &Path, options: &LoadOptions) -> Result<Motion, MotionError> {
    let source = parse_source(bytes, path, options)?;
    super::retarget_source(&source, path, "gltf", options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Pose;
    use crate::motion::rig::rerig::{known_answer_rigs, to_gltf};
    use proptest::prelude::*;

    fn small() -> String {
        let m = Motion {
            fps: Fps::CONTRACT,
            poses: vec![Pose::standing(); 3],
            contacts: None,
            meta: crate::motion::Metadata::default(),
        };
        to_gltf(&m, &known_answer_rigs()[0].1)
    }

    #[test]
    fn a_written_document_reads_back() {
        let m = parse(
            small().as_bytes(),
            Path::new("s.gltf"),
            &LoadOptions::default(),
        )
        .unwrap();
        assert_eq!(m.len(), 3);
    }

    #[test]
    fn key_times_cannot_ask_for_years_of_frames() {
        let mut doc: serde_json::Value = serde_json::from_str(&small()).unwrap();
        let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
        let (head, data) = uri.split_once(";base64,").unwrap();
        let mut bytes = base64::engine::general_purpose::STANDARD
            .decode(data)
            .unwrap();
        // The three key times lead the buffer.
        for (k, t) in [0.0f32, 1e6, 2e6].iter().enumerate() {
            bytes[4 * k..4 * k + 4].copy_from_slice(&t.to_le_bytes());
        }
        let uri = format!(
            "{head};base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&bytes)
        );
        doc["buffers"][0]["uri"] = serde_json::json!(uri);
        doc["accessors"][0]["max"] = serde_json::json!([2e6]);
        let e = parse(
            doc.to_string().as_bytes(),
            Path::new("long.gltf"),
            &LoadOptions::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("more than the 14400 s pamd reads"), "{e}");
    }

    #[test]
    fn unknown_enum_values_are_errors_not_panics() {
        for (from, to) in [
            ("\"rotation\"", "\"rotatiom\""),
            ("\"LINEAR\"", "\"LINEAT\""),
            ("\"VEC4\"", "\"VEC5\""),
            ("5126", "5127"),
        ] {
            let doc = small().replacen(from, to, 1);
            assert_ne!(doc, small(), "{from}");
            let r = parse(doc.as_bytes(), Path::new("e.gltf"), &LoadOptions::default());
            assert!(r.is_err(), "{to}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]
        #[test]
        fn mutated_documents_never_panic(flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8)) {
            let mut bytes = small().into_bytes();
            for (i, b) in flips {
                let at = i.index(bytes.len());
                bytes[at] = b;
            }
            let _ = parse(&bytes, Path::new("m.gltf"), &LoadOptions::default());
        }
    }
}
