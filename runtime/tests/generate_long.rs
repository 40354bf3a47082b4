//! Long dances with the shipped model: every denoising step after the first sees each
//! window's first half equal to the previous window's second half (root x, y re-based onto
//! the later window's start); the same seed gives the same dance; the joined motion covers
//! the song and is finite. Skips with a message where the model is absent.

mod common;

use pamd::features::Extractor;
use pamd::model::{Generation, ModelError, Threads, WindowBatch};
use pamd::motion::Metadata;
use pamd::sampler::guidance::Guided;
use pamd::sampler::long::{self, ROOT_XY, Rebase};
use pamd::sampler::{
    Generator, NoiseSource, SeededNoise, Timestep, X0Predictor, ddim, ddim::Times, prepare_music,
};

/// Kicks at 120 BPM over a chord, at the feature rate.
fn groove(seconds: f64) -> Vec<f32> {
    let rate = pamd::features::SAMPLE_RATE as f64;
    (0..(seconds * rate) as usize)
        .map(|i| {
            let t = i as f64 / rate;
            let b = (t * 2.0).fract();
            let kick = (-b * 30.0).exp() * (t * 60.0 * std::f64::consts::TAU).sin();
            let chord: f64 = [220.0, 277.2, 329.6]
                .iter()
                .map(|f| (t * f * std::f64::consts::TAU).sin())
                .sum();
            (0.5 * kick + 0.1 * chord) as f32
        })
        .collect()
}

/// The real denoiser, recording every noisy batch it is asked about.
struct Recorder<'a> {
    inner: Guided<'a>,
    seen: Vec<(Timestep, WindowBatch)>,
}

impl X0Predictor for Recorder<'_> {
    type Error = ModelError;
    fn predict_x0(
        &mut self,
        x_t: &WindowBatch,
        t: Timestep,
        x0: &mut WindowBatch,
    ) -> Result<(), ModelError> {
        self.seen.push((t, x_t.clone()));
        self.inner.predict_x0(x_t, t, x0)
    }
}

#[test]
fn every_step_sees_the_overlaps_tied() {
    let Some(dir) = common::shipped_model("every_step_sees_the_overlaps_tied") else {
        return;
    };
    let music = prepare_music(groove(9.0), None, 150).unwrap();
    let plan = music.plan;
    assert_eq!(plan.count, 3);
    let features = Extractor::new().offline(&music.samples).unwrap();
    let mut models = Generation::load(&dir, plan.count, Threads::ONE).unwrap();
    let generator_plan = plan;
    let feature_windows = {
        let g = Generator::new(
            Generation::load(&dir, plan.count, Threads::ONE).unwrap(),
            generator_plan,
        )
        .unwrap();
        g.feature_windows(&features.rows).unwrap()
    };
    let memory = models.encoder.encode(&feature_windows).unwrap();
    let rebase = Rebase {
        zero: ROOT_XY.map(|d| models.normalise.normalise_value(d, 0.0)),
    };
    let steps = models.schedule.ddim_steps(6).unwrap();
    let config = pamd::sampler::DdimConfig {
        steps: 6,
        eta: 0.0,
        clip_x0: models.manifest.schedule.x0_clamp,
        solver: pamd::sampler::Solver::Ddim,
    };
    let schedule = models.schedule.clone();
    let mut recorder = Recorder {
        inner: Guided {
            denoiser: &mut models.denoiser,
            music: &memory,
            weight: 2.0,
        },
        seen: vec![],
    };
    let mut x = WindowBatch::zeros(plan.count, 150, 151);
    SeededNoise::new(11).fill(x.as_mut_slice());
    // The noise x0s of the steps, to re-base by: kept from the tie itself.
    let mut middles: Vec<Vec<[f32; 2]>> = vec![];
    ddim::sample(
        &mut recorder,
        Times {
            schedule: &schedule,
            steps: &steps,
        },
        &config,
        &mut x,
        &mut SeededNoise::new(1),
        |x, x0, sqrt_a| {
            middles.push(
                (0..plan.count)
                    .map(|w| {
                        let m = x0.frame(w, 75);
                        ROOT_XY.map(|d| {
                            sqrt_a
                                * (m[d]
                                    - rebase.zero[ROOT_XY.iter().position(|e| *e == d).unwrap()])
                        })
                    })
                    .collect(),
            );
            long::tie_overlaps(x, x0, sqrt_a, Some(&rebase))
        },
        |_, _| {},
    )
    .unwrap();
    assert_eq!(recorder.seen.len(), 6);
    // The first step sees raw noise: its overlaps differ.
    let (_, first) = &recorder.seen[0];
    assert_ne!(first.frame(1, 0), first.frame(0, 75));
    for (step, (_, seen)) in recorder.seen.iter().enumerate().skip(1) {
        for w in 1..plan.count {
            for f in 0..75 {
                let (a, b) = (seen.frame(w - 1, 75 + f), seen.frame(w, f));
                for d in 0..151 {
                    let shift = match ROOT_XY.iter().position(|e| *e == d) {
                        Some(k) => middles[step - 1][w - 1][k],
                        None => 0.0,
                    };
                    assert!(
                        (a[d] - shift - b[d]).abs() < 1e-6,
                        "step {step} window {w} frame {f} dim {d}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_song_becomes_a_whole_reproducible_dance() {
    let Some(dir) = common::shipped_model("a_song_becomes_a_whole_reproducible_dance") else {
        return;
    };
    let music = prepare_music(groove(8.0), None, 150).unwrap();
    let features = Extractor::new().offline(&music.samples).unwrap();
    let mut generator = Generator::new(
        Generation::load(&dir, music.plan.count, Threads::ONE).unwrap(),
        music.plan,
    )
    .unwrap();
    let mut options = generator.default_options();
    options.ddim.steps = 4;
    let mut run = |seed: u64| {
        let mut progress = vec![];
        let dance = generator
            .dance(
                &features.rows,
                music.frames,
                &options,
                &mut SeededNoise::new(seed),
                |d, n| progress.push((d, n)),
                Metadata::default(),
            )
            .unwrap();
        assert_eq!(progress.last(), Some(&(4, 4)));
        dance.motion
    };
    let a = run(5);
    let b = run(5);
    let c = run(6);
    assert_eq!(a.len(), music.frames);
    assert_eq!(a.len(), 241);
    assert!(a.poses.iter().all(|p| p.is_finite()));
    assert_eq!(a, b);
    assert_ne!(a.poses, c.poses);
    // Rotations come back unit length from 6D, seams included.
    for (i, p) in a.poses.iter().enumerate() {
        for q in &p.rotations {
            assert!(
                (q.length() - 1.0).abs() < 1e-4,
                "frame {i}: |q| = {}",
                q.length()
            );
        }
    }
}
