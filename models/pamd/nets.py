"""The networks: music encoder, EDGE-style denoiser with PMG, MRFC refiner, Pose-NDF prior.

Attention is written with plain matmul/softmax so the exported graphs use only basic ONNX
operators that tract and onnxruntime both run.
"""

import math

import torch
from torch import nn

from .skeleton import FRAME, JOINTS, PARENTS, foot_positions, matrix_to_quat, split_frame

WINDOW = 150
FEATURES = 35


def sinusoid(n: int, d: int) -> torch.Tensor:
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    i = torch.arange(0, d, 2, dtype=torch.float32)[None]
    ang = pos / torch.pow(10000.0, i / d)
    pe = torch.zeros(n, d)
    pe[:, 0::2], pe[:, 1::2] = torch.sin(ang), torch.cos(ang)
    return pe


def timestep_embedding(t: torch.Tensor, d: int) -> torch.Tensor:
    """Float timesteps (B,) -> (B, d) sinusoidal embedding."""
    half = d // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32, device=t.device) / half)
    a = t[:, None].float() * freqs[None]
    return torch.cat([torch.sin(a), torch.cos(a)], dim=-1)


# Attention logits are clamped to this magnitude in the export form, where exp runs without
# the per-row max: exp(60) summed over any window stays finite in f32 and exp(-60) is normal.
LOGIT_CAP = 60.0


class Attention(nn.Module):
    """Multi-head attention of x over mem.

    `export_form` (set by the exporter) writes softmax(s) v as (exp(s) v) / sum(exp(s)): the
    same value wherever |s| <= LOGIT_CAP, without the per-row max and scale that tract runs row
    by row and slowly. (The sum as a column of ones beside v, one product, was slower: tract
    splits that product in two and packs exp(s) for each.)
    """

    export_form = False

    def __init__(self, d: int, heads: int):
        super().__init__()
        self.h, self.dk = heads, d // heads
        # Subtract each row's max before exp in the export form too: for the music encoder,
        # which runs once a window and sees whatever features a song has (its logits passed
        # LOGIT_CAP on features five times the training range).
        self.row_max = False
        self.q, self.k, self.v, self.o = (nn.Linear(d, d) for _ in range(4))

    def forward(self, x, mem):
        return self.attend(x, self.k(mem), self.v(mem))

    def attend(self, x, keys, values):
        """Attention of x over already projected keys and values (b, m, d)."""
        b, n, d = x.shape
        m = keys.shape[1]
        q = self.q(x).reshape(b, n, self.h, self.dk).transpose(1, 2)
        k = keys.reshape(b, m, self.h, self.dk).transpose(1, 2)
        v = values.reshape(b, m, self.h, self.dk).transpose(1, 2)
        s = q @ k.transpose(-1, -2) * (1.0 / math.sqrt(self.dk))
        if self.export_form and self.row_max:
            e = torch.exp(s - s.amax(-1, keepdim=True))
            out = (e @ v) / e.sum(-1, keepdim=True)
        elif self.export_form:
            e = torch.exp(torch.clamp(s, -LOGIT_CAP, LOGIT_CAP))
            out = (e @ v) / e.sum(-1, keepdim=True)
        else:
            out = torch.softmax(s, dim=-1) @ v
        return self.o(out.transpose(1, 2).reshape(b, n, d))


class Block(nn.Module):
    """Pre-norm block: self-attention, optional cross-attention, feed-forward; FiLM from t."""

    def __init__(self, d, heads, ff, cross=True, film=False):
        super().__init__()
        self.n1, self.sa = nn.LayerNorm(d), Attention(d, heads)
        self.cross = cross
        if cross:
            self.n2, self.ca = nn.LayerNorm(d), Attention(d, heads)
        self.n3 = nn.LayerNorm(d)
        self.ff = nn.Sequential(nn.Linear(d, ff), nn.GELU(), nn.Linear(ff, d))
        self.film = nn.Linear(d, 2 * d) if film else None

    def forward(self, x, mem=None, temb=None):
        """`mem`: the cross-attention memory tokens, or their (keys, values) projected already."""
        h = self.n1(x)
        x = x + self.sa(h, h)
        if self.cross:
            h = self.n2(x)
            x = x + (self.ca.attend(h, *mem) if isinstance(mem, tuple) else self.ca(h, mem))
        h = self.n3(x)
        if self.film is not None:
            scale, shift = self.film(temb)[:, None].chunk(2, dim=-1)
            h = h * (1 + scale) + shift
        return x + self.ff(h)


class MusicEncoder(nn.Module):
    """Normalised features (B, 150, 35) -> memory tokens (B, 150, d); once per window."""

    def __init__(self, cfg):
        super().__init__()
        d = cfg.d_model
        self.inp = nn.Linear(FEATURES, d)
        self.register_buffer("pe", sinusoid(WINDOW, d), persistent=False)
        self.blocks = nn.ModuleList(Block(d, cfg.heads, cfg.ff, cross=False) for _ in range(cfg.music_layers))
        self.norm = nn.LayerNorm(d)
        for a in self.modules():
            if isinstance(a, Attention):
                a.row_max = True

    def forward(self, f):
        x = self.inp(f) + self.pe
        for b in self.blocks:
            x = b(x)
        return self.norm(x)


class Denoiser(nn.Module):
    """x_t (B,150,151), t (B,), memory (B,150,d), standing pose (B,151) -> x0 (B,150,151).

    Conditioning tokens: the music memory, two timestep tokens and one standing-pose token
    (PMG). With `drop` set the music memory is replaced by a learned null memory. With
    `known_frames`, `known` (B,150,1) marks the frames of x given clean, not noisy: a learned
    embedding, drawn at the scale of the positional code so the mark is seen from the first
    step, is added to them (a window with no known frame runs as without it).
    """

    def __init__(self, cfg):
        super().__init__()
        d = cfg.d_model
        self.d = d
        self.pose_token = cfg.pose_token
        self.inp = nn.Linear(FRAME, d)
        self.register_buffer("pe", sinusoid(WINDOW, d), persistent=False)
        self.time = nn.Sequential(nn.Linear(d, 4 * d), nn.SiLU(), nn.Linear(4 * d, d))
        self.time_tokens = nn.Linear(d, 2 * d)
        self.stand = nn.Sequential(nn.Linear(FRAME, d), nn.SiLU(), nn.Linear(d, d))
        self.null_memory = nn.Parameter(torch.randn(1, WINDOW, d) * 0.02)
        self.blocks = nn.ModuleList(Block(d, cfg.heads, cfg.ff, film=True) for _ in range(cfg.layers))
        self.norm = nn.LayerNorm(d)
        self.out = nn.Linear(d, FRAME)
        self.known = nn.Parameter(torch.randn(d) * 0.5) if cfg.known_frames else None

    def forward(self, x, t, memory, standing, drop=None, known=None):
        if drop is not None:
            keep = (~drop).float()[:, None, None]
            memory = memory * keep + self.null_memory * (1 - keep)
        return self.forward_kv(x, t, self.memory_kv(memory), standing, known)

    def memory_kv(self, memory):
        """Every block's cross-attention keys and values of the music tokens, (B, 150, 2 L d):
        [k_0 | v_0 | k_1 | v_1 | ...]. Fixed for a window, so the runtime computes them once
        (in the music encoder graph) instead of at every denoising step."""
        return torch.cat([p(memory) for blk in self.blocks for p in (blk.ca.k, blk.ca.v)], dim=-1)

    def forward_kv(self, x, t, memory_kv, standing, known=None):
        """The denoiser over the music tokens' keys and values (`memory_kv`); the timestep and
        standing-pose tokens are projected here and attended after them."""
        b = x.shape[0]
        temb = self.time(timestep_embedding(t, self.d))
        extra = self.time_tokens(temb).reshape(b, 2, self.d)
        if self.pose_token:
            extra = torch.cat([extra, self.stand(standing)[:, None]], dim=1)
        h = self.inp(x) + self.pe
        if self.known is not None and known is not None:
            h = h + known * self.known
        for i, blk in enumerate(self.blocks):
            k, v = memory_kv[..., 2 * i * self.d:(2 * i + 1) * self.d], memory_kv[..., (2 * i + 1) * self.d:(2 * i + 2) * self.d]
            kv = (torch.cat([k, blk.ca.k(extra)], dim=1), torch.cat([v, blk.ca.v(extra)], dim=1))
            h = blk(h, kv, temb)
        return self.out(self.norm(h))

    def guided_kv(self, x, t, memory_kv, standing, w, known=None):
        """Guidance over `memory_kv`; the null memory's keys and values are constants of the graph."""
        b = x.shape[0]
        null = self.memory_kv(self.null_memory).expand(b, -1, -1)
        out = self.forward_kv(torch.cat([x, x]), torch.cat([t, t]), torch.cat([memory_kv, null]),
                              torch.cat([standing, standing]),
                              None if known is None else torch.cat([known, known]))
        cond, unc = out[:b], out[b:]
        return unc + w.reshape(-1, 1, 1) * (cond - unc)

    def guided(self, x, t, memory, standing, w, known=None):
        """Classifier-free guidance over a batch of two: uncond + w (cond - uncond)."""
        return self.guided_kv(x, t, self.memory_kv(memory), standing, w, known)


class Normaliser(nn.Module):
    """Per-dimension min-max to [-1, 1] of the 151 floats, baked into graphs that need metres."""

    def __init__(self, x_min, x_max):
        super().__init__()
        x_min = torch.as_tensor(x_min, dtype=torch.float32)
        x_max = torch.as_tensor(x_max, dtype=torch.float32)
        self.register_buffer("lo", x_min)
        self.register_buffer("span", torch.clamp(x_max - x_min, min=1e-6))

    def norm(self, x):
        return 2 * (x - self.lo) / self.span - 1

    def denorm(self, x):
        return (x + 1) * 0.5 * self.span + self.lo


# Contact scores from FK: a foot joint counts as on the ground when it is low on the up
# axis (z) and slow. Thresholds: EDGE's 0.01 m a frame at 30 fps, and 5 cm of height above
# the window's lowest foot joint.
CONTACT_SPEED = 0.01
CONTACT_HEIGHT = 0.05


def foot_features(x_metric: torch.Tensor) -> torch.Tensor:
    """Denormalised frames (B,150,151) -> (B,150,32): foot positions, velocities, labels, scores."""
    _, root, rot = split_frame(x_metric)
    pos = foot_positions(root, rot)  # (B, N, 4, 3)
    vel = torch.cat([torch.zeros_like(pos[:, :1]), pos[:, 1:] - pos[:, :-1]], dim=1)
    height = pos[..., 2] - pos[..., 2].amin(dim=(1, 2), keepdim=True)
    speed = torch.sqrt((vel ** 2).sum(-1) + 1e-12)
    score = torch.sigmoid((CONTACT_HEIGHT - height) / 0.01) * torch.sigmoid((CONTACT_SPEED - speed) / 0.0025)
    rel = pos - x_metric[:, :, None, 4:7] * torch.tensor([1.0, 1.0, 0.0], device=x_metric.device)
    b, n = x_metric.shape[:2]
    return torch.cat([rel.reshape(b, n, 12), (vel * 30.0).reshape(b, n, 12), x_metric[..., :4], score], dim=-1)


class Refiner(nn.Module):
    """MRFC: motion tokens cross-attend to foot-contact tokens from FK; residual correction."""

    def __init__(self, cfg, normaliser: Normaliser):
        super().__init__()
        d = cfg.d_model
        self.normaliser = normaliser
        self.motion = nn.Linear(FRAME, d)
        self.foot = nn.Linear(32, d)
        self.register_buffer("pe", sinusoid(WINDOW, d), persistent=False)
        self.nq, self.nk = nn.LayerNorm(d), nn.LayerNorm(d)
        self.ca = Attention(d, cfg.heads)
        self.n2 = nn.LayerNorm(d)
        self.ff = nn.Sequential(nn.Linear(d, cfg.ff), nn.GELU(), nn.Linear(cfg.ff, d))
        self.out = nn.Linear(d, FRAME)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, x):
        """Normalised x0 (B,150,151) -> refined normalised x0 (B,150,151)."""
        feet = foot_features(self.normaliser.denorm(x))
        q = self.motion(x) + self.pe
        k = self.foot(feet) + self.pe
        h = q + self.ca(self.nq(q), self.nk(k))
        h = h + self.ff(self.n2(h))
        return x + self.out(h)


# Pose-NDF over the local joint rotations 1..23 (joint 0 is the world orientation).
NDF_JOINTS = JOINTS - 1


class PoseNDF(nn.Module):
    """Unit quaternions (N, 23, 4) -> unsigned distance to the pose manifold (N, 1).

    Each joint's encoder sees its quaternion and its parent's code, in kinematic order;
    the decoder maps all codes to a non-negative distance.
    """

    def __init__(self, cfg):
        super().__init__()
        k = cfg.ndf_joint_dim
        self.k = k
        self.enc = nn.ModuleList(
            nn.Sequential(nn.Linear(4 + (k if PARENTS[j] > 0 else 0), 64), nn.ReLU(), nn.Linear(64, k))
            for j in range(1, JOINTS))
        h = cfg.ndf_hidden
        self.dec = nn.Sequential(nn.Linear(NDF_JOINTS * k, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(),
                                 nn.Linear(h, h), nn.ReLU(), nn.Linear(h, 1), nn.Softplus())

    def forward(self, q):
        codes = [None] * JOINTS
        for j in range(1, JOINTS):
            p = PARENTS[j]
            inp = q[:, j - 1] if p == 0 else torch.cat([q[:, j - 1], codes[p]], dim=-1)
            codes[j] = self.enc[j - 1](inp)
        return self.dec(torch.cat(codes[1:], dim=-1))


def frame_quats(x_metric: torch.Tensor) -> torch.Tensor:
    """Frames (..., 151) -> local quaternions of joints 1..23, (..., 23, 4), w >= 0."""
    _, _, rot = split_frame(x_metric)
    return matrix_to_quat(rot[..., 1:, :, :])
