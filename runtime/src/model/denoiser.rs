//! The denoiser step: the guided x0 prediction for noisy windows at a diffusion time, with
//! the music memory and the standing-pose prior token (PMG) as conditions. The guided graph
//! runs the conditioned and unconditioned (learned null memory) passes as one batch of two
//! inside and returns `uncond + w (cond - uncond)`, so guidance costs one call; at w = 1 that
//! is the conditioned pass alone, which `denoiser_step_cond` runs at half the cost.

use super::batch::WindowBatch;
use super::chunks::Chunks;
use super::encoder::MusicTokens;
use super::error::ModelError;
use super::load::{batch_of, expect_shape, plan};
use super::manifest::{GraphSpec, Manifest};
use super::onnx::{OnnxPlan, Threads};
use crate::motion::frame::FRAME_LEN;
use crate::sampler::schedule::Timestep;

/// The denoiser.
#[derive(Debug)]
pub struct Denoiser {
    plan: OnnxPlan,
    conditioned: Option<OnnxPlan>,
    use_conditioned: bool,
    chunks: Chunks,
    frames: usize,
    width: usize,
    t: WindowBatch,
    standing: WindowBatch,
    guidance: WindowBatch,
}

/// Plan a step graph (`guided`: it also takes the guidance weight) and check its shapes:
/// x_t, t, memory, standing[, guidance] in, x0 out.
fn step_plan(
    manifest: &Manifest,
    key: &str,
    spec: &GraphSpec,
    windows: usize,
    width: usize,
    guided: bool,
    threads: Threads,
) -> Result<OnnxPlan, ModelError> {
    let inputs = if guided { 5 } else { 4 };
    let step = plan(manifest, key, spec, windows, inputs, 1, threads)?;
    let b = batch_of(&step);
    let f = manifest.window;
    let expected = [
        vec![b, f, FRAME_LEN],
        vec![b],
        vec![b, f, width],
        vec![b, FRAME_LEN],
        vec![b],
    ];
    for (i, want) in expected[..inputs].iter().enumerate() {
        expect_shape(
            manifest,
            format!("graphs.{key}.inputs[{i}] ('{}').shape", spec.inputs[i].name),
            want,
            step.input_shape(i),
        )?;
    }
    expect_shape(
        manifest,
        format!("graphs.{key}.outputs[0].shape"),
        &[b, f, FRAME_LEN],
        step.output_shape(0),
    )?;
    Ok(step)
}

impl Denoiser {
    /// Load the manifest's `denoiser_step` for `windows` windows a call; `standing` is the
    /// normalised prior token, `width` the music memory's floats per frame.
    pub fn load(
        manifest: &Manifest,
        windows: usize,
        standing: &[f32; FRAME_LEN],
        width: usize,
        threads: Threads,
    ) -> Result<Self, ModelError> {
        let f = manifest.window;
        let guided = step_plan(
            manifest,
            "denoiser_step",
            &manifest.graphs.denoiser_step,
            windows,
            width,
            true,
            threads,
        )?;
        let b = batch_of(&guided);
        let conditioned = match &manifest.graphs.denoiser_step_cond {
            Some(spec) => {
                let key = "denoiser_step_cond";
                let cond = step_plan(manifest, key, spec, windows, width, false, threads)?;
                // One chunking serves both graphs: the same windows a call.
                expect_shape(
                    manifest,
                    format!("graphs.{key}.inputs[0].shape[0]"),
                    &[b],
                    &[batch_of(&cond)],
                )?;
                Some(cond)
            }
            None => None,
        };
        let standing = WindowBatch::from_vec(windows, 1, FRAME_LEN, standing.repeat(windows))
            .map_err(|e| manifest.contract("standing pose", FRAME_LEN, e))?;
        Ok(Self {
            plan: guided,
            conditioned,
            use_conditioned: true,
            chunks: Chunks::new(b, windows),
            frames: f,
            width,
            t: WindowBatch::zeros(windows, 1, 1),
            standing,
            guidance: WindowBatch::zeros(windows, 1, 1),
        })
    }

    /// Windows per call.
    pub fn windows(&self) -> usize {
        self.chunks.windows()
    }

    /// Whether guidance 1 runs the conditioned pass alone (the model has that graph).
    pub fn has_conditioned_step(&self) -> bool {
        self.conditioned.is_some() && self.use_conditioned
    }

    /// Run guidance 1 through the conditioned-only graph (`true`, the default, where the
    /// model has it) or through the guided graph like any other weight (to check one graph
    /// against the other).
    pub fn use_conditioned_step(&mut self, on: bool) {
        self.use_conditioned = on;
    }

    /// The guided x0 of every window of `x_t` at time `t`, into `x0` (unclamped): at
    /// guidance 1 through the conditioned-only graph where the model has one.
    pub fn predict(
        &mut self,
        x_t: &WindowBatch,
        t: Timestep,
        music: &MusicTokens,
        guidance: f32,
        x0: &mut WindowBatch,
    ) -> Result<(), ModelError> {
        let conditioned_only = guidance == 1.0 && self.has_conditioned_step();
        let w = self.chunks.windows();
        for (input, batch, want) in [
            ("x_t", x_t, [w, self.frames, FRAME_LEN]),
            ("memory", music, [w, self.frames, self.width]),
            ("x0 (output)", &*x0, [w, self.frames, FRAME_LEN]),
        ] {
            if batch.shape() != want {
                return Err(ModelError::InputShape {
                    model: "denoiser_step".into(),
                    input: input.into(),
                    expected: want.to_vec(),
                    got: batch.shape().to_vec(),
                });
            }
        }
        self.t.as_mut_slice().fill(t.0 as f32);
        self.guidance.as_mut_slice().fill(guidance);
        match (&mut self.conditioned, conditioned_only) {
            (Some(cond), true) => {
                self.chunks
                    .run(&[x_t, &self.t, music, &self.standing], x0, |ins, out| {
                        cond.run(ins, &mut [out])
                    })
            }
            _ => {
                let plan = &mut self.plan;
                self.chunks.run(
                    &[x_t, &self.t, music, &self.standing, &self.guidance],
                    x0,
                    |ins, out| plan.run(ins, &mut [out]),
                )
            }
        }
    }
}
