//! One TFLite network through tract: loaded from bytes, optimised, run on an NHWC float image.

use tract_tflite::prelude::*;

/// What can go wrong loading or running a network, or with a frame.
#[derive(Debug, thiserror::Error)]
pub enum NetworkError {
    /// The model file could not be read or optimised.
    #[error("{network} could not be loaded: {message}")]
    Load { network: &'static str, message: String },
    /// Running it failed.
    #[error("{network} failed to run: {message}")]
    Run { network: &'static str, message: String },
    /// Its outputs are not the ones expected.
    #[error("{network} gave outputs of unexpected sizes")]
    Outputs { network: &'static str },
    /// A frame whose buffer does not hold its pixels.
    #[error("a frame of {width}×{height} px needs {} bytes of RGB, it has {bytes}", width * height * 3)]
    Frame { width: usize, height: usize, bytes: usize },
}

pub(crate) struct Network {
    name: &'static str,
    side_px: usize,
    /// The plan's state, made once and run again for every input.
    state: std::sync::Mutex<TypedSimpleState>,
}

impl std::fmt::Debug for Network {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Network").field("name", &self.name).field("side_px", &self.side_px).finish()
    }
}

impl Network {
    /// `bytes` of a `.tflite` file whose input is 1 × side × side × 3 floats.
    pub(crate) fn load(name: &'static str, bytes: &[u8], side_px: usize) -> Result<Self, NetworkError> {
        let load = |e: TractError| NetworkError::Load { network: name, message: format!("{e:#}") };
        let mut reader = bytes;
        let model = tract_tflite::tflite().model_for_read(&mut reader).map_err(load)?;
        let plan = model.into_optimized().map_err(load)?.into_runnable().map_err(load)?;
        let state = std::sync::Mutex::new(plan.spawn().map_err(load)?);
        Ok(Self { name, side_px, state })
    }

    /// Runs on `input` (side × side × 3 floats, rows top to bottom); every output flattened.
    pub(crate) fn run(&self, input: Vec<f32>) -> Result<Vec<Vec<f32>>, NetworkError> {
        let run = |e: TractError| NetworkError::Run { network: self.name, message: format!("{e:#}") };
        let s = self.side_px;
        let tensor = Tensor::from_shape(&[1, s, s, 3], &input).map_err(run)?;
        let mut state = self.state.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let outputs = state.run(tvec!(tensor.into())).map_err(run)?;
        outputs.iter().map(|o| Ok(o.to_plain_array_view::<f32>().map_err(run)?.iter().copied().collect())).collect()
    }
}
