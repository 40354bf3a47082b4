//! `pamd sim-bus`: simulated servos on a pseudo-terminal.

use super::ids::{IdList, parse_id_list};
use super::out_file::OutFile;
use crate::bus::sim::{Faults, SimBus, pty::PtyServer};
use anyhow::{Context, bail};
use bridge::Protocol;
use bridge::control_table::{ServoModel, model_by_name, names};
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Options of `pamd sim-bus`.
#[derive(Debug, Args)]
#[command(
    after_help = "The first line on stdout is the device path; clients open it like a USB adapter:\n  \
    pamd sim-bus --pty --protocol dxl2 --model XM430-W350 --ids 1-20\n  \
    pamd bus --port /dev/pts/N scan"
)]
pub struct SimBusArgs {
    /// Serve on a pseudo-terminal (the only mode so far; required so the choice is explicit).
    #[arg(long)]
    pty: bool,
    /// Serve a robot's servos (see `pamd robots`): its protocol, baud, ids and models, each at
    /// its rest pose. Replaces --protocol, --model, --ids and --baud.
    #[arg(long, conflicts_with_all = ["protocol", "model", "ids", "baud"])]
    robot: Option<String>,
    /// Wire protocol: dxl1, dxl2, sts, scs.
    #[arg(long, default_value = "dxl2", value_parser = super::bus_cmd_protocol)]
    protocol: Protocol,
    /// Servo model of every simulated servo.
    #[arg(long, default_value = "XM430-W350")]
    model: String,
    /// Servo ids.
    #[arg(long, default_value = "1-20", value_parser = parse_id_list)]
    ids: IdList,
    /// Baud rate used for wire-time pacing.
    #[arg(long, default_value_t = 1_000_000)]
    baud: u32,
    /// Answer as fast as possible instead of taking each packet's wire time at --baud.
    #[arg(long)]
    no_pacing: bool,
    /// Return delay of every servo in microseconds (default: the model's factory value).
    #[arg(long)]
    return_delay_us: Option<u32>,
    /// Also make the device reachable at this path (a symlink, e.g. /tmp/ttyDXL); an
    /// existing path is refused, an existing symlink replaced only with --force.
    #[arg(long)]
    link: Option<PathBuf>,
    /// Write every goal received to this CSV file (time_s,id,goal,accepted), under a
    /// partial name until the server stops.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Replace an existing --record file or --link symlink.
    #[arg(long)]
    force: bool,
    /// Fault: probability that any reply is dropped.
    #[arg(long, default_value_t = 0.0)]
    drop_rate: f64,
    /// Fault: probability that any reply's checksum is corrupted.
    #[arg(long, default_value_t = 0.0)]
    corrupt_rate: f64,
    /// Fault: extra reply delay in microseconds.
    #[arg(long, default_value_t = 0)]
    delay_us: u64,
    /// Fault: these ids are gone (never answer).
    #[arg(long, value_parser = parse_id_list)]
    vanish: Option<IdList>,
    /// Fault: these ids report an overload.
    #[arg(long, value_parser = parse_id_list)]
    overload: Option<IdList>,
    /// Fault: these ids are jammed (answer, but do not move).
    #[arg(long, value_parser = parse_id_list)]
    stuck: Option<IdList>,
    /// Seed of the fault generator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn model(name: &str, protocol: Protocol) -> anyhow::Result<&'static ServoModel> {
    let Some(m) = model_by_name(name) else {
        let known: Vec<_> = bridge::control_table::MODELS
            .iter()
            .map(|m| m.name)
            .collect();
        bail!("unknown servo model '{name}' (known: {})", known.join(", "));
    };
    if m.protocol != protocol {
        bail!(
            "{} speaks {}, not --protocol {protocol}",
            m.name,
            m.protocol
        );
    }
    Ok(m)
}

/// Build the simulated bus the options describe.
fn build(args: &SimBusArgs) -> anyhow::Result<(SimBus, String)> {
    for (what, p) in [
        ("--drop-rate", args.drop_rate),
        ("--corrupt-rate", args.corrupt_rate),
    ] {
        if !(0.0..=1.0).contains(&p) {
            bail!("{what} must be a probability in 0..=1, got {p}");
        }
    }
    let (mut bus, ids, what) = match &args.robot {
        Some(name) => {
            let robot =
                crate::robot::load(name).with_context(|| format!("loading robot '{name}'"))?;
            let mut bus = robot
                .sim_bus()
                .with_context(|| format!("simulating {}", robot.name))?;
            bus.set_pacing(!args.no_pacing);
            let what = format!(
                "{} ({} servos, {}) at {} baud",
                robot.name,
                robot.joints.len(),
                robot.protocol,
                robot.baud
            );
            (bus, robot.ids(), what)
        }
        None => {
            let model = model(&args.model, args.protocol)?;
            let mut bus = SimBus::new(args.protocol, args.baud, !args.no_pacing);
            for &id in &args.ids.0 {
                bus.add(id, model).map_err(anyhow::Error::msg)?;
            }
            let what = format!(
                "{} x {} ({}) at {} baud",
                args.ids.0.len(),
                args.model,
                args.protocol,
                args.baud
            );
            (bus, args.ids.0.clone(), what)
        }
    };
    bus.seed(args.seed);
    for id in ids {
        let Some(servo) = bus.servo_mut(id) else {
            continue;
        };
        if let Some(us) = args.return_delay_us {
            servo.set(names::RETURN_DELAY_TIME, (us / 2) as i32);
        }
        servo.faults = Faults {
            drop_rate: args.drop_rate,
            corrupt_rate: args.corrupt_rate,
            delay: Duration::from_micros(args.delay_us),
            vanished: args.vanish.as_ref().is_some_and(|v| v.0.contains(&id)),
            overload: args.overload.as_ref().is_some_and(|v| v.0.contains(&id)),
            stuck: args.stuck.as_ref().is_some_and(|v| v.0.contains(&id)),
            ..Faults::default()
        };
    }
    Ok((bus, what))
}

/// Run `pamd sim-bus`.
pub fn run(args: SimBusArgs) -> anyhow::Result<()> {
    if !args.pty {
        bail!("pass --pty: the simulated bus is served on a pseudo-terminal");
    }
    let (bus, what) = build(&args)?;
    let target = args
        .record
        .as_deref()
        .map(|p| OutFile::check(p, &[], args.force))
        .transpose()?;
    if let Some(link) = &args.link {
        check_link(link, args.force)?;
    }
    let mut server = PtyServer::open(bus).context("cannot open a pseudo-terminal")?;
    let path = server.path().to_path_buf();
    if let Some(link) = &args.link {
        if args.force {
            let _ = std::fs::remove_file(link);
        }
        std::os::unix::fs::symlink(&path, link)
            .with_context(|| format!("cannot create the link {}", link.display()))?;
    }
    let mut record = match &target {
        Some(t) => {
            let mut f = std::fs::File::create(t.partial())
                .with_context(|| format!("cannot create {}", t.partial().display()))?;
            writeln!(f, "time_s,id,goal,accepted")?;
            Some(f)
        }
        None => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("cannot install the signal handler")?;
    }
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{}", path.display())?;
        out.flush()?;
    }
    eprintln!(
        "serving {what}{} on {}; Ctrl-C to stop",
        if args.no_pacing {
            " without pacing"
        } else {
            ""
        },
        path.display()
    );
    let mut write_error = None;
    server.serve(&stop, |g| {
        if let Some(f) = record.as_mut()
            && write_error.is_none()
            && let Err(e) = writeln!(
                f,
                "{:.6},{},{},{}",
                g.time.as_secs_f64(),
                g.id,
                g.goal.0,
                u8::from(g.accepted)
            )
        {
            write_error = Some(e);
        }
    })?;
    if let Some(link) = &args.link {
        remove_own_link(link, &path);
    }
    if let Some(e) = write_error {
        return Err(e).context("writing the goal record");
    }
    drop(record);
    if let Some(t) = target {
        t.commit()?;
    }
    eprintln!("stopped");
    Ok(())
}

/// `--link` may name a new path, or (with `force`) an existing symlink; never a file.
fn check_link(link: &Path, force: bool) -> anyhow::Result<()> {
    match std::fs::symlink_metadata(link) {
        Err(_) => Ok(()),
        Ok(m) if m.file_type().is_symlink() && force => Ok(()),
        Ok(m) if m.file_type().is_symlink() => bail!(
            "--link {} exists (a symlink); pass --force to replace it",
            link.display()
        ),
        Ok(_) => bail!(
            "--link {} exists and is not a symlink; refusing to replace it",
            link.display()
        ),
    }
}

/// Remove the `--link` symlink if it still points at this server's pty.
fn remove_own_link(link: &Path, pty: &Path) {
    if std::fs::read_link(link).is_ok_and(|target| target == pty) {
        let _ = std::fs::remove_file(link);
    }
}
