//! Adam state between burn's [`ModuleOptimizer`] and the fused engine's [`FlatAdam`].
//!
//! burn keeps a module optimiser's per-parameter states private; what it exposes is the step.
//! So the bridge steps the module once with two tiny optimisers whose state type is burn's own
//! `AdamState` (so the record, and a checkpoint's bytes, are exactly those of
//! [`crate::adam::FlushingAdam`]): `Extract` reads each parameter's state as the step visits it
//! (in the module's visit order, the fused layout's order), `Inject` hands each one a state
//! built from the flat moments. Neither changes a parameter.

use std::sync::{Arc, Mutex};

use burn::{
    module::{Module, ModuleVisitor, Param},
    optim::{AdamState, AdaptiveMomentumState, GradientsParams, LearningRate, ModuleOptimizer, Optimizer},
    tensor::{Device, Tensor, TensorData},
};

use super::{adam::FlatAdam, layout::split};

/// One parameter's state as the bridge carries it: `(time, moment_1, moment_2)`.
type Moments = (usize, Vec<f32>, Vec<f32>);

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec::<f32>().expect("f32 tensor data")
}

/// Records the state of every parameter it is asked to step, and leaves the parameter as it is.
#[derive(Clone, Default)]
struct Extract(Arc<Mutex<Vec<Option<Moments>>>>);

impl Optimizer for Extract {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        _lr: LearningRate,
        tensor: Tensor<D>,
        _grad: Tensor<D>,
        state: Option<AdamState<D>>,
    ) -> (Tensor<D>, Option<AdamState<D>>) {
        let seen = state.as_ref().map(|s| {
            let m = &s.momentum;
            (m.time, values(m.moment_1.clone()), values(m.moment_2.clone()))
        });
        self.0.lock().expect("bridge lock").push(seen);
        (tensor, state)
    }

    fn to_device<const D: usize>(state: AdamState<D>, device: &Device) -> AdamState<D> {
        AdamState::new(state.momentum.to_device(device))
    }
}

/// Gives every parameter it is asked to step the next state of its queue (none: no state).
#[derive(Clone, Default)]
struct Inject(Arc<Mutex<std::collections::VecDeque<Option<Moments>>>>);

impl Optimizer for Inject {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        _lr: LearningRate,
        tensor: Tensor<D>,
        _grad: Tensor<D>,
        _state: Option<AdamState<D>>,
    ) -> (Tensor<D>, Option<AdamState<D>>) {
        let next = self.0.lock().expect("bridge lock").pop_front().flatten();
        let state = next.map(|(time, m1, m2)| {
            let device = tensor.device();
            let shape = tensor.shape();
            let t = |v: Vec<f32>| Tensor::<D>::from_data(TensorData::new(v, shape.clone()), &device);
            AdamState::new(AdaptiveMomentumState { time, moment_1: t(m1), moment_2: t(m2), max_moment_2: None })
        });
        (tensor, state)
    }

    fn to_device<const D: usize>(state: AdamState<D>, device: &Device) -> AdamState<D> {
        AdamState::new(state.momentum.to_device(device))
    }
}

/// Gradients (all zero) for every parameter of `module`, through burn's own backward pass, so
/// a step of the module optimiser visits every parameter.
fn zero_grads<M: Module>(module: &M) -> GradientsParams {
    struct Sum(Option<Tensor<1>>);
    impl ModuleVisitor for Sum {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            let s = p.val().sum().mul_scalar(0.0);
            self.0 = Some(match self.0.take() {
                Some(acc) => acc + s,
                None => s,
            });
        }
    }
    let mut sum = Sum(None);
    module.visit(&mut sum);
    let loss = sum.0.expect("a module with parameters");
    GradientsParams::from_grads(loss.backward(), module)
}

/// The flat Adam state of `module` held in burn's optimiser record `bytes`, for a module whose
/// parameters have lengths `segments`.
pub fn flat_from_burn<M: Module>(
    module: &M,
    bytes: burn::tensor::Bytes,
    segments: &[usize],
) -> Result<FlatAdam, String> {
    let ex = Extract::default();
    let mut opt = ModuleOptimizer::from(ex.clone()).from_bytes(bytes).map_err(|e| format!("{e:?}"))?;
    let _ = opt.step(0.0, module.clone(), zero_grads(module));
    let seen = std::mem::take(&mut *ex.0.lock().expect("bridge lock"));
    if seen.len() != segments.len() {
        return Err(format!("{} optimiser states for {} parameters", seen.len(), segments.len()));
    }
    let len = segments.iter().sum();
    if seen.iter().all(Option::is_none) {
        return Ok(FlatAdam::new(len));
    }
    let time = seen.iter().flatten().map(|s| s.0).next().unwrap_or(0);
    let mut flat = FlatAdam { moment_1: Vec::with_capacity(len), moment_2: Vec::with_capacity(len), time };
    for (s, &n) in seen.into_iter().zip(segments) {
        let (t, m1, m2) = s.ok_or("some parameters have an optimiser state and some not")?;
        if t != time || m1.len() != n || m2.len() != n {
            return Err("optimiser states of differing times or sizes".into());
        }
        flat.moment_1.extend(m1);
        flat.moment_2.extend(m2);
    }
    Ok(flat)
}

/// burn's optimiser record bytes for `module` holding the flat state `adam` (parameters of
/// lengths `segments`): the same bytes kind as [`crate::adam::FlushingAdam`]'s.
pub fn burn_from_flat<M: Module>(module: &M, adam: &FlatAdam, segments: &[usize]) -> Result<Vec<u8>, String> {
    let queue = if adam.time == 0 {
        segments.iter().map(|_| None).collect()
    } else {
        split(&adam.moment_1, segments)
            .into_iter()
            .zip(split(&adam.moment_2, segments))
            .map(|(m1, m2)| Some((adam.time, m1, m2)))
            .collect()
    };
    let inject = Inject(Arc::new(Mutex::new(queue)));
    let mut opt = ModuleOptimizer::from(inject);
    let _ = opt.step(0.0, module.clone(), zero_grads(module));
    opt.into_bytes().map(|b| b.to_vec()).map_err(|e| format!("{e:?}"))
}
