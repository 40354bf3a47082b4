//! `pamd bus`: scan, ping, read, write, torque and watch servos on a serial port.

use super::ids::{IdList, parse_id, parse_id_list, parse_ids};
use crate::bus::error::hardware_bits;
use crate::bus::registers::{self, resolve};
use crate::bus::registers::{describe_hardware, hardware_error_status};
use crate::bus::serial::{LATENCY_ADVICE, SerialTransport};
use crate::bus::{BusConfig, ProtocolBus, ReadMode, Reading, RetryPolicy, ServoBus, ServoId};
use anyhow::{Context, bail};
use bridge::Protocol;
use bridge::control_table::{ServoModel, model_by_name, names};
use clap::{Args, Subcommand, ValueEnum};
use std::io::Write;
use std::time::{Duration, Instant};

/// Options shared by every `pamd bus` command.
#[derive(Debug, Args)]
#[command(after_help = LATENCY_ADVICE)]
pub struct BusArgs {
    /// Serial device of the USB adapter (or the path `pamd sim-bus --pty` printed).
    #[arg(long, short, env = "PAMD_PORT")]
    port: String,
    /// Line rate in bits per second.
    #[arg(long, short, default_value_t = 1_000_000)]
    baud: u32,
    /// Wire protocol: dxl1 (AX, MX), dxl2 (X series), sts (Feetech STS/SMS), scs (Feetech SCS).
    #[arg(long, default_value = "dxl2", value_parser = super::bus_cmd_protocol)]
    protocol: Protocol,
    /// Servo model to assume instead of asking each servo (e.g. XM430-W350).
    #[arg(long, value_parser = parse_model)]
    model: Option<&'static ServoModel>,
    /// Reply timeout in milliseconds, beyond the packet's wire time.
    #[arg(long, default_value_t = 20)]
    timeout_ms: u64,
    /// Tries per request [default: 3; 1 for scan, which is mostly waiting on silence].
    #[arg(long)]
    retries: Option<u32>,
    #[command(subcommand)]
    command: BusCommand,
}

#[derive(Debug, Subcommand)]
enum BusCommand {
    /// Ping a range of ids and list the servos that answer.
    Scan {
        /// Ids to try.
        #[arg(long, default_value = "0-252", value_parser = parse_id_list)]
        ids: IdList,
    },
    /// Ping one servo.
    Ping {
        /// Servo id (0-252).
        #[arg(value_parser = parse_id)]
        id: u8,
    },
    /// Read a register by name (goal_position) or address (116).
    Read {
        /// Servo id (0-252).
        #[arg(value_parser = parse_id)]
        id: u8,
        /// Register name or address.
        register: String,
    },
    /// Write a register by name or address.
    Write {
        /// Servo id (0-252).
        #[arg(value_parser = parse_id)]
        id: u8,
        /// Register name or address.
        register: String,
        /// Value, in the register's own units.
        #[arg(allow_negative_numbers = true)]
        value: i32,
    },
    /// Switch torque on or off (all servos that answer a scan, or the ids given).
    Torque {
        /// on or off.
        state: OnOff,
        /// Ids (default: scan for them).
        #[arg(value_parser = parse_id_list)]
        ids: Option<IdList>,
    },
    /// Show present positions live.
    Watch {
        /// Ids (default: scan for them).
        #[arg(long, value_parser = parse_id_list)]
        ids: Option<IdList>,
        /// Updates per second.
        #[arg(long, default_value_t = 10.0)]
        rate: f64,
        /// Stop after this many updates (default: until Ctrl-C).
        #[arg(long)]
        count: Option<u64>,
        /// Read with FAST_SYNC_READ (Protocol 2.0, recent firmware).
        #[arg(long)]
        fast: bool,
    },
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum OnOff {
    On,
    Off,
}

fn parse_model(s: &str) -> Result<&'static ServoModel, String> {
    model_by_name(s).ok_or_else(|| {
        let known: Vec<_> = bridge::control_table::MODELS
            .iter()
            .map(|m| m.name)
            .collect();
        format!("unknown servo model '{s}' (known: {})", known.join(", "))
    })
}

/// Open the port and wrap it in a protocol client.
fn open(args: &BusArgs) -> anyhow::Result<ProtocolBus<SerialTransport>> {
    if let Some(m) = args.model
        && m.protocol != args.protocol
    {
        bail!(
            "model {} speaks {}, not --protocol {}",
            m.name,
            m.protocol,
            args.protocol
        );
    }
    let transport = SerialTransport::open(&args.port, args.baud)
        .with_context(|| {
            format!(
                "cannot open serial port {} at {} baud (USB adapters appear as /dev/ttyUSB* or /dev/ttyACM*; \
                 check the device exists and you are in the dialout group)",
                args.port, args.baud
            )
        })?;
    let mut config = BusConfig::new(args.protocol);
    config.retry = RetryPolicy {
        attempts: args.retries.unwrap_or(3).max(1),
        timeout: Duration::from_millis(args.timeout_ms),
    };
    config.default_model = args.model;
    Ok(ProtocolBus::new(transport, config))
}

fn no_servo_hint(args: &BusArgs) -> String {
    format!(
        "nothing answered on {} at {} baud speaking {}: check power, wiring, baud rate and protocol",
        args.port, args.baud, args.protocol
    )
}

/// The model of `id`: from `--model`, else by pinging it.
fn model_of(
    bus: &mut ProtocolBus<SerialTransport>,
    args: &BusArgs,
    id: ServoId,
) -> anyhow::Result<&'static ServoModel> {
    if let Some(m) = args.model {
        return Ok(m);
    }
    let info = bus
        .ping(id)
        .with_context(|| format!("servo {id} did not answer a ping on {}", args.port))?;
    info.model.with_context(|| {
        format!(
            "servo {id} is model number {}, which this build does not know; pass --model",
            info.model_number
        )
    })
}

fn scan(
    bus: &mut ProtocolBus<SerialTransport>,
    args: &BusArgs,
    ids: &[ServoId],
) -> anyhow::Result<Vec<ServoId>> {
    let found = bus
        .scan(&mut ids.iter().copied())
        .with_context(|| format!("scan of {} failed", args.port))?;
    if found.is_empty() {
        bail!("{}", no_servo_hint(args));
    }
    Ok(found.iter().map(|i| i.id).collect())
}

/// The ids given (each pinged so its model is known), or every servo a scan finds.
fn servos(
    bus: &mut ProtocolBus<SerialTransport>,
    args: &BusArgs,
    ids: Option<&IdList>,
) -> anyhow::Result<Vec<ServoId>> {
    match ids {
        Some(IdList(ids)) => {
            for &id in ids {
                model_of(bus, args, id)?;
            }
            Ok(ids.clone())
        }
        None => scan(bus, args, &parse_ids("0-252").map_err(anyhow::Error::msg)?),
    }
}

/// Run a `pamd bus` command.
pub fn run(args: BusArgs) -> anyhow::Result<()> {
    let mut bus = open(&args)?;
    match &args.command {
        BusCommand::Scan { ids } => {
            // One short try per id unless told otherwise: a scan is mostly waiting on silence.
            let retry = bus.config().retry;
            bus.set_retry(RetryPolicy {
                attempts: args.retries.unwrap_or(1).max(1),
                ..retry
            });
            let started = Instant::now();
            let found = bus
                .scan(&mut ids.0.iter().copied())
                .with_context(|| format!("scan of {} failed", args.port))?;
            if found.is_empty() {
                bail!("{}", no_servo_hint(&args));
            }
            println!(
                "{:>4}  {:<12} {:>7}  {:>8}",
                "id", "model", "number", "firmware"
            );
            for info in &found {
                let fw = info.firmware.map_or("-".to_string(), |f| f.to_string());
                println!(
                    "{:>4}  {:<12} {:>7}  {:>8}",
                    info.id,
                    info.model_name(),
                    info.model_number,
                    fw
                );
            }
            eprintln!(
                "{} servo(s) in {:.1} s",
                found.len(),
                started.elapsed().as_secs_f64()
            );
        }
        BusCommand::Ping { id } => {
            let id = ServoId(*id);
            let info = bus
                .ping(id)
                .with_context(|| format!("ping of servo {id} on {}", args.port))?;
            let fw = info.firmware.map_or("-".to_string(), |f| f.to_string());
            println!(
                "servo {id}: {} (model number {}, firmware {fw})",
                info.model_name(),
                info.model_number
            );
            // Protocol 2.0 replies only flag a hardware error; the register says which.
            match info
                .model
                .and_then(|m| hardware_error_status(&mut bus, id, m))
            {
                Some(Ok(0)) => println!("hardware errors: none"),
                Some(Ok(byte)) => println!("hardware errors: {}", hardware_bits(byte)),
                Some(Err(e)) => eprintln!("warning: hardware_error_status unreadable: {e}"),
                None => {}
            }
        }
        BusCommand::Read { id, register } => {
            let id = ServoId(*id);
            let model = model_of(&mut bus, &args, id)?;
            let reg = resolve(model, register)?;
            let value = registers::read_value(&mut bus, id, model, reg)
                .with_context(|| format!("reading {} of servo {id}", reg.name))?;
            print!("{} = {value}", reg.name);
            if reg.name == names::GOAL_POSITION || reg.name == names::PRESENT_POSITION {
                let deg =
                    (value - model.position.center_tick) as f32 * model.position.degrees_per_tick();
                print!(" ({deg:+.2}° from centre)");
            }
            println!();
        }
        BusCommand::Write {
            id,
            register,
            value,
        } => {
            let id = ServoId(*id);
            let model = model_of(&mut bus, &args, id)?;
            let reg = resolve(model, register)?;
            registers::write_value(&mut bus, id, model, reg, *value)
                .with_context(|| format!("writing {value} to {} of servo {id}", reg.name))?;
            println!("servo {id}: {} <- {value}", reg.name);
        }
        BusCommand::Torque { state, ids } => {
            let ids = servos(&mut bus, &args, ids.as_ref())?;
            let on = matches!(state, OnOff::On);
            bus.set_torque(&ids, on).context("torque write failed")?;
            // Sync writes are not acknowledged: read back to confirm.
            for &id in &ids {
                let model = model_of(&mut bus, &args, id)?;
                let reg = resolve(model, names::TORQUE_ENABLE)?;
                let v = registers::read_value(&mut bus, id, model, reg)?;
                if (v != 0) != on {
                    bail!("servo {id} still reads torque_enable = {v}");
                }
            }
            println!(
                "torque {} on {} servo(s)",
                if on { "on" } else { "off" },
                ids.len()
            );
        }
        BusCommand::Watch {
            ids,
            rate,
            count,
            fast,
        } => {
            let ids = servos(&mut bus, &args, ids.as_ref())?;
            if *fast {
                bus.set_read_mode(ReadMode::FastSync);
            }
            watch(&mut bus, &ids, *rate, *count)?;
        }
    }
    Ok(())
}

fn watch(
    bus: &mut impl ServoBus,
    ids: &[ServoId],
    rate: f64,
    count: Option<u64>,
) -> anyhow::Result<()> {
    if !(rate > 0.0 && rate.is_finite()) {
        bail!("--rate must be a positive number of updates per second, got {rate}");
    }
    let period = Duration::from_secs_f64(1.0 / rate);
    let header: Vec<String> = ids
        .iter()
        .map(|id| format!("{:>6}", format!("#{id}")))
        .collect();
    eprintln!("present positions in ticks; -- no reply, ! error bits (named when they change)");
    println!("{}", header.join(" "));
    let mut readings = vec![Reading::Missing; ids.len()];
    let mut shown: Vec<Option<u8>> = vec![None; ids.len()];
    let mut next = Instant::now();
    let mut n = 0u64;
    let stdout = std::io::stdout();
    loop {
        bus.read_each(ids, &mut readings)
            .context("reading present positions")?;
        let line: Vec<String> = readings
            .iter()
            .map(|r| match r {
                Reading::Position { ticks, error: None } => format!("{:>6}", ticks.0),
                Reading::Position { ticks, .. } => format!("{:>5}!", ticks.0),
                Reading::Refused(_) => format!("{:>6}", "!"),
                Reading::Missing => format!("{:>6}", "--"),
            })
            .collect();
        {
            let mut out = stdout.lock();
            writeln!(out, "{}", line.join(" "))?;
            out.flush()?;
        }
        for ((&id, reading), shown) in ids.iter().zip(&readings).zip(&mut shown) {
            let byte = reading.error().map(|e| e.byte());
            if byte.is_some() && byte != *shown {
                let error = reading.error().expect("just seen");
                let what = match bus.model(id) {
                    Some(model) if error.is_hardware() => describe_hardware(bus, id, model, error),
                    _ => error.to_string(),
                };
                eprintln!("servo {id} reports: {what}");
            }
            if !matches!(reading, Reading::Missing) {
                *shown = byte;
            }
        }
        n += 1;
        if count.is_some_and(|c| n >= c) {
            return Ok(());
        }
        next += period;
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        } else {
            next = Instant::now();
        }
    }
}
