#!/usr/bin/env python3
"""Write tests/fixtures/eval/: small dances and what models/pamd/evaluate.py scores them,
for runtime/tests/eval_parity.rs to check the Rust metrics against.

    /work/wt-models/.venv-models/bin/python tests/python/make_eval_fixtures.py

(any Python with numpy and torch: evaluate.py and its forward kinematics use torch; CI does
not run this, it reads what it wrote.) Seeded: every run writes the same files.

Three dances of 150 frames (one model window each) in the 151-float contract, as
`pamd generate` writes them (`motion` float32, `fps` float64): joints swinging at a few
Hz with seeded phases, the root bobbing and drifting, so there are kinematic beats, feet that
slide and a root that accelerates. Beside each, `beats_N` (music beat frames). expected.json
holds evaluate.py's per-dance `bas`, `pfc`, `kinematic_beats`, and `scores()` over all three
(mean BAS, chance against another dance's beats, mean PFC, diversity).
"""

import json
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "models"))
from pamd import evaluate  # noqa: E402
from pamd.skeleton import frame_positions  # noqa: E402

OUT = ROOT / "tests" / "fixtures" / "eval"
FRAMES = 150


def axis_angle_to_matrix(v):
    theta = np.linalg.norm(v, axis=-1, keepdims=True)
    k = v / np.maximum(theta, 1e-12)
    kx, ky, kz = k[..., 0], k[..., 1], k[..., 2]
    zero = np.zeros_like(kx)
    kmat = np.stack([zero, -kz, ky, kz, zero, -kx, -ky, kx, zero], -1).reshape(k.shape[:-1] + (3, 3))
    t = theta[..., None]
    eye = np.broadcast_to(np.eye(3), kmat.shape)
    return eye + np.sin(t) * kmat + (1 - np.cos(t)) * kmat @ kmat


def dance(rng, tempo_hz):
    t = np.arange(FRAMES) / 30.0
    amp = rng.uniform(0.05, 0.5, (24, 3))
    phase = rng.uniform(0, 2 * np.pi, (24, 3))
    aa = amp[None] * np.sin(2 * np.pi * tempo_hz * t[:, None, None] + phase[None])
    # Joint 0: the y-up to z-up turn (x by +90 degrees) after a small sway.
    rot = axis_angle_to_matrix(aa)
    turn = axis_angle_to_matrix(np.array([np.pi / 2, 0, 0]))
    rot[:, 0] = turn @ rot[:, 0]
    rot6d = rot[..., :2, :].reshape(FRAMES, 24 * 6)
    root = np.stack([0.3 * t + 0.02 * np.sin(2 * np.pi * tempo_hz * t),
                     0.05 * np.sin(np.pi * tempo_hz * t),
                     0.9 + 0.03 * np.abs(np.sin(np.pi * tempo_hz * t))], -1)
    contacts = (rng.uniform(size=(FRAMES, 4)) > 0.5).astype(np.float64)
    return np.concatenate([contacts, root, rot6d], -1).astype(np.float32)


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(8)
    motions, beats, names, per = [], [], [], []
    for i, hz in enumerate([2.0, 1.5, 2.5]):
        m = dance(rng, hz)
        b = np.arange(int(rng.integers(3, 9)), FRAMES, int(round(30 / hz)))
        np.savez_compressed(OUT / f"dance_{i}.npz", motion=m, fps=np.float64(30.0))
        motions.append(m)
        beats.append(b)
        names.append(f"song_{i}")
        pos = frame_positions(torch.from_numpy(m)).numpy()
        kin = evaluate.kinematic_beats(pos)
        per.append({"file": f"dance_{i}.npz", "beats": b.tolist(), "kinematic_beats": kin.tolist(),
                    "bas": evaluate.bas(b, kin), "pfc": evaluate.pfc(pos)})
    expected = {"dances": per, "scores": evaluate.scores(motions, beats, names)}
    (OUT / "expected.json").write_text(json.dumps(expected, indent=1) + "\n")
    print(json.dumps(expected["scores"]))


if __name__ == "__main__":
    main()
