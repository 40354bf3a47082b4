"""Which int8 form of the conditioned denoiser step pays under tract: error and speed side by side.

    cargo build --release -p pamd --bin pamd && cargo build --release -p pamd-lab --bin profile_graph
    python3 -m venv target/venv-bench && target/venv-bench/bin/pip install onnxruntime onnx numpy
    target/venv-bench/bin/python lab/scripts/int8_forms.py [--runs 200] [--out target/int8-forms]

Step inputs come from 10-step DDIM runs of the f32 model (onnxruntime) on 5 s windows of
dance-with-melody songs: training songs calibrate the static form, held-out songs measure
every form's error (max abs difference of the normalised x0 from f32's). The forms:
onnxruntime's dynamic quantisation of the weight products, per tensor and per output channel
(all products, and only the K least sensitive by that error), and calibrated static QDQ.
tract's time a step is `profile_graph`'s unprofiled run: the fastest and the median of
interleaved rounds (this machine is shared, so single runs are noisy).
"""

import argparse
import logging
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from onnxruntime.quantization import (CalibrationDataReader, CalibrationMethod, QuantFormat, QuantType,
                                      quantize_dynamic, quantize_static)

ROOT = Path(__file__).resolve().parents[2]
CALIBRATION_SONGS = ["DANCE_C_1", "DANCE_R_2", "DANCE_W_1", "DANCE_W_10"]
TEST_SONGS = ["DANCE_C_8", "DANCE_W_17", "DANCE_R_9"]
STEPS = 10
GRAPH = "denoiser_step_cond"


def session(path):
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


def song_windows(pamd, song, data, n):
    path = data / f"{song}.flac"
    if not path.exists():
        sys.exit(f"int8_forms: {path} is missing (set DANCE_WITH_MELODY to the dance-with-melody folder)")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "features.npy"
        subprocess.run([str(pamd), "features", str(path), "-o", str(out), "--force"], check=True, capture_output=True)
        feat = np.load(out).astype(np.float32)
    return [feat[s:s + 150] for s in np.linspace(0, len(feat) - 150, n).astype(int)]


def trajectories(model, windows, seed):
    """The conditioned step's inputs along a DDIM run (eta 0) of each window, as the manifest describes."""
    enc, step = session(model / "music_encoder.onnx"), session(model / f"{GRAPH}.onnx")
    ac = np.load(model / "alphas_cumprod.npy").astype(np.float64)
    lo, hi = np.load(model / "motion_min.npy"), np.load(model / "motion_max.npy")
    standing = (2 * (np.load(model / "standing_pose.npy") - lo) / np.maximum(hi - lo, 1e-8) - 1).astype(np.float32)
    ts = np.round(np.linspace(len(ac) - 1, 0, STEPS)).astype(int)
    feeds = []
    for k, w in enumerate(windows):
        memory = enc.run(None, {"features": w[None]})[0]
        x = np.random.default_rng(seed + k).standard_normal((1, 150, 151)).astype(np.float32)
        for i, t in enumerate(ts):
            feed = {"x_t": x, "t": np.array([t], np.float32), "memory": memory, "standing": standing.reshape(1, -1)}
            feeds.append(feed)
            x0 = np.clip(step.run(None, feed)[0], -1, 1)
            a, a_prev = ac[t], (ac[ts[i + 1]] if i + 1 < STEPS else 1.0)
            eps = (x - np.sqrt(a) * x0) / np.sqrt(1 - a)
            x = (np.sqrt(a_prev) * x0 + np.sqrt(1 - a_prev) * eps).astype(np.float32)
    return feeds


def weight_products(path):
    """Names of the MatMul and Gemm nodes with a weight input (the ones quantisation touches)."""
    m = onnx.load(path)
    inits = {i.name for i in m.graph.initializer}
    return [n.name for n in m.graph.node if n.op_type in ("MatMul", "Gemm") and any(i in inits for i in n.input)]


def excluded(all_products, keep):
    # quantize_dynamic turns a Gemm into a MatMul named `<gemm>_MatMul` before it excludes by name.
    return [x for n in all_products if n not in keep for x in (n, n + "_MatMul")]


class Feeds(CalibrationDataReader):
    def __init__(self, feeds):
        self.it = iter(feeds)

    def get_next(self):
        return next(self.it, None)


def make_form(model, out, tag, quantise):
    """A model folder equal to `model` but for its conditioned step graph, written by `quantise(src, dst)`."""
    d = out / tag
    shutil.rmtree(d, ignore_errors=True)
    shutil.copytree(model, d, ignore=shutil.ignore_patterns("reference", "int8"))
    if quantise:
        quantise(model / f"{GRAPH}.onnx", d / f"{GRAPH}.onnx")
    return d


def dynamic(products, keep, per_channel):
    return lambda src, dst: quantize_dynamic(
        str(src), str(dst), weight_type=QuantType.QInt8, per_channel=per_channel,
        op_types_to_quantize=["MatMul", "Gemm"], nodes_to_exclude=excluded(products, keep))


def static(calibration):
    return lambda src, dst: quantize_static(
        str(src), str(dst), Feeds(calibration), quant_format=QuantFormat.QDQ, per_channel=True,
        activation_type=QuantType.QInt8, weight_type=QuantType.QInt8, op_types_to_quantize=["MatMul", "Gemm"],
        calibrate_method=CalibrationMethod.MinMax,
        extra_options={"ActivationSymmetric": True, "WeightSymmetric": True})


def error(graph, test, base):
    s = session(graph)
    return max(float(np.abs(s.run(None, f)[0] - b).max()) for f, b in zip(test, base))


def ort_ms(form, feed, runs=50):
    s = session(form / f"{GRAPH}.onnx")
    for _ in range(5):
        s.run(None, feed)
    t = time.perf_counter()
    for _ in range(runs):
        s.run(None, feed)
    return (time.perf_counter() - t) / runs * 1e3


def tract_ms(profile, form, runs):
    out = subprocess.run([str(profile), str(form), str(runs), "cond"], check=True, capture_output=True, text=True).stdout
    m = re.search(r"denoiser step: ([0-9.]+) ms a run", out)
    if not m:
        sys.exit(f"int8_forms: unexpected profile_graph output for {form}: {out[:200]}")
    return float(m.group(1))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=ROOT / "models/small")
    ap.add_argument("--out", type=Path, default=ROOT / "target/int8-forms")
    ap.add_argument("--runs", type=int, default=200, help="tract runs a form and round")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved tract rounds")
    a = ap.parse_args()
    logging.disable(logging.WARNING)
    pamd, profile = ROOT / "target/release/pamd", ROOT / "target/release/profile_graph"
    for exe in (pamd, profile):
        if not exe.exists():
            sys.exit(f"int8_forms: {exe} is missing (cargo build --release -p pamd --bin pamd && cargo build --release -p pamd-lab --bin profile_graph)")
    data = Path(os.environ.get("DANCE_WITH_MELODY", ROOT / "../shared/data/dance-with-melody"))
    a.out.mkdir(parents=True, exist_ok=True)

    calibration = trajectories(a.model, [w for s in CALIBRATION_SONGS for w in song_windows(pamd, s, data, 3)], 100)
    test = trajectories(a.model, [w for s in TEST_SONGS for w in song_windows(pamd, s, data, 2)], 7)
    base = [session(a.model / f"{GRAPH}.onnx").run(None, f)[0] for f in test]
    products = weight_products(a.model / f"{GRAPH}.onnx")
    print(f"{len(calibration)} calibration inputs ({', '.join(CALIBRATION_SONGS)}), {len(test)} test inputs "
          f"({', '.join(TEST_SONGS)}), {len(products)} weight products", flush=True)

    def alone(p):
        # Only the step graph is needed to score one product, not a whole model folder.
        dst = a.out / "one.onnx"
        dynamic(products, {p}, True)(a.model / f"{GRAPH}.onnx", dst)
        return error(dst, test, base)

    one = sorted(((alone(p), p) for p in products), reverse=True)
    print("\nmost sensitive products (per-channel dynamic, that product alone):")
    for e, p in one[:6]:
        print(f"  {e:.4f}  {p}")

    forms = {"f32": make_form(a.model, a.out, "f32", None),
             "dynamic, per tensor, all": make_form(a.model, a.out, "dyn-tensor", dynamic(products, set(products), False)),
             "dynamic, per channel, all": make_form(a.model, a.out, "dyn-channel", dynamic(products, set(products), True))}
    for k in (10, 20, 30, 40):
        keep = {p for _, p in one[len(one) - k:]}
        forms[f"dynamic, per channel, {k} least sensitive"] = make_form(
            a.model, a.out, f"dyn-channel-{k}", dynamic(products, keep, True))
    forms["static QDQ, per channel, all"] = make_form(a.model, a.out, "static", static(calibration))

    rounds = [{name: tract_ms(profile, d, a.runs) for name, d in forms.items()} for _ in range(a.rounds)]
    print(f"\n| form | max abs error (held out) | onnxruntime ms / step | tract ms / step, fastest / median of {a.rounds} |")
    print("|---|---|---|---|")
    for name, d in forms.items():
        e = 0.0 if name == "f32" else error(d / f"{GRAPH}.onnx", test, base)
        print(f"| {name} | {e:.4f} | {ort_ms(d, test[0]):.2f} | {min(r[name] for r in rounds):.2f} / {np.median([r[name] for r in rounds]):.2f} |")


if __name__ == "__main__":
    main()
