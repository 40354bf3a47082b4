"""PyTorch against onnxruntime on the same inputs: max abs difference per graph, step timing,
and (with --reference) the .npy reference a Rust runtime tests its own parity against.

    python -m pamd.parity --config small [--dir models/small] [--reference] [--time]
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort
import torch

from . import data
from .configs import CONFIGS
from .diffusion import alphas_cumprod, ddim_timesteps, ddim_update, sample
from .export import GRAPHS, example_inputs, graph_inputs, load
from .train import CKPT

REFERENCE_STEPS = 4


def session(path: Path):
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])


def mean_ms(fn, reps: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps * 1000


INPAINTED_README = """ Inpainting (the step graphs take `known`):
the same run from `noise` with the first 75 frames given clean as `inpaint_known` (1,75,151:
`sampled`'s last 75 frames) and marked known at every step, then refined, gives `inpainted`."""


def reference(cfg, m, sessions, out: Path, height):
    """One DDIM step and a full short sampling run with fixed noise, as small .npy files."""
    out.mkdir(parents=True, exist_ok=True)
    feat_file = data.CACHE / "features" / "DANCE_W_5.npy"
    if feat_file.exists():
        feats = np.load(feat_file)[300:450][None].astype(np.float32)
    else:
        feats = example_inputs(cfg, m, height)["features"].numpy()
    ex = example_inputs(cfg, m, height)
    standing = ex["standing"].numpy()
    noise = np.random.default_rng(7).standard_normal((1, 150, 151)).astype(np.float32)
    ac = alphas_cumprod(cfg.T)
    w = np.array([cfg.guidance], dtype=np.float32)
    # The guided graph at a weight other than 1, whatever the default.
    w_guided = np.array([2.0], dtype=np.float32)
    with torch.no_grad():
        # The reference runs the training-time path (softmax, keys projected inside every
        # step); the exported graphs' memory is the keys and values the runtime passes on.
        tokens = m.music(m.norm_features(torch.from_numpy(feats)))
        memory = m.denoiser.memory_kv(tokens).numpy()
        ts = ddim_timesteps(cfg.T, REFERENCE_STEPS)
        x = torch.from_numpy(noise)
        step_x0 = None
        for i, t in enumerate(ts):
            x0 = m.denoiser.guided(x, torch.tensor([float(t)]), tokens,
                                   torch.from_numpy(standing), torch.from_numpy(w))
            if i == 0:
                step_x0 = x0.numpy()
                step_x0_guided = m.denoiser.guided(x, torch.tensor([float(t)]), tokens,
                                                   torch.from_numpy(standing),
                                                   torch.from_numpy(w_guided)).numpy()
            x0 = x0.clamp(-1, 1)
            x = ddim_update(x, x0, t, ts[i + 1] if i + 1 < len(ts) else -1, ac)
        sampled = x.numpy()
        refined = m.refiner(x).numpy()
        inpainted = {}
        if cfg.known_frames:
            # Live mode's window: the first half given (the fresh run's second half, as the
            # frames played), the rest generated from the same noise.
            known = torch.zeros(1, 150, 151)
            known[:, :75] = x[:, 75:]
            mask = (torch.arange(150) < 75).float()[None, :, None]
            y = sample(m.denoiser, m.refiner, tokens, torch.from_numpy(standing), torch.from_numpy(noise),
                       REFERENCE_STEPS, float(w[0]), ac, known, mask)
            inpainted = {"inpaint_known": known[:, :75].numpy(), "inpainted": y.numpy()}
    files = {"features": feats, "memory": memory, "standing": standing, "noise": noise,
             "guidance": w, "step_t": np.array([float(ts[0])], dtype=np.float32), "step_x0": step_x0,
             "guidance_guided": w_guided, "step_x0_guided": step_x0_guided,
             "timesteps": np.array(ts, dtype=np.float32), "sampled": sampled, "refined": refined,
             "prior_quats": ex["quats"].numpy(), "prior_distance": m.ndf(ex["quats"]).detach().numpy(),
             **inpainted}
    for k, v in files.items():
        np.save(out / f"{k}.npy", v.astype(np.float32))
    (out / "README.md").write_text(f"""# Parity reference (PyTorch, float32)

Written by `python -m pamd.parity --config {cfg.name} --reference` from models/. Inputs:
`features` (1,150,35, raw `pamd features` of held-out DANCE_W_5 frames 300..450 where the
cache has it), `standing` (1,151, normalised), `noise` (x_T, 1,150,151, numpy seed 7),
`guidance` (1, the manifest's default). One step: denoiser_step(noise, step_t, memory,
standing, guidance) = `step_x0` (unclamped); at weight `guidance_guided` (2) = `step_x0_guided`
(at weight 1 the runtime runs denoiser_step_cond, the conditioned pass alone). Full run: DDIM with {REFERENCE_STEPS} steps at `timesteps` (see manifest [schedule]) from
`noise` gives `sampled`; refiner(sampled) = `refined`. Pose prior: pose_prior(`prior_quats`) =
`prior_distance`. `memory` = music_encoder(`features`).{INPAINTED_README if cfg.known_frames else ""}
""")
    # The same run through onnxruntime, to report end-to-end drift.
    mem = sessions["music_encoder"].run(None, {"features": feats})[0]
    # A fresh window: no frame is known.
    known = {"known": np.zeros((1, 150, 1), np.float32)} if cfg.known_frames else {}
    x = noise
    for i, t in enumerate(ts):
        x0 = sessions["denoiser_step"].run(None, {"x_t": x, "t": np.array([float(t)], np.float32), "memory": mem,
                                                  "standing": standing, "guidance": w, **known})[0]
        x0 = np.clip(x0, -1, 1)
        x = ddim_update(x, x0, t, ts[i + 1] if i + 1 < len(ts) else -1, ac).astype(np.float32)
    r = sessions["refiner"].run(None, {"x0": x})[0]
    print(f"reference run ({REFERENCE_STEPS} DDIM steps + refiner): max abs diff {np.abs(r - refined).max():.3g}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="small")
    ap.add_argument("--ckpt", type=Path, default=None)
    ap.add_argument("--dir", type=Path, default=None)
    ap.add_argument("--max", type=float, default=None, help="fail when a difference exceeds this")
    ap.add_argument("--reference", action="store_true")
    ap.add_argument("--time", action="store_true", help="mean onnxruntime time per call, one thread")
    a = ap.parse_args()
    cfg = CONFIGS[a.config]
    torch.set_num_threads(1)
    ckpt = a.ckpt or CKPT / f"{cfg.name}_best.pt"
    if not ckpt.exists():
        ckpt = CKPT / f"{cfg.name}.pt"
    m, state, cfg = load(cfg, ckpt)
    d = a.dir or data.HERE / cfg.name
    ex = example_inputs(cfg, m, state["height"])
    sessions = {}
    worst = 0.0
    for name, (cls, ins, outs, _) in GRAPHS.items():
        ins = graph_inputs(cfg, name, ins)
        s = session(d / f"{name}.onnx")
        sessions[name] = s
        feed = {i: ex[i].numpy() for i in ins}
        with torch.no_grad():
            ref = cls(m).eval()(*[ex[i] for i in ins]).numpy()
        got = s.run(None, feed)[0]
        diff = float(np.abs(got - ref).max())
        worst = max(worst, diff)
        line = f"{name}: max abs diff {diff:.3g}"
        if a.time:
            line += f", onnxruntime 1 thread {mean_ms(lambda: s.run(None, feed), 20):.2f} ms/call"
        print(line)
    if a.reference:
        reference(cfg, m, sessions, d / "reference", state["height"])
    if a.max is not None and worst > a.max:
        print(f"FAIL: {worst:.3g} > {a.max}")
        sys.exit(1)


if __name__ == "__main__":
    main()
