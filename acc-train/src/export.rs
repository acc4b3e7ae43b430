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
/// layout, and the networks' input transform folded into the first layer, so that the file takes
/// raw readings: the scaling `(z − m)/s` first (`W' = W / s`, `b' = b − W (m / s)` per input),
/// then the relative coordinates `z = R x + r` (`W'' = W' R`, `b'' = b' + W' r`).
pub fn deployed_weights(params: &[f32], c: &NetworkConfig) -> Weights {
    let mut w = actor_weights(params, &Layouts::of(c).actor, c.action_scale);
    w.observation = c.observation;
    let transform = InputTransform::of(c);
    let l1 = &mut w.layers[0];
    if let Some(scaling) = &transform.scaling {
        for (row, b) in l1.weight.iter_mut().zip(&mut l1.bias) {
            for (wi, &(m, s)) in row.iter_mut().zip(&scaling.0) {
                *b -= *wi * (m / s);
                *wi /= s;
            }
        }
    }
    if transform.relative {
        let (s0, h) = spacing();
        let speeds = speed_differences(c.observation);
        for (row, b) in l1.weight.iter_mut().zip(&mut l1.bias) {
            let of_ego: f32 = speeds.clone().map(|i| row[i]).sum::<f32>() + h * row[GAP];
            *b -= row[GAP] * s0;
            row[0] -= of_ego;
        }
    }
    w
}

/// Where the gap is in every layout's inputs (`[v, v_lead, d, …]`).
const GAP: usize = 2;

/// The spacing `s0 + h·v` the relative gap is measured from: the oracle's (`s0` m, `h` s;
/// docs/SEMANTICS.md §7b).
fn spacing() -> (f32, f32) {
    let cth = acc_core::classical::OracleCth::default().cth;
    (cth.standstill_gap, cth.time_headway)
}

/// The inputs of `layout` that are lead speeds (readings or filters): the newest reading, the
/// older ones and the filters.
fn speed_differences(layout: Layout) -> impl Iterator<Item = usize> + Clone {
    let older = GAP + 1..GAP + layout.lead_history();
    let filters = if layout.filters() { acc_core::lead_filters::FILTERS } else { 0 };
    std::iter::once(1).chain(older.clone()).chain(older.end..older.end + filters)
}

/// What the networks see in place of a layout's raw inputs while training: with
/// `relative_inputs`, the lead speeds and filters as differences from the ego speed and the gap
/// as its error from the oracle's spacing (the ego speed and the previous command as read); with
/// `normalise_inputs`, then each input scaled by [`InputScaling`]. The export folds both into the
/// first layer ([`deployed_weights`]).
#[derive(Debug, Clone, PartialEq)]
pub struct InputTransform {
    relative: bool,
    scaling: Option<InputScaling>,
    layout: Layout,
}

impl InputTransform {
    /// The transform of the networks configured by `c`.
    pub fn of(c: &NetworkConfig) -> Self {
        let scaling = c.normalise_inputs.then(|| InputScaling::of(c.observation, c.relative_inputs));
        InputTransform { relative: c.relative_inputs, scaling, layout: c.observation }
    }

    /// Whether the networks see the raw inputs.
    pub fn is_identity(&self) -> bool {
        !self.relative && self.scaling.is_none()
    }

    /// Transforms the raw inputs `x` in place.
    pub fn apply(&self, x: &mut [f32]) {
        if self.relative {
            let (s0, h) = spacing();
            let v = x[0];
            for i in speed_differences(self.layout) {
                x[i] -= v;
            }
            x[GAP] -= s0 + h * v;
        }
        if let Some(s) = &self.scaling {
            s.apply(x);
        }
    }
}

/// The affine scaling `(x − m) / s` of each input of a layout that `normalise_inputs` trains on:
/// speeds and their filters `(x − 10) / 3` (the profiles' mean and difficult amplitude), the gap
/// `(d − 17.5) / 10` (the reset gap; the safe zone is 25 m wide), the command `a / 2` (the action
/// bound). In relative coordinates the lead's speed differences `x / 3` and the gap error `x / 10`
/// (the ego speed and the command as before).
#[derive(Debug, Clone, PartialEq)]
pub struct InputScaling(pub Vec<(f32, f32)>);

impl InputScaling {
    /// The scaling of every input of `layout`, in its order, in relative coordinates when
    /// `relative`.
    pub fn of(layout: Layout, relative: bool) -> Self {
        let speed = (10.0, 3.0);
        let lead = if relative { (0.0, 3.0) } else { speed };
        let gap = if relative { (0.0, 10.0) } else { (acc_core::dynamics::INITIAL_GAP, 10.0) };
        let mut v = vec![speed, lead, gap];
        v.extend(std::iter::repeat_n(lead, layout.lead_history() - 1));
        if layout.filters() {
            v.extend([lead; acc_core::lead_filters::FILTERS]);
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
        let scaling = InputScaling::of(c.observation, false);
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

    /// The relative coordinates of `raw` under `layout` are `by_hand`, and the exported actor
    /// gives on `raw` the trained networks' action on them.
    fn check_relative<const IN: usize>(layout: &str, normalise: bool, raw: [f32; IN], by_hand: [f32; IN]) {
        let mut c = NetworkConfig::default().with_hidden(16);
        c.observation = Layout::from_name(layout).unwrap();
        (c.normalise_inputs, c.relative_inputs) = (normalise, true);
        let layouts = Layouts::of(&c);
        let mut rng = acc_core::random::stream(11, 0);
        let params: Vec<f32> =
            (0..layouts.actor_net.len()).map(|_| acc_core::random::unit_f32_of_u64(&mut rng) - 0.5).collect();
        let folded = deployed_weights(&params, &c).to_mlp::<IN, 16, 16, 1>().unwrap();
        let trained = actor_weights(&params, &layouts.actor, c.action_scale).to_mlp::<IN, 16, 16, 1>().unwrap();
        let transform = InputTransform::of(&c);
        let (mut seen, mut want) = (raw, by_hand);
        transform.apply(&mut seen);
        if let Some(s) = &transform.scaling {
            s.apply(&mut want);
        }
        assert_eq!(seen, want, "{layout}");
        let (got, want) = (folded.mean(&raw)[0], trained.mean(&seen)[0]);
        // The folded first layer sums the same terms in another order: f32 rounding only.
        assert!((got - want).abs() < 1e-4 * want.abs().max(1.0), "{layout}: {got} vs {want}");
    }

    #[test]
    fn the_folded_relative_coordinates_give_the_networks_action_on_raw_readings() {
        // The lead's speeds less the ego speed, the gap less 7.5 m + 1 s · v, the ego speed and
        // the previous command as read.
        let raw = [23.0, 19.5, 31.0, 20.5, 21.0, 18.0, -0.75];
        check_relative("filters+prev", true, raw, [23.0, -3.5, 0.5, -2.5, -2.0, -5.0, -0.75]);
        check_relative("filters+prev", false, raw, [23.0, -3.5, 0.5, -2.5, -2.0, -5.0, -0.75]);
        check_relative("lead3+prev", false, [23.0, 19.5, 31.0, 20.5, 21.0, 1.5], [23.0, -3.5, 0.5, -2.5, -2.0, 1.5]);
        check_relative("paper", true, [5.0, 6.0, 12.5], [5.0, 1.0, 0.0]);
    }
}
