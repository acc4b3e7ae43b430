//! Export of the deterministic actor: the flat actor of [`crate::state::SacState`] (burn's
//! `[in, out]` weight layout) → acc-core's [`Weights`] → model file, and the JSON interop format
//! (docs/SEMANTICS.md §10) both ways.

use std::path::Path;

use acc_core::{
    model::Metadata,
    policy::{Activation, LayerWeights, Weights},
};

use crate::{
    Error, Result,
    layout::{ActorLayout, Dense},
};

/// One layer as acc-core's `weight[out][in]`: the flat vector stores `weight[in][out]`, so
/// transpose.
fn layer(params: &[f32], l: &Dense, activation: Activation) -> LayerWeights {
    let w = &params[l.weight()];
    let weight = (0..l.d_out).map(|o| (0..l.d_in).map(|i| w[i * l.d_out + o]).collect()).collect();
    LayerWeights { weight, bias: params[l.bias()].to_vec(), activation }
}

/// The deterministic path of the actor `params` laid out as `layout` (`l1`, `l2`, the mean
/// head; the log-std head is dropped), with output `action_scale · tanh(mean)`.
pub fn actor_weights(params: &[f32], layout: &ActorLayout, action_scale: f32) -> Weights {
    Weights {
        layers: vec![
            layer(params, &layout.l1, Activation::Relu),
            layer(params, &layout.l2, Activation::Relu),
            layer(params, &layout.mean, Activation::Tanh),
        ],
        action_scale,
    }
}

/// Reads the JSON interop format and encodes it as an f32 model file.
pub fn import_json(path: &Path, meta: &Metadata<'_>) -> Result<Vec<u8>> {
    let text =
        std::fs::read_to_string(path).map_err(|e| Error::BadWeights { path: path.into(), message: e.to_string() })?;
    let weights: Weights = serde_json::from_str(&text)
        .map_err(|e| Error::BadWeights { path: path.into(), message: format!("not the weights JSON layout: {e}") })?;
    check_weights(&weights).map_err(|message| Error::BadWeights { path: path.into(), message })?;
    Ok(weights.to_model_bytes(meta)?)
}

/// Checks that weights are a three-layer relu, relu, tanh MLP on 3 observations with 1 action.
pub fn check_weights(w: &Weights) -> std::result::Result<(), String> {
    let shape = w
        .shape()
        .ok_or("expected three layers whose rows have equal lengths, biases one per output, and widths that chain")?;
    if shape.input != 3 || shape.output != 1 {
        return Err(format!("shape {shape}: the actor takes 3 observations and gives 1 action"));
    }
    let acts: Vec<_> = w.layers.iter().map(|l| l.activation).collect();
    if acts != [Activation::Relu, Activation::Relu, Activation::Tanh] {
        return Err(format!("activations {acts:?}: expected relu, relu, tanh"));
    }
    Ok(())
}
