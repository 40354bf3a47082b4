//! What balance mode carries from frame to frame: where the centre of mass and the feet
//! have got to. The dancer's weight may change feet in a tenth of a second; the robot's
//! centre of mass follows critically damped with a bounded acceleration (so that the
//! zero-moment point stays within the sole: at a centre of mass 0.25 m up, 0.4 m/s² moves
//! it 1 cm), a foot lifts
//! only once the centre of mass is over the other foot, and the centre of mass leaves that
//! foot only once the lifted foot is down again.

use super::{BalanceLimits, BalancePlan};

/// How fast a foot rises or sets down, m/s.
const LIFT_SPEED: f32 = 0.25;
/// Below this a foot counts as down, metres.
const DOWN_M: f32 = 0.001;

/// Balance mode's state between frames, in the floor frame of [`BalancePlan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceState {
    /// Seconds per frame.
    dt: f32,
    /// The centre of mass across the feet, metres, and its speed, m/s.
    com_y: f32,
    com_v: f32,
    /// Each foot's lift, metres: left, right.
    lift: [f32; 2],
}

impl BalanceState {
    /// Standing on both feet, weight even, for frames at `fps`.
    pub fn new(fps: f64) -> Self {
        BalanceState {
            dt: (1.0 / fps.max(1.0)) as f32,
            com_y: 0.0,
            com_v: 0.0,
            lift: [0.0; 2],
        }
    }

    /// Advance one frame towards `wanted` (what the dancer's frame asks, [`super::plan`]) and
    /// return what the robot does in it. `half` is half the robot's hip width (the feet's
    /// spots are at ±half).
    pub fn step(&mut self, wanted: &BalancePlan, limits: &BalanceLimits, half: f32) -> BalancePlan {
        let most = (half - limits.com_margin).max(0.0);
        let over = |side: f32, y: f32| (y - side * half).abs() <= limits.com_margin + 0.004;
        // A lifted foot holds the centre of mass over the other until it is down.
        let lifted = [0, 1].into_iter().find(|&i| self.lift[i] > DOWN_M);
        let target = match lifted {
            Some(0) => -most,
            Some(_) => most,
            None => wanted.com_target_y,
        };
        let (omega, most_accel) = (limits.com_omega, limits.com_max_accel);
        let accel = (omega * omega * (target - self.com_y) - 2.0 * omega * self.com_v)
            .clamp(-most_accel, most_accel);
        self.com_v += accel * self.dt;
        self.com_y = (self.com_y + self.com_v * self.dt).clamp(-most, most);
        // One foot at a time, the one the dancer lifts higher, and only over the other foot.
        let pick = if wanted.lift[0] >= wanted.lift[1] {
            0
        } else {
            1
        };
        for i in 0..2 {
            let stance_side = if i == 0 { -1.0 } else { 1.0 };
            let may = lifted.is_none_or(|l| l == i) && i == pick && over(stance_side, self.com_y);
            let goal = if may { wanted.lift[i] } else { 0.0 };
            let step = LIFT_SPEED * self.dt;
            self.lift[i] += (goal - self.lift[i]).clamp(-step, step);
        }
        BalancePlan {
            com_target_y: self.com_y,
            lift: self.lift,
            ..*wanted
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wanted(y: f32, lift: [f32; 2]) -> BalancePlan {
        BalancePlan {
            com_target_y: y,
            lift,
            twist: 0.0,
            height: 0.2,
        }
    }

    #[test]
    fn the_weight_moves_over_before_a_foot_lifts_and_stays_until_it_is_down() {
        let limits = BalanceLimits::default();
        let half = 0.054;
        let mut s = BalanceState::new(30.0);
        // The dancer snaps onto the left foot and lifts the right at once.
        let mut first_lift = None;
        for f in 0..60 {
            let p = s.step(&wanted(0.05, [0.0, 0.03]), &limits, half);
            if p.lift[1] > 0.0 && first_lift.is_none() {
                first_lift = Some(f);
                assert!(p.com_target_y > half - limits.com_margin - 0.005, "{p:?}");
            }
            assert!(p.com_target_y.abs() <= half);
        }
        assert!(first_lift.is_some_and(|f| f > 5), "{first_lift:?}");
        // Then onto the right foot: the left foot cannot lift, nor the weight leave, until the
        // right foot is down.
        let mut was_lifted = true;
        for _ in 0..60 {
            let p = s.step(&wanted(-0.05, [0.03, 0.0]), &limits, half);
            if p.lift[1] > DOWN_M {
                assert!(p.com_target_y > half - limits.com_margin - 0.005, "{p:?}");
                assert_eq!(p.lift[0], 0.0);
            } else {
                was_lifted = false;
            }
        }
        assert!(!was_lifted, "the right foot came down");
        let p = s.step(&wanted(-0.05, [0.03, 0.0]), &limits, half);
        assert!(p.com_target_y < 0.0, "the weight went over: {p:?}");
    }
}
