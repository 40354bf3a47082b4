//! How much the robot's legs and arms move with the dancer, per dance-with-melody file, in
//! stance and balance leg modes on one robot (the OP3 by default).
//!
//!     cargo run --release -p pamd-lab --bin legs_report -- [DATA_DIR] [--robot op3] [--seconds S]
//!         [--balance knee_standing=12,knee_deepest=55,bounce_gain=1.5,...]
//!
//! `--balance` overrides balance mode's limits (angles in degrees, as the fields of
//! `BalanceLimits`), for choosing its defaults. `--record DIR` also writes each trajectory as
//! a servo recording (`DIR/<file>_<mode>.npz`, 100 Hz, the dance alone without `pamd play`'s
//! soft start and output loop) for `tools/physics/op3_check.py report`.
//! Per file and mode, from the trajectory `pamd play` sends (retargeted, soft-limited and
//! rate-fitted, before the output loop):
//! - std: the mean over a group's servos of each servo's standard deviation, degrees, and the
//!   mean joint speed, degrees per second (the table of issue 49);
//! - kept: each group's std as a share of the same servos' std in the dancer's own motion
//!   on the robot's joints, which is the retargeting before limits and rate fitting, with
//!   the legs copied as the dancer moved them (full leg mode);
//! - r knee: correlation of each robot knee's bend with the dancer's same knee, averaged;
//!   r pelvis: of the robot's hip-line height above its lower ankle with the dancer's pelvis
//!   height above their lower ankle;
//! - at limit: the largest share of the dance any one servo spends within 1° of a limit.

use pamd::motion::io::{LoadOptions, load};
use pamd::motion::{Fps, fk, resample};
use pamd::retarget::balance::BalanceLimits;
use pamd::retarget::human::HumanFrame;
use pamd::retarget::robot_fk::{body_angles, points};
use pamd::retarget::stance::StanceReference;
use pamd::retarget::{LegMode, Options, Retargeter};
use pamd::robot::{JointFunction, Robot};
use std::path::PathBuf;

#[derive(Clone, Copy, PartialEq)]
enum Group {
    Arms,
    Legs,
    Head,
}

fn group(f: JointFunction) -> Group {
    let i = JointFunction::ALL.iter().position(|&g| g == f).unwrap_or(0);
    match i {
        0..8 => Group::Arms,
        8..20 => Group::Legs,
        _ => Group::Head,
    }
}

fn std(col: &[f32]) -> f64 {
    let n = col.len().max(1) as f64;
    let mean = col.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    (col.iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n)
        .sqrt()
}

fn correlation(a: &[f32], b: &[f32]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let (sa, sb) = (std(a), std(b));
    if sa < 1e-9 || sb < 1e-9 {
        return 0.0;
    }
    let ma = a.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64;
    let mb = b.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64;
    let cov = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (f64::from(x) - ma) * (f64::from(y) - mb))
        .sum::<f64>()
        / n as f64;
    cov / (sa * sb)
}

/// Write `trajectory` as the recording `pamd play --record` makes of its dance phase.
fn write_recording(
    path: &std::path::Path,
    robot: &Robot,
    trajectory: &pamd::retarget::RobotTrajectory,
) -> anyhow::Result<()> {
    use pamd::motion::io::npz::{Member, write};
    const RATE: f64 = 100.0;
    let joints = robot.joints.len();
    let ticks = (trajectory.duration_s() * RATE) as usize;
    let (mut t, mut phase) = (Vec::with_capacity(ticks), Vec::with_capacity(ticks));
    let (mut goal_rad, mut goal_ticks) = (Vec::new(), Vec::new());
    let mut frame = vec![0.0f32; joints];
    for k in 0..ticks {
        trajectory.sample_into(k as f64 / RATE, &mut frame);
        t.push((k as f64 / RATE) as f32);
        phase.push(1.0f32);
        for (j, &v) in robot.joints.iter().zip(&frame) {
            let tick = j.to_ticks(pamd::units::Radians(v));
            goal_ticks.push(tick.0 as f32);
            goal_rad.push(j.from_ticks(tick).0);
        }
    }
    let n = t.len();
    let ids: Vec<f32> = robot.joints.iter().map(|j| f32::from(j.id.0)).collect();
    let names: Vec<String> = robot
        .joints
        .iter()
        .map(|j| format!("{:?}", j.name))
        .collect();
    let meta = format!(
        "{{\"robot\":{:?},\"joints\":[{}],\"rate_hz\":{RATE},\"source\":\"legs_report\"}}",
        robot.name,
        names.join(",")
    );
    write(
        path,
        &[
            ("t", Member::F32(&[n], &t)),
            ("phase", Member::F32(&[n], &phase)),
            ("goal_ticks", Member::F32(&[n, joints], &goal_ticks)),
            ("goal_rad", Member::F32(&[n, joints], &goal_rad)),
            ("ids", Member::F32(&[joints], &ids)),
            ("meta", Member::U8(meta.as_bytes())),
        ],
    )?;
    Ok(())
}

/// One table row: file, mode and [`Measure::values`].
fn row(file: &str, mode: LegMode, v: &[f64; 10]) -> String {
    format!(
        "{:<12} {:<8} {:>6.1} {:>6.1} {:>6.1} {:>6.1} | {:>5.0} {:>5.0} {:>5.0} | {:>6.2} {:>6.2} | {:>6.1}",
        file,
        format!("{mode:?}").to_lowercase(),
        v[0],
        v[1],
        v[2],
        v[3],
        v[4],
        v[5],
        v[6],
        v[7],
        v[8],
        v[9]
    )
}

struct Measure {
    std: [f64; 3],
    kept: [f64; 3],
    speed: f64,
    r_knee: f64,
    r_pelvis: f64,
    at_limit: (f64, String),
}

impl Measure {
    /// The figures a row shows and the mean row averages, in column order.
    fn values(&self) -> [f64; 10] {
        [
            self.std[0],
            self.std[1],
            self.std[2],
            self.speed,
            self.kept[0],
            self.kept[1],
            self.kept[2],
            self.r_knee,
            self.r_pelvis,
            self.at_limit.0,
        ]
    }
}

/// Per-servo columns (radians) of `robot` for every frame.
fn columns(robot: &Robot, frames: impl Iterator<Item = Vec<f32>>) -> Vec<Vec<f32>> {
    let mut cols = vec![Vec::new(); robot.joints.len()];
    for f in frames {
        for (c, v) in cols.iter_mut().zip(f) {
            c.push(v);
        }
    }
    cols
}

fn group_std(robot: &Robot, cols: &[Vec<f32>], g: Group) -> f64 {
    let v: Vec<f64> = robot
        .joints
        .iter()
        .zip(cols)
        .filter(|(j, _)| group(j.function) == g)
        .map(|(_, c)| std(c).to_degrees())
        .collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn balance_limits(spec: &str) -> anyhow::Result<BalanceLimits> {
    let mut b = BalanceLimits::default();
    for item in spec.split(',').filter(|s| !s.is_empty()) {
        let (key, value) = item
            .split_once('=')
            .ok_or_else(|| anyhow::anyhow!("--balance: '{item}' is not key=value"))?;
        let v: f32 = value.parse()?;
        match key {
            "knee_standing" => b.knee_standing = v.to_radians(),
            "knee_deepest" => b.knee_deepest = v.to_radians(),
            "bounce_gain" => b.bounce_gain = v,
            "com_margin" => b.com_margin = v,
            "com_omega" => b.com_omega = v,
            "fore_aft_gain" => b.fore_aft_gain = v,
            "com_max_accel" => b.com_max_accel = v,
            "max_lift_fraction" => b.max_lift_fraction = v,
            "lift_gain" => b.lift_gain = v,
            "max_twist" => b.max_twist = v.to_radians(),
            "twist_gain" => b.twist_gain = v,
            _ => anyhow::bail!("--balance: no field '{key}'"),
        }
    }
    Ok(b)
}

fn measure(
    robot: &Robot,
    humans: &[HumanFrame],
    motion: &pamd::motion::Motion,
    legs: LegMode,
    balance: BalanceLimits,
    record: Option<&std::path::Path>,
) -> anyhow::Result<Measure> {
    let options = Options {
        leg_mode: legs,
        balance,
        ..Options::default()
    };
    let trajectory = Retargeter::new(robot, options).motion(motion);
    if let Some(path) = record {
        write_recording(path, robot, &trajectory)?;
    }
    let n = trajectory.frames().min(humans.len());
    let sent = columns(robot, (0..n).map(|f| trajectory.frame(f).to_vec()));
    // The dancer's own motion on the robot's joints: before limits, legs as the dancer's.
    let reference = StanceReference::from_frames(humans);
    let dancer_rt = Retargeter::new(
        robot,
        Options {
            leg_mode: LegMode::Full,
            ..Options::default()
        },
    );
    let own = columns(
        robot,
        humans[..n].iter().map(|h| {
            let a = dancer_rt.frame(h, &reference);
            robot.joints.iter().map(|j| a.get(j.function)).collect()
        }),
    );
    let groups = [Group::Arms, Group::Legs, Group::Head];
    let std_sent = groups.map(|g| group_std(robot, &sent, g));
    let std_own = groups.map(|g| group_std(robot, &own, g));
    let fps = motion.fps.get();
    let speed = sent
        .iter()
        .map(|c| {
            c.windows(2)
                .map(|w| f64::from((w[1] - w[0]).abs()))
                .sum::<f64>()
                / (c.len().max(2) - 1) as f64
                * fps
        })
        .sum::<f64>()
        .to_degrees()
        / sent.len().max(1) as f64;

    // Each knee against the dancer's same knee, the two r averaged.
    let robot_knees: [Vec<f32>; 2] = [0, 1].map(|side| {
        (0..n)
            .map(|f| {
                let a = body_angles(robot, trajectory.frame(f));
                if side == 0 {
                    a.left_leg.knee
                } else {
                    a.right_leg.knee
                }
            })
            .collect()
    });
    let flex = |l: &pamd::retarget::human::Limbs| l.thigh.dot(l.shank).clamp(-1.0, 1.0).acos();
    let dancer_knees: [Vec<f32>; 2] = [0, 1].map(|side| {
        humans[..n]
            .iter()
            .map(|h| flex(if side == 0 { &h.left } else { &h.right }))
            .collect()
    });
    let r_knee = 0.5
        * (correlation(&robot_knees[0], &dancer_knees[0])
            + correlation(&robot_knees[1], &dancer_knees[1]));
    let robot_pelvis: Vec<f32> = (0..n)
        .map(|f| {
            let p = points(robot, &body_angles(robot, trajectory.frame(f)));
            -p.legs[0][2].z.min(p.legs[1][2].z)
        })
        .collect();
    let dancer_pelvis: Vec<f32> = humans[..n]
        .iter()
        .map(|h| h.support.pelvis_over_floor)
        .collect();

    let at_limit = robot
        .joints
        .iter()
        .zip(&sent)
        .map(|(j, c)| {
            let (lo, hi) = j.limits_radians();
            let near = 1f32.to_radians();
            let share = c
                .iter()
                .filter(|&&v| v - lo < near || hi - v < near)
                .count() as f64
                / c.len().max(1) as f64;
            (100.0 * share, j.name.clone())
        })
        .fold(
            (0.0, String::new()),
            |best, x| if x.0 > best.0 { x } else { best },
        );
    Ok(Measure {
        std: std_sent,
        kept: [0, 1, 2].map(|i| 100.0 * std_sent[i] / std_own[i].max(1e-9)),
        speed,
        r_knee,
        r_pelvis: correlation(&robot_pelvis, &dancer_pelvis),
        at_limit,
    })
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let robot = pamd::robot::load(&value("--robot").unwrap_or_else(|| "op3".into()))?;
    let seconds: Option<f64> = value("--seconds").map(|s| s.parse()).transpose()?;
    let balance = balance_limits(&value("--balance").unwrap_or_default())?;
    let record = value("--record").map(PathBuf::from);
    if let Some(d) = &record {
        std::fs::create_dir_all(d)?;
    }
    let dir = args
        .iter()
        .enumerate()
        .find(|(i, a)| !a.starts_with("--") && (*i == 0 || !args[i - 1].starts_with("--")))
        .map(|(_, a)| PathBuf::from(a))
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/dance-with-melody")
        });
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "npz"))
        .collect();
    files.sort();
    println!(
        "robot {}; std ° arms/legs/head, mean speed °/s, kept % of the dancer's own std arms/legs/head, r knee, r pelvis, most time at a limit",
        robot.name
    );
    println!(
        "{:<12} {:<8} {:>6} {:>6} {:>6} {:>6} | {:>5} {:>5} {:>5} | {:>6} {:>6} | {:>6} joint",
        "file",
        "legs",
        "arms°",
        "legs°",
        "head°",
        "°/s",
        "arms%",
        "legs%",
        "head%",
        "r knee",
        "r pel",
        "limit%"
    );
    let modes = [LegMode::Stance, LegMode::Balance];
    let mut sums = vec![[0.0f64; 10]; modes.len()];
    let mut worst_r = [f64::INFINITY; 2];
    for path in &files {
        let mut motion = load(
            path,
            &LoadOptions {
                trim_non_finite: true,
                ..LoadOptions::default()
            },
        )?;
        if let Some(s) = seconds {
            let keep = ((s * motion.fps.get()) as usize).min(motion.poses.len());
            motion.poses.truncate(keep);
        }
        let motion = resample::to_fps(&motion, Fps::CONTRACT);
        let humans: Vec<HumanFrame> = motion
            .poses
            .iter()
            .map(|p| HumanFrame::from_globals(&fk::forward(p)))
            .collect();
        let stem = path
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        for (m, &mode) in modes.iter().enumerate() {
            let path = record
                .as_ref()
                .map(|d| d.join(format!("{stem}_{}.npz", format!("{mode:?}").to_lowercase())));
            let r = measure(&robot, &humans, &motion, mode, balance, path.as_deref())?;
            let values = r.values();
            println!("{} {}", row(&stem, mode, &values), r.at_limit.1);
            for (sum, v) in sums[m].iter_mut().zip(values) {
                *sum += v;
            }
            if mode == LegMode::Balance {
                worst_r = [worst_r[0].min(r.r_knee), worst_r[1].min(r.r_pelvis)];
            }
        }
    }
    let n = files.len().max(1) as f64;
    for (m, mode) in modes.iter().enumerate() {
        println!("{}", row("mean", *mode, &sums[m].map(|v| v / n)));
    }
    println!(
        "balance: lowest r knee {:.2}, lowest r pelvis {:.2} over {} files",
        worst_r[0],
        worst_r[1],
        files.len()
    );
    Ok(())
}
