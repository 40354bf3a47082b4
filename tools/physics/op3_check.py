#!/usr/bin/env python3
"""Physics check of a pamd servo recording on the ROBOTIS OP3 MuJoCo model.

Takes what the runtime sent to the servos (`pamd play FILE --robot op3 --sim --fast --record
R.npz`), maps each servo's goal onto the model's position actuators through robots/op3.toml
(servo angle = direction * joint angle + zero offset; the servo angle is the MJCF joint angle),
stands the model in the recording's first pose on the floor, lets it settle, then drives the
actuators with the recorded goals at the recorded times (each goal held until the next tick,
as a servo holds its last goal) and reports whether the robot stayed up.

Usage:
  op3_check.py check R.npz [--json] [--plot fig.png] [--frames strip.png]
  op3_check.py report R1.npz R2.npz ...           # table over many recordings
  op3_check.py play-report DANCE1.npz ... --pamd target/release/pamd [--legs stance]
                                                  # record each dance with pamd, then report
  op3_check.py mma-report --pamd target/release/pamd [--keep DIR] [--seconds-of-music 30]
                                                  # render mma grooves, generate a dance for
                                                  # each with the shipped model, play, report

Exit status: 0 when no recording fell, 1 when one did, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]

# Fall thresholds. The OP3's torso origin (body_link) stands about 0.27 m above the floor in
# stance mode and 0.13 m in ROBOTIS's init crouch (the rest pose, where every recording starts
# and ends). Below 0.10 m or tilted past 45 degrees it is lying on the floor or on its way
# there; any robot geom other than a foot touching the floor is a fall too (a hand or knee down).
FALL_HEIGHT_M = 0.10
FALL_TILT_DEG = 45.0
# The model's actuator force range, +-5 N*m. Effort is judged against each servo's datasheet
# stall torque at the robot's supply voltage, from the robot file's [power] table (the
# XM430-W350: 3.8 N*m at the OP3's 11.1 V): peak at most PEAK_SHARE of it, the mean over any
# MEAN_WINDOW_S at most MEAN_SHARE (a servo cannot hold its stall torque for long).
EFFORT_LIMIT_NM = 5.0
PEAK_SHARE = 0.8
MEAN_SHARE = 1.0 / 3.0
MEAN_WINDOW_S = 10.0
# A saturated actuator for longer than this is a servo that cannot follow.
SATURATION_HOLD_S = 0.1
# A weight shift: at least this share of the vertical load on one sole.
SHIFT_SHARE = 0.7
# A foot "should be planted" while it carries at least this share of the body weight.
PLANTED_LOAD_FRACTION = 0.10
SETTLE_S = 1.0
TICKS_PER_REV = 4096
CENTRE_TICK = 2048


class CheckError(Exception):
    """Bad input: a recording, robot file or model that does not fit together."""


def shared_root() -> Path:
    env = os.environ.get("PAMD_SHARED")
    return Path(env) if env else REPO.parent / "shared"


def default_model() -> Path:
    return shared_root() / "data/robots/robotis_op3/scene.xml"


@dataclass
class ServoMap:
    """Per recorded column: MJCF actuator index, direction and zero offset (radians)."""

    names: list[str]
    actuator: np.ndarray
    qpos_adr: np.ndarray
    direction: np.ndarray
    zero_offset: np.ndarray
    stall_nm: np.ndarray

    def servo_rad(self, joint_rad: np.ndarray) -> np.ndarray:
        return self.direction * joint_rad + self.zero_offset


def load_robot(path: Path) -> dict[int, dict]:
    try:
        doc = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise CheckError(f"{path}: cannot read the robot file: {e}") from e
    joints = {}
    stall = doc.get("power", {}).get("stall_torque_nm", {})
    for j in doc.get("joint", []):
        try:
            joints[int(j["id"])] = {
                "name": j["name"],
                "direction": float(j["direction"]),
                "zero_offset_rad": math.radians(float(j["zero_offset_deg"])),
                # The datasheet's stall torque at the robot's supply; the model's own limit
                # where the robot file gives none.
                "stall_nm": float(stall.get(j.get("model"), EFFORT_LIMIT_NM)),
            }
        except KeyError as e:
            raise CheckError(f"{path}: joint {j.get('name', '?')} lacks field {e}") from e
    return joints


def build_map(model, robot: dict[int, dict], ids: np.ndarray) -> ServoMap:
    import mujoco

    names, act, adr, dirs, offs, stall = [], [], [], [], [], []
    for raw in ids:
        sid = int(round(float(raw)))
        if sid not in robot:
            raise CheckError(f"recording has servo id {sid}, which the robot file does not list")
        j = robot[sid]
        a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, j["name"] + "_act")
        if a < 0:
            raise CheckError(f"the model has no actuator {j['name']}_act for servo id {sid}")
        jid = model.actuator_trnid[a, 0]
        names.append(j["name"])
        act.append(a)
        adr.append(model.jnt_qposadr[jid])
        dirs.append(j["direction"])
        offs.append(j["zero_offset_rad"])
        stall.append(j["stall_nm"])
    if len(set(act)) != len(act):
        raise CheckError("two recorded servos map onto the same actuator")
    return ServoMap(
        names, np.array(act), np.array(adr), np.array(dirs), np.array(offs), np.array(stall)
    )


@dataclass
class Recording:
    t: np.ndarray
    phase: np.ndarray
    goal_servo: np.ndarray
    meta: dict
    path: str


def load_recording(path: Path, robot: dict[int, dict], model) -> tuple[Recording, ServoMap]:
    try:
        z = np.load(path)
        t = np.asarray(z["t"], dtype=float)
        phase = np.asarray(z["phase"], dtype=float)
        goal_rad = np.asarray(z["goal_rad"], dtype=float)
        goal_ticks = np.asarray(z["goal_ticks"], dtype=float)
        ids = np.asarray(z["ids"])
        meta = json.loads(bytes(z["meta"]).decode("utf-8"))
    except (OSError, KeyError, ValueError) as e:
        raise CheckError(f"{path}: not a pamd recording: {e}") from e
    if goal_rad.ndim != 2 or goal_rad.shape != (len(t), len(ids)):
        raise CheckError(
            f"{path}: goal_rad has shape {goal_rad.shape}, expected ({len(t)}, {len(ids)})"
        )
    if len(t) < 2:
        raise CheckError(f"{path}: {len(t)} ticks, need at least 2")
    smap = build_map(model, robot, ids)
    if meta.get("joints") and list(meta["joints"]) != smap.names:
        raise CheckError(f"{path}: meta joints {meta['joints']} differ from ids {smap.names}")
    goal_servo = smap.servo_rad(goal_rad)
    # The ticks the servos got are the ground truth; the radians must agree to within a tick.
    from_ticks = (goal_ticks - CENTRE_TICK) * (2 * math.pi / TICKS_PER_REV)
    ok = np.isfinite(goal_servo) & np.isfinite(from_ticks)
    worst = float(np.max(np.abs(goal_servo[ok] - from_ticks[ok]), initial=0.0))
    if worst > 2 * math.pi / TICKS_PER_REV * 1.01:
        raise CheckError(
            f"{path}: goal_rad mapped through robots/op3.toml is {math.degrees(worst):.2f} deg "
            "from goal_ticks; the recording is not for this robot file"
        )
    # A tick the bus could not write holds the previous goal.
    for c in range(goal_servo.shape[1]):
        col = goal_servo[:, c]
        bad = ~np.isfinite(col)
        if bad.all():
            raise CheckError(f"{path}: joint {smap.names[c]} has no finite goal")
        if bad.any():
            idx = np.where(~bad, np.arange(len(col)), 0)
            np.maximum.accumulate(idx, out=idx)
            col[:] = col[idx]
            col[: np.argmax(~bad)] = col[np.argmax(~bad)]
    return Recording(t, phase, goal_servo, meta, str(path)), smap


@dataclass
class Result:
    file: str
    seconds: float
    fell: bool
    fall_time_s: float | None
    fall_reason: str
    min_height_m: float
    max_tilt_deg: float
    max_slip_cm: float
    slip_path_cm: float
    peak_effort_nm: float
    peak_effort_joint: str
    mean_effort_nm: float
    saturated_pct: float
    over_stall_pct: float
    peak_stall_ratio: float
    peak_stall_joint: str
    mean10_stall_ratio: float
    mean10_stall_joint: str
    longest_saturation_s: float
    weight_shift_bars_pct: float | None
    max_load_share: float
    physics: str
    self_collision_s: float
    self_collision_pairs: list[str] = field(default_factory=list)
    rest_collision_pairs: list[str] = field(default_factory=list)
    series: dict | None = None


def body_geoms(model, body_ids: set[int]) -> np.ndarray:
    return np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in body_ids])


def foot_lowest_z(model, data, geoms) -> float:
    """Lowest point of the foot boxes (the soles that collide; the visual meshes do not)."""
    import mujoco

    low = math.inf
    for g in geoms:
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        r = data.geom_xmat[g].reshape(3, 3)
        half = float(np.abs(r[2, :]) @ model.geom_size[g])
        low = min(low, data.geom_xpos[g][2] - half)
    return low


@dataclass
class Physics:
    """A perturbation of the model: what a real robot and floor may differ by."""

    mass_scale: float = 1.0
    friction: float | None = None
    latency_s: float = 0.0

    def label(self) -> str:
        parts = []
        if self.mass_scale != 1.0:
            parts.append(f"mass x{self.mass_scale:g}")
        if self.friction is not None:
            parts.append(f"friction {self.friction:g}")
        if self.latency_s:
            parts.append(f"+{self.latency_s * 1000:g} ms")
        return ", ".join(parts) or "as shipped"


def load_model(model_path: Path, physics: Physics):
    """The MuJoCo model with `physics` applied: every link's mass and inertia scaled, and the
    floor's and soles' sliding friction set (MuJoCo takes the larger of a contact's two)."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(model_path))
    if physics.mass_scale != 1.0:
        model.body_mass[:] *= physics.mass_scale
        model.body_inertia[:] *= physics.mass_scale
    if physics.friction is not None:
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        feet = [
            g
            for side in ("l", "r")
            for g in body_geoms(
                model, {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{side}_ank_roll_link")}
            )
        ]
        for g in [floor, *feet]:
            model.geom_friction[g, 0] = physics.friction
    return model


def simulate(
    rec: Recording,
    smap: ServoMap,
    model_path: Path,
    seconds: float | None = None,
    keep_series: bool = False,
    frames: list | None = None,
    frame_times: list[float] | None = None,
    physics: Physics | None = None,
    bar_s: float | None = None,
) -> Result:
    import mujoco

    physics = physics or Physics()
    model = load_model(model_path, physics)
    data = mujoco.MjData(model)
    dt = model.opt.timestep
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "body_link")
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    feet = {
        side: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{side}_ank_roll_link")
        for side in ("l", "r")
    }
    foot_geoms = {s: set(body_geoms(model, {b}).tolist()) for s, b in feet.items()}
    all_feet = foot_geoms["l"] | foot_geoms["r"]
    weight = float(np.sum(model.body_mass)) * 9.81

    # Stand in the first pose, soles on the floor, and let it settle under the same goals.
    first = rec.goal_servo[0]
    data.qpos[:] = model.qpos0
    data.qpos[smap.qpos_adr] = first
    data.qpos[0:3] = [0.0, 0.0, 0.3]
    data.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    data.qpos[2] -= foot_lowest_z(model, data, sorted(all_feet)) - 0.0005
    data.ctrl[smap.actuator] = first
    mujoco.mj_forward(model, data)
    for _ in range(int(SETTLE_S / dt)):
        mujoco.mj_step(model, data)

    t = rec.t - rec.t[0]
    end = t[-1] + 1.0 / max(rec.meta.get("rate_hz", 100.0), 1.0)
    if seconds is not None:
        end = min(end, seconds)
    steps = int(end / dt)
    act_idx = smap.actuator
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(model.nu)]

    heights = np.empty(steps)
    tilts = np.empty(steps)
    slip = np.zeros((steps, 2))
    anchor: dict[str, np.ndarray | None] = {"l": None, "r": None}
    slip_path = 0.0
    last_xy = {"l": None, "r": None}
    peak = np.zeros(model.nu)
    effort_sum = 0.0
    saturated = 0
    over_stall = 0
    joint_effort = np.zeros((steps, len(act_idx)), dtype=np.float32)
    sat_run = 0
    longest_sat = 0
    load_share = np.full(steps, np.nan)
    self_steps = 0
    pairs: set[str] = set()
    dance_pairs: set[str] = set()
    fell_at = None
    reason = ""
    body_of = model.geom_bodyid
    f6 = np.zeros(6)
    row = 0
    next_frame = 0
    for k in range(steps):
        now = k * dt
        # Extra command latency: each goal reaches the servo that much later.
        while row + 1 < len(t) and t[row + 1] + physics.latency_s <= now + 1e-9:
            row += 1
        data.ctrl[act_idx] = rec.goal_servo[row]
        mujoco.mj_step(model, data)

        force = np.abs(data.actuator_force)
        np.maximum(peak, force, out=peak)
        effort_sum += float(force.mean())
        at_limit = bool(force.max() >= EFFORT_LIMIT_NM * 0.999)
        saturated += at_limit
        sat_run = sat_run + 1 if at_limit else 0
        longest_sat = max(longest_sat, sat_run)
        joint_effort[k] = force[act_idx]
        over_stall += bool(np.any(force[act_idx] > smap.stall_nm))

        h = float(data.xpos[torso][2])
        zaxis = data.xmat[torso].reshape(3, 3)[:, 2]
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(zaxis[2])))))
        heights[k] = h
        tilts[k] = tilt

        load = {"l": 0.0, "r": 0.0}
        touching_self = False
        ground_other = None
        step_pairs: set[str] = set()
        if data.ncon:
            geoms = data.contact.geom[: data.ncon]
            for i, (g1, g2) in enumerate(geoms.tolist()):
                if g1 == floor or g2 == floor:
                    other = g2 if g1 == floor else g1
                    side = "l" if other in foot_geoms["l"] else "r" if other in foot_geoms["r"] else None
                    if side is None:
                        ground_other = other
                        continue
                    mujoco.mj_contactForce(model, data, i, f6)
                    load[side] += abs(f6[0])
                    continue
                touching_self = True
                step_pairs.add(
                    "/".join(
                        sorted(
                            (
                                mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(body_of[g1])),
                                mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(body_of[g2])),
                            )
                        )
                    )
                )
        if touching_self and rec.phase[row] == 1:
            self_steps += 1
            dance_pairs |= step_pairs
        pairs |= step_pairs

        if load["l"] + load["r"] >= 0.5 * weight:
            load_share[k] = load["l"] / (load["l"] + load["r"])
        for j, side in enumerate(("l", "r")):
            xy = data.xpos[feet[side]][:2].copy()
            if load[side] >= PLANTED_LOAD_FRACTION * weight:
                if anchor[side] is None:
                    anchor[side] = xy
                else:
                    slip_path += float(np.linalg.norm(xy - last_xy[side]))
                slip[k, j] = float(np.linalg.norm(xy - anchor[side]))
            else:
                anchor[side] = None
            last_xy[side] = xy

        if fell_at is None:
            if h < FALL_HEIGHT_M:
                fell_at, reason = now, f"torso {h:.3f} m < {FALL_HEIGHT_M} m"
            elif tilt > FALL_TILT_DEG:
                way = (
                    ("forward" if zaxis[0] > 0 else "backward")
                    if abs(zaxis[0]) > abs(zaxis[1])
                    else ("to its left" if zaxis[1] > 0 else "to its right")
                )
                fell_at, reason = now, f"tilt {tilt:.0f} deg > {FALL_TILT_DEG:.0f} deg, {way}"
            elif ground_other is not None:
                b = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(body_of[ground_other]))
                fell_at, reason = now, f"{b} touched the floor"
        if frames is not None and frame_times and next_frame < len(frame_times):
            if now >= frame_times[next_frame]:
                frames.append((now, data.qpos.copy()))
                next_frame += 1
        if fell_at is not None and now > fell_at + 1.0 and frames is None:
            heights, tilts, slip = heights[: k + 1], tilts[: k + 1], slip[: k + 1]
            break
    n = len(heights)
    joint_effort, load_share = joint_effort[:n], load_share[:n]
    ratio_peak = joint_effort.max(axis=0, initial=0.0) / smap.stall_nm
    # The mean effort over every window of MEAN_WINDOW_S (the whole run where shorter).
    win = max(1, min(n, int(round(MEAN_WINDOW_S / dt))))
    csum = np.vstack([np.zeros((1, joint_effort.shape[1])), np.cumsum(joint_effort, axis=0, dtype=float)])
    window_mean = (csum[win:] - csum[:-win]) / win
    ratio_mean = window_mean.max(axis=0, initial=0.0) / smap.stall_nm
    dance_rows = np.searchsorted(t, np.arange(n) * dt - physics.latency_s, side="right") - 1
    dancing = rec.phase[np.clip(dance_rows, 0, len(t) - 1)] == 1
    shift_pct = None
    if bar_s and dancing.any():
        first = int(np.argmax(dancing))
        last = n - int(np.argmax(dancing[::-1]))
        per_bar = max(1, int(round(bar_s / dt)))
        bars = hits = 0
        for b in range(first, last - per_bar + 1, per_bar):
            share = load_share[b : b + per_bar]
            share = share[np.isfinite(share)]
            bars += 1
            hits += bool(share.size and max(share.max(), 1 - share.min()) >= SHIFT_SHARE)
        shift_pct = 100.0 * hits / max(bars, 1)
    finite_share = load_share[dancing & np.isfinite(load_share)]
    max_share = float(np.max(np.maximum(finite_share, 1 - finite_share), initial=0.5))
    worst = int(np.argmax(peak[act_idx]))
    series = None
    if keep_series:
        ts = np.arange(n) * dt
        rows = np.searchsorted(t, ts, side="right") - 1
        series = {
            "t": ts,
            "height": heights,
            "tilt": tilts,
            "slip_l": slip[:n, 0],
            "slip_r": slip[:n, 1],
            "phase": rec.phase[np.clip(rows, 0, len(t) - 1)],
        }
    return Result(
        file=rec.path,
        seconds=n * dt,
        fell=fell_at is not None,
        fall_time_s=fell_at,
        fall_reason=reason,
        min_height_m=float(heights.min()),
        max_tilt_deg=float(tilts.max()),
        max_slip_cm=float(slip[:n].max() * 100),
        slip_path_cm=slip_path * 100,
        peak_effort_nm=float(peak.max()),
        peak_effort_joint=names[int(act_idx[worst])].removesuffix("_act"),
        mean_effort_nm=effort_sum / max(n, 1),
        saturated_pct=100.0 * saturated / max(n, 1),
        over_stall_pct=100.0 * over_stall / max(n, 1),
        peak_stall_ratio=float(ratio_peak.max(initial=0.0)),
        peak_stall_joint=smap.names[int(np.argmax(ratio_peak))],
        mean10_stall_ratio=float(ratio_mean.max(initial=0.0)),
        mean10_stall_joint=smap.names[int(np.argmax(ratio_mean))],
        longest_saturation_s=longest_sat * dt,
        weight_shift_bars_pct=shift_pct,
        max_load_share=max_share,
        physics=physics.label(),
        self_collision_s=self_steps * dt,
        self_collision_pairs=sorted(dance_pairs),
        rest_collision_pairs=sorted(pairs - dance_pairs),
        series=series,
    )


def physics_of(args) -> Physics:
    return Physics(
        mass_scale=args.mass_scale,
        friction=args.friction,
        latency_s=args.latency_ms / 1000.0,
    )


# The perturbations --perturb runs every recording under besides the model as shipped: link
# masses +-10%, floor friction 0.5 and 1.0, 20 ms more command latency.
PERTURBATIONS = [
    Physics(mass_scale=0.9),
    Physics(mass_scale=1.1),
    Physics(friction=0.5),
    Physics(friction=1.0),
    Physics(latency_s=0.020),
]


def check_file(path: Path, args, keep_series=False, physics: Physics | None = None) -> Result:
    import mujoco

    robot = load_robot(Path(args.robot))
    model_path = Path(args.model)
    if not model_path.exists():
        raise CheckError(f"{model_path}: no MuJoCo model there (set --model or PAMD_SHARED)")
    model = mujoco.MjModel.from_xml_path(str(model_path))
    rec, smap = load_recording(path, robot, model)
    bar_s = getattr(args, "bars", {}).get(str(path), args.bar_s)
    return simulate(
        rec,
        smap,
        model_path,
        args.seconds,
        keep_series=keep_series,
        physics=physics or physics_of(args),
        bar_s=bar_s,
    )


HEADER = (
    f"{'file':<28} {'physics':<14} {'s':>6} {'fell':>5} {'at s':>6} {'min h m':>7} {'tilt°':>5} "
    f"{'slip cm':>7} {'peak N·m':>8} {'peak/stall':>10} {'(joint)':<12} {'10s/stall':>9} "
    f"{'(joint)':<12} {'sat s':>5} {'shift%':>6} {'self s':>6}"
)


def row(r: Result) -> str:
    at = f"{r.fall_time_s:6.1f}" if r.fall_time_s is not None else "     -"
    shift = f"{r.weight_shift_bars_pct:6.0f}" if r.weight_shift_bars_pct is not None else "     -"
    return (
        f"{Path(r.file).stem[:28]:<28} {r.physics[:14]:<14} {r.seconds:6.1f} "
        f"{'FELL' if r.fell else 'no':>5} {at} "
        f"{r.min_height_m:7.3f} {r.max_tilt_deg:5.1f} {r.max_slip_cm:7.2f} "
        f"{r.peak_effort_nm:8.2f} {r.peak_stall_ratio:10.2f} {r.peak_stall_joint:<12} "
        f"{r.mean10_stall_ratio:9.2f} {r.mean10_stall_joint:<12} {r.longest_saturation_s:5.2f} "
        f"{shift} {r.self_collision_s:6.2f}"
    )


def print_table(results: list[Result], out=sys.stdout) -> None:
    print(HEADER, file=out)
    for r in results:
        print(row(r), file=out)
    falls = [r for r in results if r.fell]
    print(
        f"{len(results)} recordings, {len(falls)} fell"
        + (
            f" (at {', '.join(f'{Path(r.file).stem} {r.fall_time_s:.1f} s' for r in falls)})"
            if falls
            else ""
        )
        + f"; tilt max {max((r.max_tilt_deg for r in results), default=0):.1f}°"
        + f"; slip max {max((r.max_slip_cm for r in results), default=0):.2f} cm; "
        f"peak effort {max((r.peak_stall_ratio for r in results), default=0):.2f} of stall "
        f"(at most {PEAK_SHARE:.2f}), 10 s mean {max((r.mean10_stall_ratio for r in results), default=0):.2f} "
        f"(at most {MEAN_SHARE:.2f}); saturated at most "
        f"{max((r.longest_saturation_s for r in results), default=0):.2f} s "
        f"(at most {SATURATION_HOLD_S}); self-collision while dancing in "
        f"{sum(r.self_collision_s > 0 for r in results)} recordings",
        file=out,
    )
    shifts = [r.weight_shift_bars_pct for r in results if r.weight_shift_bars_pct is not None]
    if shifts:
        print(
            f"bars with a weight shift (>= {SHIFT_SHARE:.0%} of the load on one sole): "
            f"min {min(shifts):.0f}%, mean {sum(shifts) / len(shifts):.0f}%",
            file=out,
        )


def _check_one(job):
    path, ns, physics = job
    try:
        return check_file(Path(path), ns, physics=physics)
    except CheckError as e:
        return e


def run_many(paths: list[str], args) -> list[Result]:
    from concurrent.futures import ProcessPoolExecutor

    variants = [physics_of(args)] + (PERTURBATIONS if args.perturb else [])
    jobs = [(p, args, v) for p in paths for v in variants]
    if args.jobs > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            out = list(ex.map(_check_one, jobs))
    else:
        out = [_check_one(j) for j in jobs]
    for o in out:
        if isinstance(o, CheckError):
            raise o
    return out


def record(dances: list[str], args, folder: Path, robot: str) -> list[str]:
    """Play each dance with pamd on simulated servos and record what the servos were sent."""
    out = []
    # A folder of their own: a dance and its recording share a stem.
    (folder / "rec").mkdir(parents=True, exist_ok=True)
    for d in dances:
        rec = folder / "rec" / (Path(d).stem + ".npz")
        cmd = [
            args.pamd, "play", d, "--robot", robot, "--sim", "--fast",
            "--record", str(rec), "--force", "--trim-non-finite", "--legs", args.legs,
        ]
        if args.seconds is not None:
            cmd += ["--seconds", str(args.seconds)]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            raise CheckError(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr.strip()}")
        out.append(str(rec))
    return out


# mma grooves from 70 to 180 BPM in ten styles (the beat tracker's set, tests/python/beat_eval.py).
MMA_GROOVES = [
    ("Ballad", 72), ("SoftRock", 84), ("BossaNova", 96), ("8Beat", 108), ("R&B", 116),
    ("Twist", 126), ("Trance", 138), ("Samba", 150), ("Polka", 164), ("Ska", 180),
]
SOUNDFONT = "/usr/share/sounds/sf2/TimGM6mb.sf2"


def _run(cmd: list[str]) -> None:
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise CheckError(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr.strip()[-2000:]}")


def render_groove(style: str, bpm: int, seconds: float, folder: Path) -> Path:
    """Render `seconds` (whole 4/4 bars) of an mma groove to a WAV with fluidsynth."""
    if not Path(SOUNDFONT).exists():
        raise CheckError(f"{SOUNDFONT}: no soundfont (apt install timgm6mb-soundfont)")
    bars = max(1, math.ceil(seconds * bpm / 240.0))
    chords = ["C", "Am", "F", "G"]
    stem = f"mma_{style.replace('&', 'n').lower()}_{bpm}"
    song = folder / f"{stem}.mma"
    # A fixed seed: mma randomises timing and velocity, and the report must be repeatable.
    song.write_text(
        f"RndSeed 7\nTempo {bpm}\nGroove {style}\n"
        + "".join(f"{i + 1} {chords[i % 4]}\n" for i in range(bars))
    )
    mid, wav = song.with_suffix(".mid"), song.with_suffix(".wav")
    _run(["mma", str(song), "-f", str(mid)])
    _run(["fluidsynth", "-ni", "-F", str(wav), "-r", "44100", SOUNDFONT, str(mid)])
    return wav


def mma_dances(args, folder: Path) -> list[str]:
    """Render each groove, generate a dance for it with pamd, and return the dance files."""
    dances = []
    for style, bpm in MMA_GROOVES:
        wav = render_groove(style, bpm, args.seconds_of_music, folder)
        dance = wav.with_suffix(".npz")
        if not (args.reuse and dance.exists()):
            cmd = [args.pamd, "generate", str(wav), "-o", str(dance), "--force", "--seed", str(args.seed)]
            if args.threads:
                cmd += ["--threads", str(args.threads)]
            _run(cmd)
        dances.append(str(dance))
    return dances


def plot(r: Result, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = r.series
    fig, ax = plt.subplots(3, 1, figsize=(11, 7), sharex=True)
    ax[0].plot(s["t"], s["height"], lw=0.8)
    ax[0].axhline(FALL_HEIGHT_M, color="r", ls="--", lw=0.8, label=f"fall below {FALL_HEIGHT_M} m")
    ax[0].set_ylabel("torso height m")
    ax[0].legend(loc="lower left")
    ax[1].plot(s["t"], s["slip_l"] * 100, lw=0.8, label="left foot")
    ax[1].plot(s["t"], s["slip_r"] * 100, lw=0.8, label="right foot")
    ax[1].set_ylabel("slip while planted cm")
    ax[1].legend(loc="upper left")
    ax[2].plot(s["t"], s["tilt"], lw=0.8)
    ax[2].set_ylabel("torso tilt °")
    ax[2].set_xlabel("s since the recording started")
    for a in ax:
        for k, name in ((1, "dance"), (2, "to rest")):
            idx = np.argmax(s["phase"] >= k)
            if s["phase"][idx] >= k:
                a.axvline(s["t"][idx], color="k", lw=0.6, ls=":")
    fig.suptitle(
        f"{Path(r.file).stem} on the MuJoCo OP3: "
        f"{'fell at %.1f s' % r.fall_time_s if r.fell else 'stayed up'}, "
        f"slip max {r.max_slip_cm:.2f} cm, peak effort {r.peak_effort_nm:.2f} N·m"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def frame_strip(path_in: Path, args, out: Path, times: list[float]) -> None:
    """Render the simulated robot at `times` (seconds) into one PNG strip."""
    import mujoco

    robot = load_robot(Path(args.robot))
    model = mujoco.MjModel.from_xml_path(str(args.model))
    rec, smap = load_recording(path_in, robot, model)
    frames: list = []
    simulate(rec, smap, Path(args.model), max(times) + 0.01, frames=frames, frame_times=times)
    data = mujoco.MjData(model)
    w, h = 320, 400
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, w)
    model.vis.global_.offheight = max(model.vis.global_.offheight, h)
    renderer = mujoco.Renderer(model, height=h, width=w)
    cam = mujoco.MjvCamera()
    cam.distance, cam.azimuth, cam.elevation = 0.9, 150.0, -12.0
    images = []
    for now, qpos in frames:
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        cam.lookat[:] = [data.qpos[0], data.qpos[1], 0.18]
        renderer.update_scene(data, camera=cam)
        images.append(renderer.render().copy())
    renderer.close()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, len(images), figsize=(2.2 * len(images), 3.2))
    for a, img, (now, _) in zip(np.atleast_1d(ax), images, frames):
        a.imshow(img)
        a.set_title(f"{now:.1f} s", fontsize=9)
        a.axis("off")
    fig.suptitle(f"{Path(path_in).stem}: simulated OP3 (MuJoCo, offscreen {os.environ.get('MUJOCO_GL', 'default')})")
    fig.tight_layout()
    fig.savefig(out, dpi=100)


def result_json(r: Result) -> dict:
    d = asdict(r)
    d.pop("series")
    return d


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=str(default_model()), help="MuJoCo scene (floor + OP3)")
    ap.add_argument("--robot", default=str(REPO / "robots/op3.toml"), help="robot TOML of the recording")
    ap.add_argument("--seconds", type=float, help="check only the first SECONDS")
    ap.add_argument("--jobs", type=int, default=1, help="recordings checked in parallel")
    ap.add_argument("--json", action="store_true", help="one JSON object per recording on stdout")
    ap.add_argument("--mass-scale", type=float, default=1.0, help="scale every link's mass and inertia")
    ap.add_argument("--friction", type=float, help="floor and sole sliding friction (op3.xml: 1.0 floor)")
    ap.add_argument("--latency-ms", type=float, default=0.0, help="extra command latency, ms")
    ap.add_argument(
        "--perturb", action="store_true",
        help="also check every recording with masses +-10%%, friction 0.5 and 1.0, +20 ms latency",
    )
    ap.add_argument("--bar-s", type=float, help="bar length, s: report the bars with a weight shift")
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("check", help="check one recording")
    c.add_argument("recording")
    c.add_argument("--plot", help="PNG of torso height, foot slip and tilt over time")
    c.add_argument("--frames", help="PNG strip of rendered frames (needs MUJOCO_GL=egl or osmesa)")
    c.add_argument("--frame-times", default="2,6,10,14,18,22", help="seconds for --frames")
    r = sub.add_parser("report", help="table over many recordings")
    r.add_argument("recordings", nargs="+")
    pr = sub.add_parser("play-report", help="record dances with pamd, then report")
    pr.add_argument("dances", nargs="+")
    pr.add_argument("--pamd", default=str(REPO / "target/release/pamd"))
    pr.add_argument("--legs", default="stance", choices=["stance", "balance", "full"])
    pr.add_argument("--keep", help="folder to keep the recordings in")
    mr = sub.add_parser("mma-report", help="render mma grooves, generate, play, report")
    mr.add_argument("--pamd", default=str(REPO / "target/release/pamd"))
    mr.add_argument("--legs", default="stance", choices=["stance", "balance", "full"])
    mr.add_argument("--keep", help="folder to keep grooves, dances and recordings in")
    mr.add_argument("--reuse", action="store_true", help="with --keep: reuse dances generated before")
    mr.add_argument("--seconds-of-music", type=float, default=30.0, help="length of each groove")
    mr.add_argument("--seed", type=int, default=0, help="pamd generate's noise seed")
    mr.add_argument("--threads", type=int, help="pamd generate's inference threads")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "check":
            res = check_file(Path(args.recording), args, keep_series=bool(args.plot))
            if args.plot:
                plot(res, Path(args.plot))
            if args.frames:
                times = [float(x) for x in args.frame_times.split(",")]
                frame_strip(Path(args.recording), args, Path(args.frames), times)
            results = [res]
        elif args.cmd == "report":
            results = run_many(args.recordings, args)
        else:
            # pamd plays the shipped OP3 by name; any other robot file by its path.
            shipped = Path(args.robot).resolve() == (REPO / "robots/op3.toml").resolve()
            with tempfile.TemporaryDirectory() as tmp:
                folder = Path(args.keep) if args.keep else Path(tmp)
                folder.mkdir(parents=True, exist_ok=True)
                dances = mma_dances(args, folder) if args.cmd == "mma-report" else args.dances
                recs = record(dances, args, folder, "op3" if shipped else args.robot)
                # A groove's bars are known from its tempo.
                bars = {
                    r: 240.0 / bpm
                    for r, (_, bpm) in zip(recs, MMA_GROOVES)
                    if args.cmd == "mma-report"
                }
                # --seconds shortened the dances; each recording is checked whole.
                results = run_many(
                    recs, argparse.Namespace(**{**vars(args), "seconds": None, "bars": bars})
                )
    except CheckError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.json:
        for r_ in results:
            print(json.dumps(result_json(r_)))
    else:
        print_table(results)
        for r_ in results:
            if r_.fell:
                print(f"{Path(r_.file).stem}: fell at {r_.fall_time_s:.2f} s: {r_.fall_reason}")
            if r_.self_collision_pairs:
                print(f"{Path(r_.file).stem}: self-collision while dancing: {', '.join(r_.self_collision_pairs)}")
            if r_.rest_collision_pairs:
                print(f"{Path(r_.file).stem}: self-collision in soft start / rest only: {', '.join(r_.rest_collision_pairs)}")
    return 1 if any(r_.fell for r_ in results) else 0


if __name__ == "__main__":
    sys.exit(main())
