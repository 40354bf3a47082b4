#!/usr/bin/env python3
"""Write tests/fixtures/model_known_tiny: the `tiny` config with `known_frames` (an
inpainting-aware denoiser) trained 20 steps on models/tests' synthetic windows, exported, with
its PyTorch parity reference (an inpainted run included), for the runtime's parity test of
the known-frame path (runtime/tests/generate_parity.rs).

    cd models && ../.venv-models/bin/python ../tests/python/make_known_model_fixture.py
"""
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "tests" / "fixtures" / "model_known_tiny"
sys.path.insert(0, str(ROOT / "models" / "tests"))
from test_pipeline import synthetic_dataset  # noqa: E402


def main():
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        synthetic_dataset(cache)
        env = dict(os.environ, PAMD_MODELS_CACHE=str(cache))
        run = lambda *args: subprocess.run([sys.executable, "-m", *args], cwd=ROOT / "models", env=env,
                                           check=True)
        run("pamd.train", "--config", "tiny", "--set", "known_frames=true", "--max-steps", "20")
        shutil.rmtree(OUT, ignore_errors=True)
        run("pamd.export", "--config", "tiny", "--out", str(OUT))
        run("pamd.parity", "--config", "tiny", "--dir", str(OUT), "--reference", "--max", "1e-4")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
