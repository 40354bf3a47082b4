"""The shipped denoiser step under onnxruntime with a given thread count: mean ms per call,
the comparison column of `cargo bench -p pamd --bench generate`. At guidance 1 it times the
conditioned-only graph where the model has one, as the runtime runs it.

    python runtime/benches/generate_ort.py MODEL_DIR THREADS [GUIDANCE]
"""

import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import onnxruntime as ort


def main():
    model = Path(sys.argv[1])
    threads = int(sys.argv[2])
    manifest = tomllib.loads((model / "manifest.toml").read_text())
    guidance = float(sys.argv[3]) if len(sys.argv) > 3 else manifest["defaults"]["guidance"]
    graphs = manifest["graphs"]
    alone = guidance == 1.0 and "denoiser_step_cond" in graphs
    spec = graphs["denoiser_step_cond" if alone else "denoiser_step"]
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    session = ort.InferenceSession(str(model / spec["file"]), so, providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(0)
    feed = {}
    for t in spec["inputs"]:
        shape = [d if isinstance(d, int) else 1 for d in t["shape"]]
        feed[t["name"]] = rng.standard_normal(shape).astype(np.float32)
    feed["t"] = np.full(feed["t"].shape, 500.0, np.float32)
    if "guidance" in feed:
        feed["guidance"] = np.full(feed["guidance"].shape, guidance, np.float32)
    for _ in range(3):
        session.run(None, feed)
    reps = 30
    start = time.perf_counter()
    for _ in range(reps):
        session.run(None, feed)
    print(f"denoiser_step_ms {(time.perf_counter() - start) / reps * 1000:.4f}")


if __name__ == "__main__":
    main()
