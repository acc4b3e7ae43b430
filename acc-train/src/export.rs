//! Export of the deterministic actor: burn's `Actor` → acc-core's [`Weights`] → model file, and
//! the JSON interop format (docs/SEMANTICS.md §10) both ways.

use std::path::Path;

use acc_core::{
    model::Metadata,
    policy::{Activation, LayerWeights, Weights},
};
use burn::{nn::Linear, tensor::Tensor};

use crate::{Error, Result, sac::Actor};

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.inner().into_data().convert::<f32>().try_to_vec::<f32>().expect("f32 tensor data")
}

/// One burn layer as acc-core's `weight[out][in]`: burn stores `weight[in][out]`, so transpose.
fn layer(l: &Linear, activation: Activation) -> LayerWeights {
    let [d_in, d_out] = l.weight.val().dims();
    let w = values(l.weight.val());
    let weight = (0..d_out).map(|o| (0..d_in).map(|i| w[i * d_out + o]).collect()).collect();
    let bias = l.bias.as_ref().map_or_else(|| vec![0.0; d_out], |b| values(b.val()));
    LayerWeights { weight, bias, activation }
}

/// The deterministic path of the actor (`l1`, `l2`, the mean head; the log-std head is dropped)
/// with output `action_scale · tanh(mean)`.
pub fn actor_weights(actor: &Actor, action_scale: f32) -> Weights {
    Weights {
        layers: vec![
            layer(&actor.l1, Activation::Relu),
            layer(&actor.l2, Activation::Relu),
            layer(&actor.mean, Activation::Tanh),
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
