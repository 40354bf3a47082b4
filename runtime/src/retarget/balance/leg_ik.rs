//! A leg placed by its ankle: hip, knee and ankle angles that put the ankle where it is
//! asked with the sole flat on the floor and the foot turned as asked.

use super::super::angles::Leg;
use super::super::chains::{Side, level_foot, solve_leg};
use glam::{Mat3, Vec3};

/// Leg angles that put the ankle at `ankle` (from the hip joint, pelvis frame, metres), the
/// foot turned `foot_yaw` (radians, + left, pelvis frame) and its sole parallel to the
/// pelvis's floor plane. Hip yaw turns the foot; hip roll and pitch point the leg; the knee
/// bends forward of the hip-ankle line to meet the distance; the ankle levels the sole.
/// Past `max_reach` the leg reaches as far as that along the same line.
pub fn flat_foot_leg(
    ankle: Vec3,
    foot_yaw: f32,
    side: Side,
    thigh: f32,
    shank: f32,
    max_reach: f32,
) -> Leg {
    let shortest = (thigh - shank).abs() + 1e-4;
    let reach = ankle.length().clamp(shortest, max_reach.min(thigh + shank));
    let down = ankle.normalize_or(Vec3::NEG_Z);
    let toes = Mat3::from_rotation_z(foot_yaw) * Vec3::X;
    let forward = (toes - toes.dot(down) * down).normalize_or(Vec3::X);
    let cos_knee = (reach * reach - thigh * thigh - shank * shank) / (2.0 * thigh * shank);
    let cos_hip = (thigh * thigh + reach * reach - shank * shank) / (2.0 * thigh * reach);
    let hip = cos_hip.clamp(-1.0, 1.0).acos();
    let thigh_dir = hip.cos() * down + hip.sin() * forward;
    let shank_dir = (down * reach - thigh_dir * thigh).normalize_or(down);
    let mut leg = solve_leg(thigh_dir, shank_dir, side.sign() * foot_yaw, side);
    leg.knee = cos_knee.clamp(-1.0, 1.0).acos();
    level_foot(&mut leg);
    leg
}

#[cfg(test)]
mod tests {
    use super::super::super::chains::{foot_frame, leg_directions};
    use super::*;
    use proptest::prelude::*;

    const THIGH: f32 = 0.11;
    const SHANK: f32 = 0.11;

    fn ankle_of(leg: &Leg, side: Side) -> Vec3 {
        let (t, s, _) = leg_directions(leg, side);
        t * THIGH + s * SHANK
    }

    proptest! {
        #[test]
        fn the_ankle_lands_where_asked_with_the_sole_flat(
            x in -0.06f32..0.06, y in -0.06f32..0.06, z in -0.21f32..-0.13,
            yaw in -0.4f32..0.4, left in any::<bool>(),
        ) {
            let side = if left { Side::Left } else { Side::Right };
            let target = Vec3::new(x, y, z);
            let leg = flat_foot_leg(target, yaw, side, THIGH, SHANK, THIGH + SHANK);
            prop_assume!(target.length() < THIGH + SHANK - 1e-3);
            let got = ankle_of(&leg, side);
            prop_assert!((got - target).length() < 1e-4, "{got} vs {target}: {leg:?}");
            let foot = foot_frame(&leg, side);
            prop_assert!((foot * Vec3::Z - Vec3::Z).length() < 1e-4, "sole tilted: {leg:?}");
            let toes = foot * Vec3::X;
            prop_assert!((toes.y.atan2(toes.x) - yaw).abs() < 1e-4, "toes {toes}");
            prop_assert!(leg.knee >= 0.0);
        }
    }

    #[test]
    fn out_of_reach_stretches_along_the_line() {
        let leg = flat_foot_leg(
            Vec3::new(0.0, 0.0, -0.5),
            0.0,
            Side::Left,
            THIGH,
            SHANK,
            0.21,
        );
        let got = ankle_of(&leg, Side::Left);
        assert!((got - Vec3::new(0.0, 0.0, -0.21)).length() < 1e-4, "{got}");
    }
}
