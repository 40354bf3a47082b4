"""Cosine noise schedule (Nichol and Dhariwal), x0-prediction training, DDIM sampling."""

import math

import numpy as np
import torch


def alphas_cumprod(T: int = 1000, s: float = 0.008) -> np.ndarray:
    """Cosine schedule: betas from f(t) = cos(((t/T)+s)/(1+s) pi/2)^2, clipped at 0.999."""
    f = lambda t: math.cos((t / T + s) / (1 + s) * math.pi / 2) ** 2
    betas = np.array([min(1 - f(i + 1) / f(i), 0.999) for i in range(T)], dtype=np.float64)
    return np.cumprod(1.0 - betas)


def q_sample(x0, t, noise, ac: torch.Tensor):
    a = ac[t].float()[:, None, None]
    return a.sqrt() * x0 + (1 - a).sqrt() * noise


def ddim_timesteps(T: int, steps: int) -> list:
    """Evenly spaced integer timesteps from T-1 down to 0, `steps` of them."""
    return [int(round(v)) for v in np.linspace(T - 1, 0, steps)]


def ddim_update(x_t, x0, t: int, t_prev: int, ac: np.ndarray):
    """One deterministic DDIM step (eta = 0) from x_t to x_{t_prev} given the predicted x0."""
    a_t = float(ac[t])
    a_p = float(ac[t_prev]) if t_prev >= 0 else 1.0
    eps = (x_t - math.sqrt(a_t) * x0) / math.sqrt(1 - a_t)
    return math.sqrt(a_p) * x0 + math.sqrt(1 - a_p) * eps


@torch.no_grad()
def sample(denoiser, refiner, memory, standing, noise, steps: int, w: float, ac: np.ndarray,
           known=None, mask=None):
    """Full window: DDIM with guidance from `noise`, x0 clamped to [-1, 1], then MRFC.

    Inpainting, as the runtime's live windows: where `mask` (B,150,1) is 1, `x` is replaced by
    `known` at every step, given clean with the mask to a denoiser that takes one
    (`known_frames`), else noised to the step's level."""
    ts = ddim_timesteps(len(ac), steps)
    x = noise
    wt = torch.full((x.shape[0],), w)
    clean = mask is not None and denoiser.known is not None
    gen = torch.Generator().manual_seed(0x1a2b3c4d)

    def constrain(x, level):
        if mask is None:
            return x
        a = float(ac[level]) if level >= 0 else 1.0
        given = known if clean else math.sqrt(a) * known + math.sqrt(1 - a) * torch.randn(known.shape, generator=gen)
        return torch.where(mask > 0, given, x)

    if clean:
        x = constrain(x, -1)
    for i, t in enumerate(ts):
        tt = torch.full((x.shape[0],), float(t))
        x0 = denoiser.guided(x, tt, memory, standing, wt, mask if clean else None).clamp(-1, 1)
        t_prev = ts[i + 1] if i + 1 < len(ts) else -1
        x = ddim_update(x, x0, t, t_prev, ac)
        if t_prev >= 0:
            x = constrain(x, t_prev)
    return refiner(x) if refiner is not None else x
