//! The music encoder: a window of raw `pamd features` (35 a frame; the graph normalises them
//! itself) to the memory the denoiser attends to: the music tokens already projected to every
//! denoiser block's cross-attention keys and values (the manifest's `memory` note). The memory
//! does not change over the denoising steps, so it runs once per window.

use super::batch::WindowBatch;
use super::chunks::Chunks;
use super::error::ModelError;
use super::load::{batch_of, expect_shape, plan};
use super::manifest::Manifest;
use super::onnx::{OnnxPlan, Threads};
use crate::features::FEATURE_DIM;

/// Music memory for a batch of windows, `[windows, frames, width]`.
pub type MusicTokens = WindowBatch;

/// The music encoder.
#[derive(Debug)]
pub struct MusicEncoder {
    plan: OnnxPlan,
    chunks: Chunks,
    frames: usize,
    width: usize,
}

impl MusicEncoder {
    /// Load the manifest's `music_encoder` to encode `windows` windows a call.
    pub fn load(manifest: &Manifest, windows: usize, threads: Threads) -> Result<Self, ModelError> {
        let spec = &manifest.graphs.music_encoder;
        let plan = plan(manifest, "music_encoder", spec, windows, 1, 1, threads)?;
        let b = batch_of(&plan);
        expect_shape(
            manifest,
            "graphs.music_encoder.inputs[0].shape".into(),
            &[b, manifest.window, FEATURE_DIM],
            plan.input_shape(0),
        )?;
        let out = plan.output_shape(0);
        if out.len() != 3 || out[0] != b || out[1] != manifest.window {
            return Err(manifest.contract(
                "graphs.music_encoder.outputs[0].shape",
                format!("[{b}, {}, width]", manifest.window),
                format!("{out:?}"),
            ));
        }
        let width = out[2];
        Ok(Self {
            chunks: Chunks::new(b, windows),
            plan,
            frames: manifest.window,
            width,
        })
    }

    /// Floats of memory per frame (for the shipped graphs, blocks x 2 x model width).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Encode `[windows, 150, 35]` raw features.
    pub fn encode(&mut self, features: &WindowBatch) -> Result<MusicTokens, ModelError> {
        let want = [self.chunks.windows(), self.frames, FEATURE_DIM];
        if features.shape() != want {
            return Err(ModelError::InputShape {
                model: "music_encoder".into(),
                input: "features".into(),
                expected: want.to_vec(),
                got: features.shape().to_vec(),
            });
        }
        let mut memory = WindowBatch::zeros(want[0], self.frames, self.width);
        let plan = &mut self.plan;
        self.chunks.run(&[features], &mut memory, |ins, out| {
            plan.run(ins, &mut [out])
        })?;
        Ok(memory)
    }
}
