//! `pamd calibrate`: measure a robot's zero offsets and ranges by hand, on the terminal.

use super::out_file::OutFile;
use crate::bus::serial::{LATENCY_ADVICE, SerialTransport};
use crate::robot::calibrate::{
    CalibrationError, CalibrationOptions, Operator, SweepRange, calibrate,
};
use crate::robot::{self};
use crate::units::Degrees;
use anyhow::{Context, bail};
use clap::Args;
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

/// Options of `pamd calibrate`.
#[derive(Debug, Args)]
#[command(after_help = LATENCY_ADVICE)]
pub struct CalibrateArgs {
    /// A shipped robot's name or a robot file.
    #[arg(long)]
    robot: String,
    /// Serial device of the USB adapter (or the path `pamd sim-bus --pty` printed).
    #[arg(long, short, env = "PAMD_PORT")]
    port: String,
    /// Line rate in bits per second (default: the robot file's).
    #[arg(long, short)]
    baud: Option<u32>,
    /// Where to write the calibrated file (default: NAME.calibrated.toml).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
    /// Degrees kept between a measured stop and the limit written.
    #[arg(long, default_value_t = 2.0)]
    margin_deg: f32,
}

/// The operator at the terminal: Enter confirms, a live table shows the sweep.
struct Terminal {
    lines: Receiver<()>,
    last_draw: Option<Instant>,
    drawn: usize,
}

impl Terminal {
    fn new() -> Self {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::stdin().lock().lines() {
                if line.is_err() || tx.send(()).is_err() {
                    break;
                }
            }
        });
        Terminal {
            lines: rx,
            last_draw: None,
            drawn: 0,
        }
    }
}

impl Operator for Terminal {
    fn confirm(&mut self, instruction: &str) -> Result<(), CalibrationError> {
        println!("\n{instruction}");
        self.lines.recv().map_err(|_| CalibrationError::Aborted)
    }

    fn sweep(&mut self, ranges: &[SweepRange<'_>]) -> bool {
        let due = self
            .last_draw
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(200));
        if due {
            let mut out = std::io::stdout().lock();
            if self.drawn > 0 {
                let _ = write!(out, "\x1b[{}A", self.drawn);
            }
            for r in ranges {
                let _ = writeln!(
                    out,
                    "\x1b[2K{:<18} {:>3}  now {:>7.1}°  seen [{:>7.1}°, {:>7.1}°]  file [{:>6.1}°, {:>6.1}°]",
                    r.joint.name,
                    r.joint.id,
                    r.now.0,
                    r.min.0,
                    r.max.0,
                    r.joint.min.0,
                    r.joint.max.0
                );
            }
            let _ = out.flush();
            self.drawn = ranges.len();
            self.last_draw = Some(Instant::now());
        }
        std::thread::sleep(Duration::from_millis(20));
        !matches!(self.lines.try_recv(), Err(TryRecvError::Empty))
    }

    fn note(&mut self, text: &str) {
        println!("{text}");
    }
}

/// Run `pamd calibrate`.
pub fn run(args: CalibrateArgs) -> anyhow::Result<()> {
    if !(args.margin_deg.is_finite() && args.margin_deg >= 0.0) {
        bail!(
            "--margin-deg must be a non-negative number, got {}",
            args.margin_deg
        );
    }
    let source = robot::source(&args.robot)?;
    let robot = source.parse()?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.calibrated.toml", robot.name)));
    let robot_file = source.path.clone();
    let target = OutFile::check(
        &out,
        &robot_file.as_deref().into_iter().collect::<Vec<_>>(),
        args.force,
    )?;
    let baud = args.baud.unwrap_or(robot.baud);
    let transport = SerialTransport::open(&args.port, baud)
        .with_context(|| format!("cannot open serial port {} at {baud} baud", args.port))?;
    let mut bus = robot.bus(transport)?;
    let options = CalibrationOptions {
        margin: Degrees(args.margin_deg),
        ..CalibrationOptions::default()
    };
    println!(
        "calibrating {} ({} servos, {} at {baud} bps) on {}",
        robot.name,
        robot.joints.len(),
        robot.protocol.name(),
        args.port
    );
    let result = calibrate(&robot, &source, &mut bus, &mut Terminal::new(), &options)
        .context("calibration")?;
    std::fs::write(target.partial(), &result.toml)
        .with_context(|| format!("writing {}", out.display()))?;
    target.commit()?;
    println!();
    for j in &result.joints {
        println!(
            "{:<18} zero_offset {:>7.1}°  limits [{:>7.1}°, {:>7.1}°]{}",
            j.name,
            j.zero_offset.0,
            j.min.0,
            j.max.0,
            if j.swept {
                ""
            } else {
                "  (not moved: limits kept)"
            }
        );
    }
    println!(
        "wrote {}; check it with `pamd robot check {}`",
        out.display(),
        out.display()
    );
    Ok(())
}
