"""Dynamic int8 quantisation (weights int8, activations quantised per call) of the graphs, measured.

    python -m pamd.quantise --config small [--dir models/small] [--keep]

Prints, per graph, onnxruntime one-thread time for f32 and int8 and the max abs difference
of their outputs. The int8 files are written to DIR/int8/ and kept only with --keep.
"""

import argparse
import shutil
from pathlib import Path

import numpy as np
from onnxruntime.quantization import QuantType, quantize_dynamic

from . import data
from .configs import CONFIGS
from .export import GRAPHS, example_inputs, load
from .parity import mean_ms, session
from .train import CKPT


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="small")
    ap.add_argument("--dir", type=Path, default=None)
    ap.add_argument("--keep", action="store_true")
    a = ap.parse_args()
    cfg = CONFIGS[a.config]
    d = a.dir or data.HERE / cfg.name
    ckpt = CKPT / f"{cfg.name}_best.pt"
    m, state, cfg = load(cfg, ckpt if ckpt.exists() else CKPT / f"{cfg.name}.pt")
    ex = example_inputs(cfg, m, state["height"])
    qdir = d / "int8"
    qdir.mkdir(exist_ok=True)
    for name, (_, ins, _, _) in GRAPHS.items():
        src, dst = d / f"{name}.onnx", qdir / f"{name}.onnx"
        quantize_dynamic(str(src), str(dst), weight_type=QuantType.QInt8, op_types_to_quantize=["MatMul", "Gemm"])
        feed = {i: ex[i].numpy() for i in ins}
        f, q = session(src), session(dst)
        diff = float(np.abs(f.run(None, feed)[0] - q.run(None, feed)[0]).max())
        tf, tq = mean_ms(lambda: f.run(None, feed), 20), mean_ms(lambda: q.run(None, feed), 20)
        print(f"{name}: f32 {src.stat().st_size / 1e6:.2f} MB {tf:.2f} ms, int8 {dst.stat().st_size / 1e6:.2f} MB "
              f"{tq:.2f} ms, max abs diff {diff:.3g}")
    if not a.keep:
        shutil.rmtree(qdir)


if __name__ == "__main__":
    main()
