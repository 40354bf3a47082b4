//! The protocol client against the simulated servos, in-process on a virtual clock: every
//! instruction round-trips, goals stay within limits, faults give retries and typed errors.

use bridge::control_table::{
    AX_12A, MX_28_P1, SCS0009, STS3215, ServoModel, XL330_M288, XM430_W350, names,
};
use bridge::dxl2::{self, ErrorKind, Instruction, InstructionPacket, StatusPacket};
use bridge::{Protocol, ServoId, Ticks};
use pamd::bus::registers::{read_value, resolve, write_value};
use pamd::bus::sim::{SimBus, SimTransport};
use pamd::bus::{BusConfig, BusError, Goal, ProtocolBus, ReadMode, ServoBus, ServoError};
use std::time::Duration;

const MODELS: [&ServoModel; 6] = [
    &XM430_W350,
    &XL330_M288,
    &AX_12A,
    &MX_28_P1,
    &STS3215,
    &SCS0009,
];

fn bus_with(model: &'static ServoModel, ids: &[u8], mode: ReadMode) -> ProtocolBus<SimTransport> {
    let mut sim = SimBus::new(model.protocol, 1_000_000, true);
    for &id in ids {
        sim.add(ServoId(id), model).expect("fresh id");
    }
    let mut config = BusConfig::new(model.protocol);
    config.read_mode = mode;
    ProtocolBus::new(SimTransport::new(sim), config)
}

fn ids(v: &[u8]) -> Vec<ServoId> {
    v.iter().copied().map(ServoId).collect()
}

#[test]
fn every_model_pings_reads_writes_and_moves() {
    for model in MODELS {
        let mode = if model.protocol == Protocol::Dxl1 {
            ReadMode::Individual
        } else {
            ReadMode::Sync
        };
        let mut bus = bus_with(model, &[1, 2, 3], mode);
        let found = bus.scan(&mut (0..6).map(ServoId)).expect("scan");
        assert_eq!(
            found.iter().map(|f| f.id.0).collect::<Vec<_>>(),
            vec![1, 2, 3],
            "{}",
            model.name
        );
        assert!(
            found
                .iter()
                .all(|f| f.model.map(|m| m.name) == Some(model.name)),
            "{}",
            model.name
        );

        let id_reg = resolve(model, names::ID).expect("id register");
        assert_eq!(
            read_value(&mut bus, ServoId(2), model, id_reg).expect("read id"),
            2
        );

        let servos = ids(&[1, 2, 3]);
        bus.set_torque(&servos, true).expect("torque on");
        let c = model.position.center_tick;
        let goals: Vec<Goal> = servos
            .iter()
            .enumerate()
            .map(|(i, &id)| Goal {
                id,
                position: Ticks(c + 40 * (i as i32 + 1)),
            })
            .collect();
        bus.write_goals(&goals).expect("sync write");
        bus.transport_mut().advance(Duration::from_secs(2));
        let mut present = vec![Ticks(0); 3];
        bus.read_positions(&servos, &mut present)
            .expect("read positions");
        let want: Vec<Ticks> = goals.iter().map(|g| g.position).collect();
        assert_eq!(present, want, "{}", model.name);

        // A single WRITE moves one servo; the goal log has every goal with its time.
        let goal = resolve(model, names::GOAL_POSITION).expect("goal register");
        write_value(&mut bus, ServoId(1), model, goal, c - 100).expect("write goal");
        bus.transport_mut().advance(Duration::from_secs(2));
        let mut one = [Ticks(0)];
        bus.read_positions(&[ServoId(1)], &mut one)
            .expect("read back");
        assert_eq!(one[0], Ticks(c - 100), "{}", model.name);
        let log = bus.transport_mut().bus().goals();
        assert_eq!(log.len(), 4, "{}", model.name);
        assert!(log.windows(2).all(|w| w[0].time <= w[1].time));
        // A bus that plays for hours keeps no log, and still moves its servos.
        bus.transport_mut().bus_mut().set_goal_log(false);
        write_value(&mut bus, ServoId(1), model, goal, c + 100).expect("write goal");
        bus.transport_mut().advance(Duration::from_secs(2));
        bus.read_positions(&[ServoId(1)], &mut one)
            .expect("read back");
        assert_eq!(one[0], Ticks(c + 100), "{}", model.name);
        assert!(bus.transport_mut().bus().goals().is_empty());
    }
}

#[test]
fn fast_sync_read_matches_sync_read() {
    let mut bus = bus_with(&XM430_W350, &[1, 2, 3, 4], ReadMode::FastSync);
    let servos = ids(&[1, 2, 3, 4]);
    for &id in &servos {
        bus.ping(id).expect("ping");
    }
    bus.set_torque(&servos, true).expect("torque");
    let goals: Vec<Goal> = servos
        .iter()
        .map(|&id| Goal {
            id,
            position: Ticks(1000 + 300 * i32::from(id.0)),
        })
        .collect();
    bus.write_goals(&goals).expect("goals");
    bus.transport_mut().advance(Duration::from_secs(3));
    let mut fast = vec![Ticks(0); 4];
    bus.read_positions(&servos, &mut fast)
        .expect("fast sync read");
    let mut raw = vec![0u8; 16];
    bus.sync_read(132, 4, &servos, &mut raw, false)
        .expect("sync read");
    let slow: Vec<Ticks> = raw
        .chunks(4)
        .map(|c| Ticks(i32::from_le_bytes([c[0], c[1], c[2], c[3]])))
        .collect();
    assert_eq!(fast, slow);
    assert_eq!(fast, goals.iter().map(|g| g.position).collect::<Vec<_>>());
}

/// Send raw instruction bytes to a simulated Protocol 2.0 bus and decode every reply.
fn raw_p2(sim: &mut SimBus, packet: InstructionPacket<'_>) -> Vec<(u8, u8, Vec<u8>)> {
    let mut out = [0u8; 256];
    let n = packet.encode(&mut out).expect("fits");
    let mut dec = dxl2::Decoder::<1024>::new();
    let mut replies = Vec::new();
    for r in sim.receive(&out[..n], Duration::ZERO) {
        dec.push(&r.bytes);
        while let Some(f) = dec.next_frame() {
            let f = f.expect("simulator sends valid packets");
            let s = StatusPacket::parse(&f).expect("status");
            replies.push((s.id.0, s.error.0, s.data.to_vec()));
        }
    }
    replies
}

#[test]
fn every_protocol2_instruction_is_answered_as_a_servo_would() {
    let mut sim = SimBus::new(Protocol::Dxl2, 1_000_000, false);
    for id in 1..=3 {
        sim.add(ServoId(id), &XM430_W350).expect("fresh");
    }
    let p = |id: u8, instruction| InstructionPacket {
        id: ServoId(id),
        instruction,
    };
    // Broadcast ping: every servo answers, model number and firmware.
    let r = raw_p2(&mut sim, p(0xFE, Instruction::Ping));
    assert_eq!(r.iter().map(|x| x.0).collect::<Vec<_>>(), vec![1, 2, 3]);
    assert_eq!(&r[0].2[..2], &1020u16.to_le_bytes());
    // REG_WRITE holds a goal until ACTION.
    let goal = 3000i32.to_le_bytes();
    raw_p2(
        &mut sim,
        p(
            2,
            Instruction::RegWrite {
                address: 116,
                data: &goal,
            },
        ),
    );
    assert_eq!(
        sim.servo(ServoId(2))
            .expect("servo")
            .get(names::GOAL_POSITION),
        Some(2048)
    );
    raw_p2(&mut sim, p(0xFE, Instruction::Action));
    assert_eq!(
        sim.servo(ServoId(2))
            .expect("servo")
            .get(names::GOAL_POSITION),
        Some(3000)
    );
    // ACTION with nothing registered is an instruction error.
    let r = raw_p2(&mut sim, p(2, Instruction::Action));
    assert_eq!(r[0].1, ErrorKind::Instruction.number());
    // BULK_WRITE then BULK_READ of different registers on different servos.
    let mut bw = vec![1, 65, 0, 1, 0, 1];
    bw.extend_from_slice(&[3, 116, 0, 4, 0]);
    bw.extend_from_slice(&1111i32.to_le_bytes());
    raw_p2(&mut sim, p(0xFE, Instruction::BulkWrite { entries: &bw }));
    let br = [1, 65, 0, 1, 0, 3, 116, 0, 4, 0];
    let r = raw_p2(&mut sim, p(0xFE, Instruction::BulkRead { entries: &br }));
    assert_eq!(
        r,
        vec![(1, 0, vec![1]), (3, 0, 1111i32.to_le_bytes().to_vec())]
    );
    // SYNC_READ skips a missing id; READ outside the table is an access error.
    let r = raw_p2(
        &mut sim,
        p(
            0xFE,
            Instruction::SyncRead {
                address: 7,
                length: 1,
                ids: &[3, 9, 1],
            },
        ),
    );
    assert_eq!(r, vec![(3, 0, vec![3]), (1, 0, vec![1])]);
    let r = raw_p2(
        &mut sim,
        p(
            1,
            Instruction::Read {
                address: 1000,
                length: 4,
            },
        ),
    );
    assert_eq!(r[0].1, ErrorKind::Access.number());
    // EEPROM is locked while torque is on.
    raw_p2(
        &mut sim,
        p(
            1,
            Instruction::Write {
                address: 64,
                data: &[1],
            },
        ),
    );
    let limit = 4000i32.to_le_bytes();
    let r = raw_p2(
        &mut sim,
        p(
            1,
            Instruction::Write {
                address: 48,
                data: &limit,
            },
        ),
    );
    assert_eq!(r[0].1, ErrorKind::Access.number());
    // REBOOT drops torque; FACTORY_RESET 0x01 keeps the id.
    raw_p2(&mut sim, p(1, Instruction::Reboot));
    assert_eq!(
        sim.servo(ServoId(1))
            .expect("servo")
            .get(names::TORQUE_ENABLE),
        Some(0)
    );
    raw_p2(&mut sim, p(3, Instruction::FactoryReset { mode: 0x01 }));
    assert_eq!(
        sim.servo(ServoId(3))
            .expect("servo")
            .get(names::GOAL_POSITION),
        Some(2048)
    );
    // An unknown instruction is reported, not ignored.
    let mut out = [0u8; 32];
    let n = dxl2::frame::encode(&mut out, 1, 0x7E, &[]).expect("fits");
    let replies = sim.receive(&out[..n], Duration::ZERO);
    assert_eq!(replies.len(), 1);
}

#[test]
fn goals_are_clamped_to_limits_before_they_leave() {
    let mut bus = bus_with(&XM430_W350, &[1, 2], ReadMode::Sync);
    bus.ping(ServoId(1)).expect("ping");
    bus.ping(ServoId(2)).expect("ping");
    bus.set_goal_limits(ServoId(1), Ticks(1500), Ticks(2500))
        .expect("limits");
    bus.write_goals(&[
        Goal {
            id: ServoId(1),
            position: Ticks(9000),
        },
        Goal {
            id: ServoId(2),
            position: Ticks(-50),
        },
    ])
    .expect("goals");
    let log = bus.transport_mut().bus().goals().to_vec();
    assert_eq!(
        log.iter().map(|g| g.goal).collect::<Vec<_>>(),
        vec![Ticks(2500), Ticks(0)]
    );
    assert!(log.iter().all(|g| g.accepted));
    assert_eq!(bus.stats().clamped_goals, 2);
}

#[test]
fn a_goal_outside_the_servo_limits_is_refused_with_its_error_named() {
    for model in [&XM430_W350, &AX_12A, &STS3215] {
        let mut bus = bus_with(model, &[1], ReadMode::Sync);
        bus.ping(ServoId(1)).expect("ping");
        let lim = resolve(model, names::MAX_POSITION_LIMIT).expect("limit");
        write_value(
            &mut bus,
            ServoId(1),
            model,
            lim,
            model.position.center_tick + 10,
        )
        .expect("set limit");
        let goal = resolve(model, names::GOAL_POSITION).expect("goal");
        let err = write_value(
            &mut bus,
            ServoId(1),
            model,
            goal,
            model.position.center_tick + 11,
        )
        .expect_err("refused");
        let msg = err.to_string();
        assert!(
            msg.contains("limit") || msg.contains("angle"),
            "{}: {msg}",
            model.name
        );
        assert_eq!(
            bus.transport_mut().bus().goals().last().map(|g| g.accepted),
            Some(false)
        );
    }
}

#[test]
fn lost_and_corrupted_replies_are_retried() {
    let mut bus = bus_with(&XM430_W350, &[1], ReadMode::Sync);
    bus.transport_mut()
        .bus_mut()
        .servo_mut(ServoId(1))
        .expect("servo")
        .faults
        .drop_next = 1;
    bus.ping(ServoId(1)).expect("second try answers");
    assert_eq!(bus.stats().retries, 1);
    bus.transport_mut()
        .bus_mut()
        .servo_mut(ServoId(1))
        .expect("servo")
        .faults
        .corrupt_next = 2;
    bus.ping(ServoId(1)).expect("third try answers");
    assert_eq!(bus.stats().retries, 3);
    bus.transport_mut()
        .bus_mut()
        .servo_mut(ServoId(1))
        .expect("servo")
        .faults
        .corrupt_next = 3;
    match bus.ping(ServoId(1)) {
        Err(BusError::Corrupt { id, .. }) => assert_eq!(id, ServoId(1)),
        other => panic!("expected a corrupt-reply error, got {other:?}"),
    }
}

#[test]
fn a_vanished_or_slow_servo_times_out_with_its_id() {
    let mut bus = bus_with(&XM430_W350, &[1, 2], ReadMode::Sync);
    bus.ping(ServoId(1)).expect("ping");
    bus.ping(ServoId(2)).expect("ping");
    bus.transport_mut()
        .bus_mut()
        .servo_mut(ServoId(2))
        .expect("servo")
        .faults
        .vanished = true;
    match bus.ping(ServoId(2)) {
        Err(BusError::Timeout { id, .. }) => assert_eq!(id, ServoId(2)),
        other => panic!("expected a timeout, got {other:?}"),
    }
    let mut out = [Ticks(0); 2];
    match bus.read_positions(&ids(&[1, 2]), &mut out) {
        Err(BusError::Timeout { id, .. }) => assert_eq!(id, ServoId(2)),
        other => panic!("expected a timeout on servo 2, got {other:?}"),
    }
    let servo = bus
        .transport_mut()
        .bus_mut()
        .servo_mut(ServoId(2))
        .expect("servo");
    servo.faults.vanished = false;
    servo.faults.delay = Duration::from_millis(200);
    assert!(matches!(
        bus.ping(ServoId(2)),
        Err(BusError::Timeout { .. })
    ));
}

#[test]
fn overload_is_reported_by_name() {
    let mut bus = bus_with(&AX_12A, &[4], ReadMode::Individual);
    bus.transport_mut()
        .bus_mut()
        .servo_mut(ServoId(4))
        .expect("servo")
        .faults
        .overload = true;
    match bus.ping(ServoId(4)) {
        Err(BusError::Servo {
            id,
            error: error @ ServoError::Dxl1(_),
        }) => {
            assert_eq!(id, ServoId(4));
            assert!(error.to_string().contains("overload"), "{error}");
        }
        other => panic!("expected an overload error, got {other:?}"),
    }
    // Protocol 2.0 flags it with the alert bit; hardware_error_status names the cause.
    let mut bus = bus_with(&XM430_W350, &[4], ReadMode::Sync);
    bus.transport_mut()
        .bus_mut()
        .servo_mut(ServoId(4))
        .expect("servo")
        .faults
        .overload = true;
    bus.ping(ServoId(4))
        .expect("alert alone is not a failed instruction");
    assert_eq!(bus.stats().alerts, 1);
    let hw = resolve(&XM430_W350, names::HARDWARE_ERROR_STATUS).expect("register");
    assert_eq!(
        read_value(&mut bus, ServoId(4), &XM430_W350, hw).expect("read"),
        0x20
    );
}

#[test]
fn random_reply_loss_never_panics_and_every_error_is_typed() {
    let mut bus = bus_with(&XM430_W350, &[1, 2, 3], ReadMode::FastSync);
    for id in 1..=3 {
        bus.ping(ServoId(id)).expect("ping");
        let s = bus
            .transport_mut()
            .bus_mut()
            .servo_mut(ServoId(id))
            .expect("servo");
        s.faults.drop_rate = 0.2;
        s.faults.corrupt_rate = 0.2;
    }
    let servos = ids(&[1, 2, 3]);
    let mut out = [Ticks(0); 3];
    let (mut ok, mut failed) = (0, 0);
    for _ in 0..500 {
        match bus.read_positions(&servos, &mut out) {
            Ok(()) => ok += 1,
            Err(BusError::Timeout { .. } | BusError::Corrupt { .. }) => failed += 1,
            Err(e) => panic!("unexpected error kind: {e}"),
        }
    }
    assert!(
        ok > 300,
        "retries should rescue most reads: {ok} ok, {failed} failed"
    );
    assert!(bus.stats().retries > 0);
}

#[test]
fn protocol1_reg_write_action_and_reset() {
    use bridge::dxl1::{self, Instruction as I1, InstructionPacket as P1};
    let mut sim = SimBus::new(Protocol::Dxl1, 1_000_000, false);
    sim.add(ServoId(1), &AX_12A).expect("fresh");
    let send = |sim: &mut SimBus, p: P1<'_>| {
        let mut out = [0u8; 64];
        let n = p.encode(&mut out).expect("fits");
        let mut dec = dxl1::Decoder::<256>::new();
        let mut errors = Vec::new();
        for r in sim.receive(&out[..n], Duration::ZERO) {
            dec.push(&r.bytes);
            while let Some(Ok(f)) = dec.next_frame() {
                errors.push(f.code);
            }
        }
        errors
    };
    let goal = 700u16.to_le_bytes();
    assert_eq!(
        send(
            &mut sim,
            P1 {
                id: ServoId(1),
                instruction: I1::RegWrite {
                    address: 30,
                    data: &goal
                }
            }
        ),
        vec![0]
    );
    assert_eq!(
        sim.servo(ServoId(1))
            .expect("servo")
            .get(names::GOAL_POSITION),
        Some(512)
    );
    assert_eq!(
        send(
            &mut sim,
            P1 {
                id: ServoId(1),
                instruction: I1::Action
            }
        ),
        vec![0]
    );
    assert_eq!(
        sim.servo(ServoId(1))
            .expect("servo")
            .get(names::GOAL_POSITION),
        Some(700)
    );
    assert_eq!(
        send(
            &mut sim,
            P1 {
                id: ServoId(1),
                instruction: I1::Action
            }
        ),
        vec![bridge::dxl1::StatusBits::INSTRUCTION]
    );
    assert_eq!(
        send(
            &mut sim,
            P1 {
                id: ServoId(1),
                instruction: I1::Reset
            }
        ),
        vec![0]
    );
    assert_eq!(
        sim.servo(ServoId(1))
            .expect("servo")
            .get(names::GOAL_POSITION),
        Some(512)
    );
}
