"""Tiny config: trains a few steps on synthetic windows, exports, and checks ONNX parity.

    cd models && PAMD_MODELS_CACHE=$(mktemp -d) ../.venv-models/bin/python -m pytest -q tests
(the test sets its own cache folder; the command above is only for running it by hand).
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent.parent


def synthetic_dataset(cache: Path):
    """Windows of a rest pose swaying with a sine, features from the same sine."""
    rng = np.random.default_rng(0)
    n = 12
    t = np.arange(150) / 30.0
    x = np.zeros((n, 150, 151), dtype=np.float32)
    eye = np.array([1, 0, 0, 0, 1, 0], dtype=np.float32)
    x[:, :, 7:] = np.tile(eye, 24)
    x[:, :, 7:13] = np.array([1, 0, 0, 0, 0, -1], dtype=np.float32)  # y-up to z-up turn
    x[:, :, 6] = 0.9 + 0.05 * np.sin(2 * np.pi * t)[None]
    x[:, :, :4] = 1.0
    x += rng.normal(0, 0.01, x.shape).astype(np.float32)
    f = rng.normal(0, 1, (n, 150, 35)).astype(np.float32)
    flat = x.reshape(-1, 151)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(cache / "dataset.npz", train_x=x, train_f=f, train_names=np.array(["a"] * n),
             train_poses=flat, test_x=x[:2], test_f=f[:2], test_names=np.array(["b"] * 2),
             x_min=flat.min(0), x_max=flat.max(0), f_min=f.reshape(-1, 35).min(0),
             f_max=f.reshape(-1, 35).max(0))


def trained_tiny(tmp_path):
    """The tiny config trained on synthetic windows in `tmp_path`: the environment that finds
    its cache, and the Python that ran it."""
    cache = tmp_path / "cache"
    synthetic_dataset(cache)
    env = dict(os.environ, PAMD_MODELS_CACHE=str(cache))
    subprocess.run([sys.executable, "-m", "pamd.train", "--config", "tiny"], cwd=HERE, env=env, check=True)
    return env, sys.executable


def test_tiny_trains_exports_and_matches_onnx(tmp_path):
    env, py = trained_tiny(tmp_path)
    cache = tmp_path / "cache"
    ckpt = cache / "ckpt" / "tiny.pt"
    assert ckpt.exists()
    # The checkpoint carries the weights' moving average: the prior as trained (frozen before
    # the average starts), the denoiser behind its trained weights.
    import torch
    ck = torch.load(ckpt, map_location="cpu", weights_only=False)
    ema, own = ck["ema"], ck["models"]
    ndf = [k for k in own if k.startswith("ndf.")]
    assert ndf and all(torch.equal(ema[k], own[k]) for k in ndf)
    moved = [k for k in own if k.startswith("denoiser.") and own[k].is_floating_point()]
    assert any(not torch.equal(ema[k], own[k]) for k in moved)
    # Resuming past the end trains nothing more but must load cleanly.
    subprocess.run([py, "-m", "pamd.train", "--config", "tiny", "--resume", "--max-steps", "5"],
                   cwd=HERE, env=env, check=True)
    # Fine-tuning from that checkpoint into another folder: its weights, step and optimiser,
    # a fresh best (the objective may differ), and the root-acceleration term logged.
    ft = tmp_path / "finetune"
    subprocess.run([py, "-m", "pamd.train", "--config", "tiny", "--init", str(ckpt), "--ckpt-dir", str(ft),
                    "--max-steps", "7"], cwd=HERE, env=env, check=True)
    tuned = torch.load(ft / "tiny.pt", map_location="cpu", weights_only=False)["state"]
    assert tuned["step"] == 7 and tuned["init"].startswith(str(ckpt))
    assert "val_root_acc" in tuned["log"][-1] and tuned["best"] == tuned["log"][-1]["val_total"]
    # An ablation without the standing-pose token (PMG): the override is recorded, kept on
    # resume, and the exported step graph still takes `standing`, which no longer matters.
    abl = tmp_path / "no_pmg"
    subprocess.run([py, "-m", "pamd.train", "--config", "tiny", "--ckpt-dir", str(abl),
                    "--set", "pose_token=false", "--set", "w_ndf=0"], cwd=HERE, env=env, check=True)
    subprocess.run([py, "-m", "pamd.train", "--config", "tiny", "--ckpt-dir", str(abl), "--resume",
                    "--max-steps", "4"], cwd=HERE, env=env, check=True)
    abl_state = torch.load(abl / "tiny.pt", map_location="cpu", weights_only=False)["state"]
    assert abl_state["step"] == 4 and abl_state["overrides"] == {"pose_token": "false", "w_ndf": "0"}
    bad = subprocess.run([py, "-m", "pamd.train", "--config", "tiny", "--ckpt-dir", str(tmp_path / "bad"),
                          "--set", "pose_tokens=false"], cwd=HERE, env=env, capture_output=True, text=True)
    assert bad.returncode != 0 and "pose_tokens: no such config field" in bad.stderr
    abl_out = tmp_path / "no_pmg_export"
    subprocess.run([py, "-m", "pamd.export", "--config", "tiny", "--ckpt", str(abl / "tiny.pt"), "--out",
                    str(abl_out)], cwd=HERE, env=env, check=True)
    import onnxruntime as ort
    for graph in ["denoiser_step", "denoiser_step_cond"]:
        step = ort.InferenceSession(str(abl_out / f"{graph}.onnx"))
        assert "standing" in [i.name for i in step.get_inputs()]
    from pamd.configs import CONFIGS
    from pamd.export import example_inputs, load
    m, st, cfg = load(CONFIGS["tiny"], abl / "tiny.pt")
    assert cfg.pose_token is False and cfg.w_ndf == 0
    ex = {k: v.numpy() for k, v in example_inputs(cfg, m, st["height"]).items()}
    feed = {i.name: ex[i.name] for i in step.get_inputs()}
    moved = dict(feed, standing=feed["standing"] + 1.0)
    assert np.array_equal(step.run(None, feed)[0], step.run(None, moved)[0])
    out = tmp_path / "export"
    subprocess.run([py, "-m", "pamd.export", "--config", "tiny", "--out", str(out)], cwd=HERE,
                   env=env, check=True)
    for name in ["music_encoder", "denoiser_step", "denoiser_step_cond", "refiner", "pose_prior"]:
        assert (out / f"{name}.onnx").stat().st_size > 1000
    assert "[graphs.denoiser_step]" in (out / "manifest.toml").read_text()
    r = subprocess.run([py, "-m", "pamd.parity", "--config", "tiny", "--dir", str(out), "--max", "1e-4"],
                       cwd=HERE, env=env, check=True, capture_output=True, text=True)
    assert "max abs diff" in r.stdout


def test_a_recovered_checkpoint_re_exports_the_same_graphs_and_fine_tunes_to_known_frames(tmp_path):
    env, py = trained_tiny(tmp_path)
    first, again = tmp_path / "first", tmp_path / "again"
    subprocess.run([py, "-m", "pamd.export", "--config", "tiny", "--out", str(first)], cwd=HERE, env=env,
                   check=True)
    rec = tmp_path / "recovered.pt"
    subprocess.run([py, "-m", "pamd.recover", "--config", "tiny", "--model", str(first), "--out", str(rec)],
                   cwd=HERE, env=env, check=True)
    subprocess.run([py, "-m", "pamd.export", "--config", "tiny", "--ckpt", str(rec), "--out", str(again)],
                   cwd=HERE, env=env, check=True)
    import onnxruntime as ort
    from pamd.configs import CONFIGS
    from pamd.export import example_inputs, load
    m, st, cfg = load(CONFIGS["tiny"], rec)
    ex = {k: v.numpy() for k, v in example_inputs(cfg, m, st["height"]).items()}
    for name in ["music_encoder", "denoiser_step", "denoiser_step_cond", "refiner", "pose_prior"]:
        runs = []
        for folder in [first, again]:
            g = ort.InferenceSession(str(folder / f"{name}.onnx"))
            runs.append(g.run(None, {i.name: ex[i.name] for i in g.get_inputs()})[0])
        assert np.array_equal(runs[0], runs[1]), name
    assert (first / "manifest.toml").read_text() == (again / "manifest.toml").read_text()
    # Fine-tuned into the inpainting-aware denoiser: the step graphs take the known-frame mask,
    # the manifest lists it, and it changes the prediction.
    ft, ft_out = tmp_path / "known", tmp_path / "known_export"
    subprocess.run([py, "-m", "pamd.train", "--config", "tiny", "--init", str(rec), "--ckpt-dir", str(ft),
                    "--set", "known_frames=true", "--max-steps", "8"], cwd=HERE, env=env, check=True)
    subprocess.run([py, "-m", "pamd.export", "--config", "tiny", "--ckpt", str(ft / "tiny.pt"), "--out",
                    str(ft_out)], cwd=HERE, env=env, check=True)
    manifest = (ft_out / "manifest.toml").read_text()
    assert manifest.count('name = "known"') == 2
    for name in ["denoiser_step", "denoiser_step_cond"]:
        g = ort.InferenceSession(str(ft_out / f"{name}.onnx"))
        assert [i.name for i in g.get_inputs()][-1] == "known"
        feed = {i.name: ex[i.name] for i in g.get_inputs()}
        none_known = dict(feed, known=np.zeros_like(feed["known"]))
        assert not np.array_equal(g.run(None, feed)[0], g.run(None, none_known)[0]), name
    subprocess.run([py, "-m", "pamd.parity", "--config", "tiny", "--dir", str(ft_out), "--ckpt",
                    str(ft / "tiny.pt"), "--max", "1e-4", "--reference"], cwd=HERE, env=env, check=True)
    # The reference has live mode's inpainted window for the runtime's parity test.
    given = np.load(ft_out / "reference" / "inpaint_known.npy")
    assert given.shape == (1, 75, 151) and np.load(ft_out / "reference" / "inpainted.npy").shape == (1, 150, 151)


def test_root_acceleration_is_the_second_difference_in_metres_per_second_squared():
    from pamd.train import root_acceleration
    import torch
    t = torch.arange(10, dtype=torch.float64) / 30.0
    x = torch.zeros(1, 10, 151, dtype=torch.float64)
    x[0, :, 4] = 0.5 * 3.0 * t ** 2  # 3 m/s² along x
    x[0, :, 5] = 2.0 * t  # constant speed along y
    a = root_acceleration(x)
    assert a.shape == (1, 8, 3)
    assert torch.allclose(a[..., 0], torch.full((1, 8), 3.0, dtype=torch.float64))
    assert torch.allclose(a[..., 1:], torch.zeros(1, 8, 2, dtype=torch.float64), atol=1e-9)


def keep_objective(**overrides):
    """A tiny model, its frozen copy as the `keep` anchor, and their Objective."""
    import copy
    import torch
    from pamd.configs import CONFIGS
    from pamd.diffusion import alphas_cumprod
    from pamd.train import Models, Objective
    cfg = CONFIGS["tiny"].overridden({"known_frames": "true", "w_keep": "1", **overrides})
    torch.manual_seed(0)
    m = Models(cfg, np.full(151, -1, np.float32), np.ones(151, np.float32),
               np.full(35, -1, np.float32), np.ones(35, np.float32))
    anchor = copy.deepcopy(m).requires_grad_(False)
    return m, anchor, Objective(m, cfg, torch.from_numpy(alphas_cumprod(cfg.T)), anchor)


def test_keep_compares_fresh_windows_with_the_starting_weights_only():
    import torch
    m, anchor, obj = keep_objective()
    x0, f, stand = torch.rand(3, 150, 151) * 2 - 1, torch.randn(3, 150, 35), torch.zeros(3, 151)
    t, noise, drop = torch.tensor([10, 500, 990]), torch.randn(3, 150, 151), torch.zeros(3, dtype=torch.bool)
    fresh = torch.zeros(3, 150, 1)
    given = fresh.clone()
    given[:, :40] = 1
    assert obj(x0, f, stand, t, noise, drop, fresh)[1]["keep"].item() == 0.0
    with torch.no_grad():
        m.denoiser.known.add_(1.0)  # only used where a frame is given
        assert obj(x0, f, stand, t, noise, drop, fresh)[1]["keep"].item() == 0.0
        for n, p in m.denoiser.named_parameters():
            if n != "known":
                p.add_(0.01 * torch.randn_like(p))
    assert obj(x0, f, stand, t, noise, drop, fresh)[1]["keep"].item() > 0.0
    # Windows with frames given are left to the `known` term.
    assert obj(x0, f, stand, t, noise, drop, given)[1]["keep"].item() == 0.0
    one_fresh = given.clone()
    one_fresh[1] = 0
    total, parts = obj(x0, f, stand, t, noise, drop, one_fresh)
    assert parts["keep"].item() > 0.0
    assert not any(p.requires_grad for p in anchor.parameters())


def test_keep_ramp_weighs_in_the_new_frames_of_windows_with_frames_given():
    import torch
    m, anchor, obj = keep_objective(keep_ramp="30")
    x0, f, stand = torch.rand(2, 150, 151) * 2 - 1, torch.randn(2, 150, 35), torch.zeros(2, 151)
    t, noise, drop = torch.tensor([10, 500]), torch.randn(2, 150, 151), torch.zeros(2, dtype=torch.bool)
    given = torch.zeros(2, 150, 1)
    given[:, :40] = 1
    every = torch.ones(2, 150, 1)
    with torch.no_grad():
        for n, p in m.denoiser.named_parameters():
            p.add_(0.01 * torch.randn_like(p))
    assert obj(x0, f, stand, t, noise, drop, given)[1]["keep"].item() > 0.0
    # A window given whole has no new frame to keep.
    assert obj(x0, f, stand, t, noise, drop, every)[1]["keep"].item() == 0.0
    # The ramp: with the prediction one unit off the anchor's everywhere, the gradient on a
    # frame is its weight: 0 where given, 1/30 on the first new frame, 1 from the 30th on.
    a = anchor
    with torch.no_grad():
        ref = a.denoiser(x0[:1], t[:1].float(), a.music(a.norm_features(f[:1])), stand[:1], drop[:1])
    pred = (ref + 1.0).requires_grad_(True)
    loss = obj.keep(pred, x0[:1], t[:1], f[:1], stand[:1], drop[:1], given[:1])
    assert abs(loss.item() - 1.0) < 1e-5
    loss.backward()
    g = pred.grad.sum(2)[0]
    assert torch.all(g[:40] == 0)
    assert torch.allclose(g[40] * 30, g[69], rtol=1e-4)
    assert torch.allclose(g[69], g[149], rtol=1e-4)
    assert g[55] < g[69]


def test_beat_dip_is_under_one_only_where_the_motion_slows_on_the_beat():
    from pamd.train import beat_dip
    import torch
    n, period = 150, 15
    frame = torch.arange(n, dtype=torch.float64)
    beats = (frame % period == 0).to(torch.float64)[None]
    # A point whose speed falls to a minimum at every beat, and the same point half a beat late.
    def swinging(phase):
        speed = 1.0 - 0.8 * torch.cos(2 * torch.pi * (frame - phase) / period)
        x = torch.cumsum(speed, 0) / 30.0
        return torch.stack([x, torch.zeros(n, dtype=torch.float64), torch.zeros(n, dtype=torch.float64)],
                           -1)[None, :, None]
    on, off = beat_dip(swinging(0.0), beats), beat_dip(swinging(period / 2), beats)
    # The runtime's smoothing (sigma 5 frames) keeps about a tenth of a dip that comes every
    # 15 frames, so the ratio moves by about that much.
    assert on < 0.95 and off > 1.05
    assert abs(beat_dip(10 * swinging(0.0), beats) - on) < 1e-3  # moving less does not pay
    steady = torch.stack([frame / 30.0, 0 * frame, 0 * frame], -1)[None, :, None]
    assert torch.isclose(beat_dip(steady, beats), torch.tensor(1.0, dtype=torch.float64), atol=1e-3)
    # Standing still (a tremor of 0.01 mm) is no cheaper than ignoring the beat.
    tremor = 1e-5 * torch.randn((1, n, 1, 3), generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    assert beat_dip(tremor, beats) > 0.9


def test_refiner_tune_changes_the_refiner_only_and_reuses_its_samples(tmp_path):
    env, py = trained_tiny(tmp_path)
    import torch
    ckpt = tmp_path / "cache" / "ckpt" / "tiny.pt"
    out = tmp_path / "tuned.pt"
    args = [py, "-m", "pamd.refine", "--config", "tiny", "--ckpt", str(ckpt), "--out", str(out),
            "--windows", "4", "--steps", "3", "--batch", "2"]
    first = subprocess.run(args, cwd=HERE, env=env, check=True, capture_output=True, text=True)
    assert "sampled 4/4 windows" in first.stdout and out.with_suffix(".bank.pt").exists()
    again = subprocess.run(args, cwd=HERE, env=env, check=True, capture_output=True, text=True)
    assert "samples from" in again.stdout and "sampled" not in again.stdout
    other = subprocess.run(args + ["--sample-steps", "2"], cwd=HERE, env=env, capture_output=True,
                           text=True)
    assert other.returncode != 0 and "sampled at 20 steps" in other.stderr, other.stderr
    before = torch.load(ckpt, map_location="cpu", weights_only=False)
    after = torch.load(out, map_location="cpu", weights_only=False)
    for key in ("models", "ema"):
        changed = {k for k in before[key] if not torch.equal(before[key][k], after[key][k])}
        assert changed and all(k.startswith("refiner.") for k in changed), (key, changed)
    record = after["state"]["refiner_tune"]
    assert record["steps"] == 3 and record["windows"] == 4 and "pfc" in record["after"]["refined"]


def test_refine_loss_holds_a_foot_in_contact_still_and_leaves_a_lifted_one_free():
    import torch
    from pamd.configs import CONFIGS
    from pamd.refine import refine_loss
    from pamd.train import Models
    lo, hi = np.full(151, -2.0, np.float32), np.full(151, 2.0, np.float32)
    m = Models(CONFIGS["tiny"], lo, hi, np.zeros(35, np.float32), np.ones(35, np.float32))
    metric = torch.zeros(1, 150, 151)
    metric[..., 7:] = torch.tensor([1.0, 0, 0, 0, 1, 0]).repeat(24)
    metric[..., 4] = torch.linspace(0, 1, 150)  # the root, and both feet with it, slide 1 m
    sliding = m.normaliser.norm(metric)
    _, lifted = refine_loss(m, sliding, 10.0)  # contacts 0: nothing is held
    metric[..., :4] = 1.0
    _, planted = refine_loss(m, m.normaliser.norm(metric), 10.0)
    metric[..., 4] = 0.0
    _, still = refine_loss(m, m.normaliser.norm(metric), 10.0)
    metric[..., 4] = torch.linspace(0, 1, 150) ** 2
    _, speeding = refine_loss(m, m.normaliser.norm(metric), 10.0)
    # The refiner's last layer starts at zero: it returns its input, so only the foot terms move.
    assert lifted["stay"] == 0 and lifted["skate"] == 0
    assert planted["skate"] > 1e-5 and still["skate"] < 1e-12
    # PFC's integrand needs the body to accelerate as well as the feet to slide.
    assert planted["pfc"] < 1e-4 and speeding["pfc"] > 1e-3


def test_refine_smooth_term_counts_a_shaking_correction_and_not_a_steady_one():
    import torch
    from pamd.configs import CONFIGS
    from pamd.refine import refine_loss
    from pamd.train import Models
    lo, hi = np.full(151, -2.0, np.float32), np.full(151, 2.0, np.float32)
    m = Models(CONFIGS["tiny"], lo, hi, np.zeros(35, np.float32), np.ones(35, np.float32))
    metric = torch.zeros(1, 150, 151)
    metric[..., 7:] = torch.tensor([1.0, 0, 0, 0, 1, 0]).repeat(24)
    x = m.normaliser.norm(metric)  # a pose held still
    with torch.no_grad():
        m.refiner.out.bias[4:7] = 0.05  # the same shift of the root at every frame
        _, steady = refine_loss(m, x, 10.0, w_smooth=300.0)
        torch.nn.init.normal_(m.refiner.out.weight, std=0.05)  # a shift that varies by frame
        _, shaking = refine_loss(m, x, 10.0, w_smooth=300.0)
    assert steady["stay"] > 1e-5 and steady["smooth"] < 1e-12
    assert shaking["smooth"] > 1e-4
