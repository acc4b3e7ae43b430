//! Export of the deterministic actor: the flat actor of [`crate::state::SacState`] (burn's
//! `[in, out]` weight layout) → acc-core's [`Weights`] → model file, and the JSON interop format
//! (docs/SEMANTICS.md §10) both ways.

use std::path::Path;

use acc_core::{
    model::Metadata,
    observation::Layout,
    policy::{Activation, LayerWeights, Weights},
};

use crate::{
    Error, Result,
    config::NetworkConfig,
    layout::{ActorLayout, Dense},
    state::Layouts,
};

/// One layer as acc-core's `weight[out][in]`: the flat vector stores `weight[in][out]`, so
/// transpose.
fn layer(params: &[f32], l: &Dense, activation: Activation) -> LayerWeights {
    let w = &params[l.weight()];
    let weight = (0..l.d_out).map(|o| (0..l.d_in).map(|i| w[i * l.d_out + o]).collect()).collect();
    LayerWeights { weight, bias: params[l.bias()].to_vec(), activation }
}

/// The deterministic path of the actor `params` laid out as `layout` (`l1`, `l2`, the mean
/// head; the log-std head is dropped), with output `action_scale · tanh(mean)`, for inputs in
/// the networks' own units.
pub fn actor_weights(params: &[f32], layout: &ActorLayout, action_scale: f32) -> Weights {
    Weights {
        layers: vec![
            layer(params, &layout.l1, Activation::Relu),
            layer(params, &layout.l2, Activation::Relu),
            layer(params, &layout.mean, Activation::Tanh),
        ],
        action_scale,
        observation: Layout::PAPER,
    }
}

/// The deployed actor of a run configured by `c`: [`actor_weights`] with the run's observation
/// layout, and, when the networks trained on scaled inputs, the scaling folded into the first
/// layer (`W' = W / s`, `b' = b − W (m / s)` per input), so that the file takes raw readings.
pub fn deployed_weights(params: &[f32], c: &NetworkConfig) -> Weights {
    let mut w = actor_weights(params, &Layouts::of(c).actor, c.action_scale);
    w.observation = c.observation;
    if c.normalise_inputs {
        let scaling = InputScaling::of(w.observation);
        let l1 = &mut w.layers[0];
        for (row, b) in l1.weight.iter_mut().zip(&mut l1.bias) {
            for (wi, &(m, s)) in row.iter_mut().zip(&scaling.0) {
                *b -= *wi * (m / s);
                *wi /= s;
            }
        }
    }
    w
}

/// The affine scaling `(x − m) / s` of each input of a layout that `normalise_inputs` trains on:
/// speeds and their filters `(x − 10) / 3` (the profiles' mean and difficult amplitude), the gap `(d − 17.5) / 10`
/// (the reset gap; the safe zone is 25 m wide), the command `a / 2` (the action bound).
#[derive(Debug, Clone, PartialEq)]
pub struct InputScaling(pub Vec<(f32, f32)>);

impl InputScaling {
    /// The scaling of every input of `layout`, in its order.
    pub fn of(layout: Layout) -> Self {
        let speed = (10.0, 3.0);
        let mut v = vec![speed, speed, (acc_core::dynamics::INITIAL_GAP, 10.0)];
        v.extend(std::iter::repeat_n(speed, layout.lead_history() - 1));
        if layout.filters() {
            v.extend([speed; acc_core::lead_filters::FILTERS]);
        }
        if layout.previous_command() {
            v.push((0.0, acc_core::dynamics::A_MAX));
        }
        InputScaling(v)
    }

    /// Scales `x` in place.
    pub fn apply(&self, x: &mut [f32]) {
        for (v, &(m, s)) in x.iter_mut().zip(&self.0) {
            *v = (*v - m) / s;
        }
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

/// Checks that weights are a three-layer relu, relu, tanh MLP on the inputs of their observation
/// layout (3 for the paper's) with 1 action.
pub fn check_weights(w: &Weights) -> std::result::Result<(), String> {
    let shape = w
        .shape()
        .ok_or("expected three layers whose rows have equal lengths, biases one per output, and widths that chain")?;
    let width = w.observation.width();
    if shape.input as usize != width || shape.output != 1 {
        return Err(format!(
            "shape {shape}: the actor of observation layout {} takes {width} inputs and gives 1 action",
            w.observation
        ));
    }
    let acts: Vec<_> = w.layers.iter().map(|l| l.activation).collect();
    if acts != [Activation::Relu, Activation::Relu, Activation::Tanh] {
        return Err(format!("activations {acts:?}: expected relu, relu, tanh"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_folded_scaling_gives_the_networks_action_on_raw_readings() {
        let mut c = NetworkConfig::default().with_hidden(16);
        c.observation = acc_core::observation::Layout::from_name("lead4+prev").unwrap();
        c.normalise_inputs = true;
        let layouts = Layouts::of(&c);
        let mut rng = acc_core::random::stream(7, 0);
        let params: Vec<f32> =
            (0..layouts.actor_net.len()).map(|_| acc_core::random::unit_f32_of_u64(&mut rng) - 0.5).collect();
        let folded = deployed_weights(&params, &c).to_mlp::<7, 16, 16, 1>().unwrap();
        let trained = actor_weights(&params, &layouts.actor, c.action_scale).to_mlp::<7, 16, 16, 1>().unwrap();
        assert_eq!(folded.observation, c.observation);
        let scaling = InputScaling::of(c.observation);
        for raw in [[10.0f32, 10.0, 17.5, 10.0, 10.0, 10.0, 0.0], [12.5, 7.25, 8.0, 9.5, 11.0, 6.0, -1.5]] {
            let mut scaled = raw;
            scaling.apply(&mut scaled);
            let (got, want) = (folded.mean(&raw)[0], trained.mean(&scaled)[0]);
            // The folded first layer sums the same terms in another order: f32 rounding only.
            assert!((got - want).abs() < 1e-4 * want.abs().max(1.0), "{got} vs {want}");
        }
        // The JSON interop form names the layout; a file from before the filters existed has
        // no `filters` key and reads as a layout without them.
        let json = serde_json::to_string(&deployed_weights(&params, &c)).unwrap();
        assert!(json.contains(r#""observation":{"lead_history":4,"previous_command":true,"filters":false}"#), "{json}");
        let old = json.replace(r#","filters":false"#, "");
        assert_eq!(serde_json::from_str::<Weights>(&old).unwrap(), deployed_weights(&params, &c));
        let mut f = c.clone();
        f.observation = acc_core::observation::Layout::from_name("filters+prev").unwrap();
        let w = Weights { observation: f.observation, ..deployed_weights(&params, &c) };
        assert_eq!(serde_json::from_str::<Weights>(&serde_json::to_string(&w).unwrap()).unwrap(), w);
        // Without the setting the export is the networks' own weights.
        c.normalise_inputs = false;
        assert_eq!(deployed_weights(&params, &c).layers, actor_weights(&params, &layouts.actor, c.action_scale).layers);
    }
}
