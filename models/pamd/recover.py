"""Rebuild a training checkpoint from exported ONNX graphs, for fine-tuning where the run's
own checkpoint is gone (checkpoints are not committed; the graphs are).

    python -m pamd.recover --config small [--model models/small] [--out models/cache/ckpt/small_recovered.pt]

Named initializers are parameters as they are. A linear layer over a 3-d input is exported as
MatMul by a transposed, unnamed weight and then Add of its named bias, so the weight is the
transpose of the MatMul's constant whose output that bias is added to. The checkpoint holds
the weights' average (what export wrote) as both the weights and their average, and no
optimiser state.
"""

import argparse
import tomllib
from pathlib import Path

import numpy as np
import onnx
import torch
from onnx import numpy_helper

from . import data
from .configs import CONFIGS
from .train import CKPT, Models, save

GRAPHS = ["music_encoder", "denoiser_step", "denoiser_step_cond", "refiner", "pose_prior"]
PREFIX = "m."


def graph_parameters(path: Path) -> dict:
    """Parameter name -> array from one graph: named initializers, and MatMul weights by the
    bias added to their product."""
    g = onnx.load(str(path)).graph
    inits = {i.name: numpy_helper.to_array(i) for i in g.initializer}
    out = {n[len(PREFIX):]: a for n, a in inits.items() if n.startswith(PREFIX)}
    consumers = {}
    for node in g.node:
        for i in node.input:
            consumers.setdefault(i, []).append(node)
    for node in g.node:
        if node.op_type != "MatMul" or node.input[1] not in inits or node.input[1].startswith(PREFIX):
            continue
        for add in consumers.get(node.output[0], []):
            if add.op_type != "Add":
                continue
            bias = next((i for i in add.input if i.startswith(PREFIX) and i.endswith(".bias")), None)
            if bias is not None:
                out[bias[len(PREFIX):-len(".bias")] + ".weight"] = inits[node.input[1]].T
    return out


def recover(cfg, model: Path):
    """Models with the graphs' weights, and the training state the manifest implies."""
    manifest = tomllib.loads((model / "manifest.toml").read_text())
    x_min, x_max = np.load(model / "motion_min.npy"), np.load(model / "motion_max.npy")
    f_min, f_max = np.load(model / "features_min.npy"), np.load(model / "features_max.npy")
    m = Models(cfg, x_min, x_max, f_min, f_max)
    sd = {}
    for name in GRAPHS:
        params = graph_parameters(model / f"{name}.onnx")
        for k, v in params.items():
            if k in sd and not np.allclose(sd[k], v, atol=1e-6):
                raise ValueError(f"{name}.onnx: {k} differs from another graph's copy")
            sd[k] = v
    own = m.state_dict()
    for k in own:
        # The refiner holds the models' one normaliser; its buffers appear under both names.
        if k.startswith("refiner.normaliser.") and k not in sd:
            sd[k] = sd[k.removeprefix("refiner.")]
    missing = sorted(set(own) - set(sd))
    if missing:
        raise ValueError(f"{model}: no weights found for {', '.join(missing)}")
    for k, v in own.items():
        if tuple(v.shape) != tuple(sd[k].shape):
            raise ValueError(f"{k}: graph has shape {sd[k].shape}, the {cfg.name} config {tuple(v.shape)}")
    m.load_state_dict({k: torch.from_numpy(np.array(sd[k])) for k in own})
    state = {"phase": "denoiser", "step": int(manifest["trained_steps"]), "ndf_step": cfg.ndf_steps,
             "best": float("inf"), "elapsed_s": 0.0, "height": float(manifest["defaults"]["standing_height_m"]),
             "log": [], "overrides": {}, "init": f"recovered from {model}"}
    return m, state


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="small", choices=list(CONFIGS))
    ap.add_argument("--model", type=Path, default=None, help="exported folder (default models/CONFIG)")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    cfg = CONFIGS[a.config]
    model = a.model or data.HERE / cfg.name
    out = a.out or CKPT / f"{cfg.name}_recovered.pt"
    out.parent.mkdir(parents=True, exist_ok=True)
    m, state = recover(cfg, model)
    avg = {k: v.detach().clone() for k, v in m.state_dict().items()}
    save(out, m, None, state, cfg, avg)
    print(f"recovered {model} (step {state['step']}) into {out}")


if __name__ == "__main__":
    main()
