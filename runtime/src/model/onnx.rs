//! The one place tract is touched: an ONNX file typed to fixed input shapes, optimised once,
//! with one run state kept and reused for every call.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use tract_onnx::prelude::*;
use tract_onnx::tract_core::runtime::RunOptions;
use tract_onnx::tract_core::tract_linalg::multithread::Executor;

use super::error::ModelError;
use super::manifest::TensorSpec;

/// Threads tract may use for one model's matrix products.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Threads(pub usize);

impl Threads {
    /// One thread: the default, and what a robot's spare core gets.
    pub const ONE: Threads = Threads(1);
}

/// An optimised plan and its reusable state.
pub(crate) struct OnnxPlan {
    name: String,
    path: PathBuf,
    state: TypedSimpleState,
    inputs: Vec<(String, Vec<usize>)>,
    outputs: Vec<(String, Vec<usize>)>,
}

impl std::fmt::Debug for OnnxPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxPlan")
            .field("name", &self.name)
            .field("path", &self.path)
            .field("inputs", &self.inputs)
            .field("outputs", &self.outputs)
            .finish_non_exhaustive()
    }
}

/// tract's error as its cause chain on one line (`{:#}`): its `Debug` form would add a stack
/// backtrace wherever `RUST_BACKTRACE` is set.
fn onnx_error(path: &Path, e: impl std::fmt::Display) -> ModelError {
    ModelError::Onnx {
        path: path.into(),
        reason: format!("{e:#}"),
    }
}

impl OnnxPlan {
    /// Load `path`, fix its inputs to the given concrete shapes (in the manifest's order,
    /// matched to the file's inputs by name), optimise, and spawn the run state.
    pub(crate) fn load(
        name: &str,
        path: &Path,
        inputs: &[(&TensorSpec, Vec<usize>)],
        outputs: &[(&TensorSpec, Vec<usize>)],
        threads: Threads,
    ) -> Result<Self, ModelError> {
        let bytes = std::fs::read(path).map_err(|source| ModelError::Io {
            path: path.into(),
            source,
        })?;
        let mut model = tract_onnx::onnx()
            .model_for_read(&mut bytes.as_slice())
            .map_err(|e| onnx_error(path, e))?;
        let file_inputs: Vec<String> = model
            .input_outlets()
            .map_err(|e| onnx_error(path, e))?
            .iter()
            .map(|o| model.node(o.node).name.clone())
            .collect();
        if file_inputs.len() != inputs.len() {
            return Err(ModelError::Signature {
                path: path.into(),
                what: "inputs".into(),
                expected: format!(
                    "{:?}",
                    inputs.iter().map(|(s, _)| &s.name).collect::<Vec<_>>()
                ),
                found: format!("{file_inputs:?}"),
            });
        }
        // Reorder the file's inputs to the manifest's order so callers pass them by role.
        let mut order = Vec::with_capacity(inputs.len());
        for (spec, _) in inputs {
            let ix = file_inputs
                .iter()
                .position(|n| *n == spec.name)
                .ok_or_else(|| ModelError::Signature {
                    path: path.into(),
                    what: format!("input '{}'", spec.name),
                    expected: "present".into(),
                    found: format!("inputs {file_inputs:?}"),
                })?;
            order.push(model.input_outlets().map_err(|e| onnx_error(path, e))?[ix]);
        }
        model
            .set_input_outlets(&order)
            .map_err(|e| onnx_error(path, e))?;
        for (i, (_, shape)) in inputs.iter().enumerate() {
            model
                .set_input_fact(
                    i,
                    InferenceFact::dt_shape(f32::datum_type(), shape.as_slice()),
                )
                .map_err(|e| onnx_error(path, e))?;
        }
        let file_outputs = model
            .output_outlets()
            .map_err(|e| onnx_error(path, e))?
            .len();
        if file_outputs != outputs.len() {
            return Err(ModelError::Signature {
                path: path.into(),
                what: "outputs".into(),
                expected: format!(
                    "{} ({:?})",
                    outputs.len(),
                    outputs.iter().map(|(s, _)| &s.name).collect::<Vec<_>>()
                ),
                found: format!("{file_outputs}"),
            });
        }
        let typed = model.into_optimized().map_err(|e| onnx_error(path, e))?;
        for (i, (spec, shape)) in outputs.iter().enumerate() {
            let fact = typed.output_fact(i).map_err(|e| onnx_error(path, e))?;
            let found = fact.shape.as_concrete().map(|s| s.to_vec());
            if found.as_deref() != Some(shape.as_slice()) {
                return Err(ModelError::Signature {
                    path: path.into(),
                    what: format!("output '{}' shape", spec.name),
                    expected: format!("{shape:?}"),
                    found: format!("{:?}", fact.shape),
                });
            }
        }
        let options = RunOptions {
            executor: (threads.0 > 1).then(|| Executor::multithread(threads.0)),
            ..RunOptions::default()
        };
        let plan: Arc<TypedSimplePlan> = typed
            .into_runnable_with_options(&options)
            .map_err(|e| onnx_error(path, e))?;
        let state = plan.spawn().map_err(|e| onnx_error(path, e))?;
        Ok(Self {
            name: name.into(),
            path: path.into(),
            state,
            inputs: inputs
                .iter()
                .map(|(s, shape)| (s.name.clone(), shape.clone()))
                .collect(),
            outputs: outputs
                .iter()
                .map(|(s, shape)| (s.name.clone(), shape.clone()))
                .collect(),
        })
    }

    /// The concrete shape of input `i`.
    pub(crate) fn input_shape(&self, i: usize) -> &[usize] {
        &self.inputs[i].1
    }

    /// The concrete shape of output `i`.
    pub(crate) fn output_shape(&self, i: usize) -> &[usize] {
        &self.outputs[i].1
    }

    /// Run on inputs in the manifest's order; each output's floats are written to `outs`.
    pub(crate) fn run(
        &mut self,
        data: &[&[f32]],
        outs: &mut [&mut [f32]],
    ) -> Result<(), ModelError> {
        let mut tensors: TVec<TValue> = TVec::with_capacity(data.len());
        for ((name, shape), d) in self.inputs.iter().zip(data) {
            if d.len() != shape.iter().product::<usize>() {
                return Err(ModelError::InputShape {
                    model: self.name.clone(),
                    input: name.clone(),
                    expected: shape.clone(),
                    got: vec![d.len()],
                });
            }
            let t = Tensor::from_shape::<f32>(shape, d).map_err(|e| self.run_error(e))?;
            tensors.push(t.into());
        }
        let results = self.state.run(tensors).map_err(|e| self.run_error(e))?;
        for ((out, value), (name, shape)) in outs.iter_mut().zip(&results).zip(&self.outputs) {
            let plain = value.try_as_plain_ram().map_err(|e| self.run_error(e))?;
            let view = plain.as_slice::<f32>().map_err(|e| self.run_error(e))?;
            if view.len() != out.len() {
                return Err(ModelError::InputShape {
                    model: self.name.clone(),
                    input: format!("output '{name}'"),
                    expected: shape.clone(),
                    got: vec![out.len()],
                });
            }
            out.copy_from_slice(view);
        }
        Ok(())
    }

    fn run_error(&self, e: impl std::fmt::Display) -> ModelError {
        ModelError::Run {
            model: self.name.clone(),
            reason: format!("{e:#}"),
        }
    }
}
