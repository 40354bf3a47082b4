"""Export a checkpoint to split ONNX graphs, the schedule, normalisation and the manifest.

    python -m pamd.export --config small [--ckpt models/cache/ckpt/small_best.pt] [--out models/small]
"""

import argparse
from pathlib import Path

import numpy as np
import torch
from torch import nn

from . import data
from .configs import CONFIGS
from .diffusion import alphas_cumprod
from .nets import FEATURES, NDF_JOINTS, WINDOW, Attention
from .skeleton import FRAME
from .train import CKPT, Models, standing_frames

OPSET = 17
FEATURE_LAYOUT = [("onset_envelope", 1), ("mfcc", 20), ("chroma_cens", 12), ("onset_peak", 1), ("beat", 1)]


class MusicGraph(nn.Module):
    def __init__(self, m):
        super().__init__()
        self.m = m

    def forward(self, features):
        return self.m.denoiser.memory_kv(self.m.music(self.m.norm_features(features)))


def keep_input(x_t, standing, denoiser):
    """`x_t`, made to depend on `standing` by a zero term when the denoiser has no standing-pose
    token (the PMG ablation): the exporter drops unused inputs, and the runtime feeds every
    step graph the same ones."""
    if denoiser.pose_token:
        return x_t
    return x_t + 0.0 * standing[:, None, :]


class StepGraph(nn.Module):
    def __init__(self, m):
        super().__init__()
        self.m = m

    def forward(self, x_t, t, memory, standing, guidance, known=None):
        x_t = keep_input(x_t, standing, self.m.denoiser)
        return self.m.denoiser.guided_kv(x_t, t, memory, standing, guidance, known)


class CondStepGraph(nn.Module):
    """The conditioned pass alone: the step at guidance weight 1, at half the guided cost."""

    def __init__(self, m):
        super().__init__()
        self.m = m

    def forward(self, x_t, t, memory, standing, known=None):
        x_t = keep_input(x_t, standing, self.m.denoiser)
        return self.m.denoiser.forward_kv(x_t, t, memory, standing, known)


class RefinerGraph(nn.Module):
    def __init__(self, m):
        super().__init__()
        self.m = m

    def forward(self, x0):
        return self.m.refiner(x0)


class PriorGraph(nn.Module):
    def __init__(self, m):
        super().__init__()
        self.m = m

    def forward(self, quats):
        return self.m.ndf(quats)


def load(cfg, ckpt: Path):
    """The checkpoint's models (the weights' average where it has one), its training state, and
    `cfg` with the run's `--set` overrides applied (an ablation's `pose_token`, say)."""
    ck = torch.load(ckpt, map_location="cpu", weights_only=False)
    cfg = cfg.overridden(ck["state"].get("overrides", {}))
    # The moving average of the weights where the checkpoint has one (validation used it).
    sd = ck.get("ema") or ck["models"]
    m = Models(cfg, sd["normaliser.lo"].numpy(), (sd["normaliser.lo"] + sd["normaliser.span"]).numpy(),
               sd["f_lo"].numpy(), (sd["f_lo"] + sd["f_span"]).numpy())
    m.load_state_dict(sd)
    m.eval()
    return m, ck["state"], cfg


def example_inputs(cfg, m, height, seed=0):
    g = torch.Generator().manual_seed(seed)
    stand = m.normaliser.norm(torch.from_numpy(standing_frames(np.tile(default_first(), (1, 1)), height)))
    return {
        "features": torch.randn(1, WINDOW, FEATURES, generator=g) * 5,
        "x_t": torch.randn(1, WINDOW, FRAME, generator=g),
        "t": torch.tensor([500.0]),
        "memory": torch.randn(1, WINDOW, memory_width(cfg), generator=g),
        "standing": stand,
        "guidance": torch.tensor([cfg.guidance]),
        "x0": torch.rand(1, WINDOW, FRAME, generator=g) * 2 - 1,
        "quats": torch.nn.functional.normalize(torch.randn(8, NDF_JOINTS, 4, generator=g), dim=-1),
        "known": (torch.arange(WINDOW) < WINDOW // 2).float()[None, :, None],
    }


def memory_width(cfg):
    """Floats a frame of music memory: every denoiser block's cross-attention keys and values."""
    return 2 * cfg.layers * cfg.d_model


def default_first():
    """A frame whose root faces the rest heading (-y): the default standing pose's source."""
    from .train import RX90, rot6d_np
    f = np.zeros((1, FRAME), dtype=np.float32)
    f[0, 7:13] = rot6d_np(RX90)
    return f


GRAPHS = {
    "music_encoder": (MusicGraph, ["features"], ["memory"], None),
    "denoiser_step": (StepGraph, ["x_t", "t", "memory", "standing", "guidance"], ["x0"], None),
    "denoiser_step_cond": (CondStepGraph, ["x_t", "t", "memory", "standing"], ["x0"], None),
    "refiner": (RefinerGraph, ["x0"], ["refined"], None),
    "pose_prior": (PriorGraph, ["quats"], ["distance"], {"quats": {0: "n"}, "distance": {0: "n"}}),
}


def graph_inputs(cfg, name: str, ins: list) -> list:
    """A graph's inputs for `cfg`: the step graphs take the known-frame mask last when the
    denoiser has one."""
    return ins + ["known"] if cfg.known_frames and name.startswith("denoiser_step") else ins


def export_all(cfg, m, state, out: Path):
    out.mkdir(parents=True, exist_ok=True)
    ex = example_inputs(cfg, m, state["height"])
    Attention.export_form = True
    try:
        for name, (cls, ins, outs, dyn) in GRAPHS.items():
            ins = graph_inputs(cfg, name, ins)
            g = cls(m).eval()
            torch.onnx.export(g, tuple(ex[i] for i in ins), str(out / f"{name}.onnx"), input_names=ins,
                              output_names=outs, opset_version=OPSET, dynamic_axes=dyn,
                              do_constant_folding=True)
    finally:
        Attention.export_form = False
    ac = alphas_cumprod(cfg.T).astype(np.float32)
    np.save(out / "alphas_cumprod.npy", ac)
    lo = m.normaliser.lo.numpy()
    hi = (m.normaliser.lo + m.normaliser.span).numpy()
    np.save(out / "motion_min.npy", lo)
    np.save(out / "motion_max.npy", hi)
    np.save(out / "features_min.npy", m.f_lo.numpy())
    np.save(out / "features_max.npy", (m.f_lo + m.f_span).numpy())
    stand_metric = standing_frames(default_first(), state["height"])[0]
    np.save(out / "standing_pose.npy", stand_metric)
    write_manifest(cfg, state, out)


def arr(v):
    return "[" + ", ".join(f"{float(x):.9g}" for x in v) + "]"


def write_manifest(cfg, state, out: Path):
    d = cfg.d_model
    mw = memory_width(cfg)
    known = ""
    if cfg.known_frames:
        known = (f'  {{ name = "known", shape = [1, {WINDOW}, 1], note = "1 where x_t holds a frame '
                 f'given clean (inpainting), else 0" }},\n')
    feat_layout = "\n".join(f'  {{ name = "{n}", width = {w} }},' for n, w in FEATURE_LAYOUT)
    text = f'''# PAMD model manifest: what the runtime needs to run the ONNX graphs in this folder.
# Shapes: fixed integers, or a name for a dynamic axis. Tensors are float32.
format = 1
config = "{cfg.name}"
fps = 30
window = {WINDOW}
frame = {FRAME}
frame_layout = "contact(4: l_ankle, r_ankle, l_toe, r_toe) | root translation(3, metres, z-up) | 24 x rot6d(6: first two rows of the local rotation matrix, row-major)"
# Each window's root x and y are relative to its first frame (frame 0 has root x = y = 0);
# z is absolute height. The runtime adds the previous window's offset back.
root_xy = "relative_to_window_start"
trained_steps = {state["step"]}

[features]
width = 35
source = "pamd features (EDGE baseline: 15360 Hz, hop 512, 30 frames a second)"
layout = [
{feat_layout}
]
# music_encoder.onnx takes raw `pamd features` and applies this normalisation itself.
normalisation = "minmax_to_pm1_inside_graph"
min_file = "features_min.npy"
max_file = "features_max.npy"

[normalisation]
# Per-dimension min-max to [-1, 1] of the 151 floats, fitted on the training split:
# norm = 2 (x - min) / (max - min) - 1; denorm = (norm + 1) (max - min) / 2 + min.
# denoiser_step, refiner take and give normalised frames; the runtime denormalises the output.
kind = "minmax_pm1"
min_file = "motion_min.npy"
max_file = "motion_max.npy"

[schedule]
kind = "cosine"
T = {cfg.T}
prediction = "x0"
alphas_cumprod_file = "alphas_cumprod.npy"
sampler = "ddim"
eta = 0.0
# DDIM timesteps: round(linspace(T - 1, 0, steps)); at each, x0 = clamp(denoiser_step(...), -1, 1),
# eps = (x_t - sqrt(a_t) x0) / sqrt(1 - a_t), x_prev = sqrt(a_prev) x0 + sqrt(1 - a_prev) eps,
# with a_prev = 1 after the last step. Then refiner(x0) once. Initial x_T ~ N(0, 1).
x0_clamp = [-1.0, 1.0]

[defaults]
steps = {cfg.default_steps}
guidance = {cfg.guidance}
# Standing pose (PMG token), metric 151 floats: contacts 1, root (0, 0, height), identity
# local joints, joint 0 = yaw about z times the y-up to z-up turn; zero yaw faces -y.
# Normalise it before passing it as `standing`. Training used the window's first-frame heading.
standing_pose_file = "standing_pose.npy"
standing_height_m = {state["height"]:.6f}

[model]
d_model = {d}
layers = {cfg.layers}
heads = {cfg.heads}
ff = {cfg.ff}
music_layers = {cfg.music_layers}

[graphs.music_encoder]
file = "music_encoder.onnx"
once_per = "window"
inputs = [ {{ name = "features", shape = [1, {WINDOW}, 35], note = "raw pamd features" }} ]
# memory: the music tokens' cross-attention keys and values for every denoiser block,
# [k_0 | v_0 | k_1 | v_1 | ...], {cfg.layers} blocks x 2 x d_model; once a window, not a step.
outputs = [ {{ name = "memory", shape = [1, {WINDOW}, {mw}] }} ]

[graphs.denoiser_step]
file = "denoiser_step.onnx"
once_per = "denoising step"
# Runs a batch of two inside (conditioned, unconditioned with the learned null memory) and
# returns uncond + guidance (cond - uncond).
inputs = [
  {{ name = "x_t", shape = [1, {WINDOW}, {FRAME}], note = "normalised noisy window" }},
  {{ name = "t", shape = [1], note = "timestep in [0, T), as float32" }},
  {{ name = "memory", shape = [1, {WINDOW}, {mw}], note = "music_encoder output" }},
  {{ name = "standing", shape = [1, {FRAME}], note = "normalised standing pose (PMG)" }},
  {{ name = "guidance", shape = [1], note = "classifier-free guidance weight w" }},
{known}]
outputs = [ {{ name = "x0", shape = [1, {WINDOW}, {FRAME}], note = "normalised, unclamped" }} ]

[graphs.denoiser_step_cond]
file = "denoiser_step_cond.onnx"
once_per = "denoising step at guidance 1"
# The conditioned pass alone (no batch of two): what denoiser_step gives at guidance = 1,
# at half its cost. The runtime uses it whenever the weight is 1.
inputs = [
  {{ name = "x_t", shape = [1, {WINDOW}, {FRAME}], note = "normalised noisy window" }},
  {{ name = "t", shape = [1], note = "timestep in [0, T), as float32" }},
  {{ name = "memory", shape = [1, {WINDOW}, {mw}], note = "music_encoder output" }},
  {{ name = "standing", shape = [1, {FRAME}], note = "normalised standing pose (PMG)" }},
{known}]
outputs = [ {{ name = "x0", shape = [1, {WINDOW}, {FRAME}], note = "normalised, unclamped" }} ]

[graphs.refiner]
file = "refiner.onnx"
once_per = "window"
# MRFC: cross-attention of motion tokens to foot positions, velocities, contact labels and
# contact scores (FK, height on z); returns x0 plus a residual correction.
inputs = [ {{ name = "x0", shape = [1, {WINDOW}, {FRAME}], note = "normalised" }} ]
outputs = [ {{ name = "refined", shape = [1, {WINDOW}, {FRAME}], note = "normalised" }} ]

[graphs.pose_prior]
file = "pose_prior.onnx"
once_per = "check"
# Pose-NDF: local rotations of joints 1..23 as unit quaternions (w, x, y, z), w >= 0.
inputs = [ {{ name = "quats", shape = ["n", {NDF_JOINTS}, 4] }} ]
outputs = [ {{ name = "distance", shape = ["n", 1], note = "unsigned, mean geodesic radians" }} ]
'''
    (out / "manifest.toml").write_text(text)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="small")
    ap.add_argument("--ckpt", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    cfg = CONFIGS[a.config]
    ckpt = a.ckpt or CKPT / f"{cfg.name}_best.pt"
    if not ckpt.exists():
        ckpt = CKPT / f"{cfg.name}.pt"
    m, state, cfg = load(cfg, ckpt)
    out = a.out or data.HERE / cfg.name
    export_all(cfg, m, state, out)
    print(f"exported {ckpt} (step {state['step']}) to {out}")


if __name__ == "__main__":
    main()
