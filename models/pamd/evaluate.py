"""Held-out quality: beat alignment (with its chance level), PFC, diversity; generated vs truth.

    python -m pamd.evaluate --config small [--steps 20] [--windows 48] [--truth-only]
    python -m pamd.evaluate --config small --seams [--ckpt CKPT]   # live mode's inpainting gap

BAS as Bailando/PAMD compute it: kinematic beats are local minima of the (Gaussian, sigma 5
frames) smoothed mean joint speed; for each music beat (the beat one-hot of `pamd features`),
exp(-d^2 / (2 sigma^2)) with d the distance in frames to the nearest kinematic beat, sigma = 3,
averaged over music beats. Chance: the same motion scored against another held-out window's
beats (a different song where there is one). PFC as EDGE defines it (x 1e4). Diversity: mean
pairwise distance between windows' root-relative joint positions (metres, mean over joints
and frames).
"""

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from . import data
from .configs import CONFIGS
from .diffusion import alphas_cumprod, sample
from .export import load
from .skeleton import frame_positions
from .nets import frame_quats
from .train import CKPT, quat_dist, standing_frames


def gaussian_smooth(x, sigma):
    r = int(4 * sigma)
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    return np.convolve(np.pad(x, r, mode="edge"), k, mode="valid")


def kinematic_beats(pos):
    speed = np.linalg.norm(pos[1:] - pos[:-1], axis=-1).mean(-1)
    s = gaussian_smooth(speed, 5)
    return np.array([i for i in range(1, len(s) - 1) if s[i] < s[i - 1] and s[i] <= s[i + 1]])


def bas(music_beats, kin):
    if len(music_beats) == 0 or len(kin) == 0:
        return 0.0
    d = np.abs(music_beats[:, None] - kin[None]).min(1)
    return float(np.exp(-(d ** 2) / (2 * 3.0 ** 2)).mean())


def pfc(pos):
    # EDGE's calc_physical_score: z up, the root's upward acceleration clamped at zero, the
    # feet's horizontal (x, y) speed. Its 1/DT factors cancel in the max-normalisation.
    root_v = pos[1:, 0] - pos[:-1, 0]
    root_a = root_v[1:] - root_v[:-1]
    root_a[:, 2] = np.maximum(root_a[:, 2], 0)
    root_a = np.linalg.norm(root_a, axis=-1)
    root_a = root_a / max(root_a.max(), 1e-8)
    fv = np.linalg.norm(pos[2:, [7, 10, 8, 11], :2] - pos[1:-1, [7, 10, 8, 11], :2], axis=-1)
    left, right = fv[:, :2].min(1), fv[:, 2:].min(1)
    return float((left * right * root_a).mean() * 1e4)


def diversity(all_pos):
    rel = [(p - p[:, :1]).reshape(len(p), -1) for p in all_pos]
    n = len(rel)
    ds = [np.linalg.norm(rel[i] - rel[j], axis=-1).mean() / np.sqrt(24)
          for i in range(n) for j in range(i + 1, n)]
    return float(np.mean(ds)) if ds else 0.0


def scores(motions, beats, names):
    pos = [frame_positions(torch.from_numpy(m)).numpy() for m in motions]
    n = len(pos)
    b, c = [], []
    for i in range(n):
        other = next((j for j in list(range(i + 1, n)) + list(range(i)) if names[j] != names[i]), (i + 1) % n)
        kin = kinematic_beats(pos[i])
        b.append(bas(beats[i], kin))
        c.append(bas(beats[other], kin))
    return {"bas": float(np.mean(b)), "bas_chance": float(np.mean(c)),
            "pfc": float(np.mean([pfc(p) for p in pos])), "diversity": diversity(pos)}


def seam_gaps(m, state, d, steps, w, ac, known_frames=75):
    """Live mode's seam: each held-out window's first `known_frames` frames given (the truth),
    the rest inpainted. The gap is between the last given frame and the model's own version
    of it, which the new frames continue: root x, y in cm, and the mean joint rotation angle
    (degrees). The step is from that frame to the first new one, against the truth's step."""
    g = torch.Generator().manual_seed(0)
    k = known_frames
    mask = (torch.arange(150) < k).float()[None, :, None]
    gaps_cm, gaps_deg, steps_cm, truth_cm = [], [], [], []
    with torch.no_grad():
        for i in range(len(d["test_x"])):
            gt = d["test_x"][i:i + 1]
            mem = m.music(m.norm_features(torch.from_numpy(d["test_f"][i:i + 1])))
            st = m.normaliser.norm(torch.from_numpy(standing_frames(gt[:, 0], state["height"])))
            known = m.normaliser.norm(torch.from_numpy(gt)).clamp(-1, 1)
            x = sample(m.denoiser, None, mem, st, torch.randn((1, 150, 151), generator=g), steps, w, ac,
                       known, mask)
            own = m.normaliser.denorm(x)[0].numpy()
            gaps_cm.append(100 * np.linalg.norm(own[k - 1, 4:6] - gt[0, k - 1, 4:6]))
            q_own = frame_quats(torch.from_numpy(own[k - 1:k]))
            q_gt = frame_quats(torch.from_numpy(gt[0, k - 1:k]))
            gaps_deg.append(float(np.degrees(quat_dist(q_own, q_gt)).mean()))
            steps_cm.append(100 * np.linalg.norm(own[k, 4:6] - gt[0, k - 1, 4:6]))
            truth_cm.append(100 * np.linalg.norm(gt[0, k, 4:6] - gt[0, k - 1, 4:6]))
    pct = lambda v: {"mean": float(np.mean(v)), "p90": float(np.percentile(v, 90)), "max": float(np.max(v))}
    return {"windows": len(gaps_cm), "known_frames": k, "gap_root_cm": pct(gaps_cm),
            "gap_joints_deg": pct(gaps_deg), "seam_step_root_cm": pct(steps_cm),
            "truth_step_root_cm": pct(truth_cm)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="small")
    ap.add_argument("--ckpt", type=Path, default=None)
    ap.add_argument("--seams", action="store_true", help="live mode's inpainting gap (seam_gaps)")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--guidance", type=float, default=None)
    ap.add_argument("--windows", type=int, default=48)
    ap.add_argument("--truth-only", action="store_true", help="score the held-out ground truth only")
    a = ap.parse_args()
    cfg = CONFIGS[a.config]
    torch.set_num_threads(1)
    ckpt = a.ckpt or CKPT / f"{cfg.name}_best.pt"
    m, state, cfg = load(cfg, ckpt if ckpt.exists() else CKPT / f"{cfg.name}.pt")
    d = data.load_arrays()
    ac = alphas_cumprod(cfg.T)
    steps, w = a.steps or cfg.default_steps, a.guidance if a.guidance is not None else cfg.guidance
    if a.seams:
        print(json.dumps({"checkpoint_step": state["step"], **seam_gaps(m, state, d, steps, w, ac)}, indent=1))
        return
    rng = np.random.default_rng(0)
    idx = np.sort(rng.choice(len(d["test_x"]), min(a.windows, len(d["test_x"])), replace=False))
    gt, feats, names = d["test_x"][idx], d["test_f"][idx], d["test_names"][idx]
    beats = [np.nonzero(f[:, 34] > 0.5)[0] for f in feats]
    g = torch.Generator().manual_seed(0)
    gen, gen_ref = [], []
    if a.truth_only:
        print(json.dumps({"windows": len(idx), "truth": scores(list(gt), beats, names)}, indent=1))
        return
    with torch.no_grad():
        for i in range(len(idx)):
            mem = m.music(m.norm_features(torch.from_numpy(feats[i:i + 1])))
            st = m.normaliser.norm(torch.from_numpy(standing_frames(gt[i:i + 1, 0], state["height"])))
            noise = torch.randn((1, 150, 151), generator=g)
            x = sample(m.denoiser, None, mem, st, noise, steps, w, ac)
            gen.append(m.normaliser.denorm(x)[0].numpy())
            gen_ref.append(m.normaliser.denorm(m.refiner(x))[0].numpy())
    res = {"checkpoint_step": state["step"], "windows": len(idx), "steps": steps, "guidance": w,
           "truth": scores(list(gt), beats, names),
           "generated": scores(gen_ref, beats, names),
           "generated_without_mrfc": scores(gen, beats, names)}
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
