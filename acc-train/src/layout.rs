//! Where each layer's weight and bias live in a network's one flat parameter vector: the
//! layout of [`crate::state::SacState`], which both engines read and write.
//!
//! The order is burn's visit order (for each layer: the weight, then the bias), and a weight is
//! stored as burn stores it, `weight[in][out]` row-major. So a network's parameters, cut by
//! [`NetLayout::split`], are the parameters of the burn module in the order burn visits them
//! (a test in [`crate::engines::burn`] fails, naming the parameter, if a burn upgrade changed that).

/// One dense layer's place in a flat parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dense {
    /// Inputs.
    pub d_in: usize,
    /// Outputs.
    pub d_out: usize,
    /// Offset of `weight[in][out]` (row-major, `d_in · d_out` values).
    pub w: usize,
    /// Offset of `bias[out]`.
    pub b: usize,
}

impl Dense {
    /// The weight's range in the flat vector.
    pub fn weight(&self) -> std::ops::Range<usize> {
        self.w..self.w + self.d_in * self.d_out
    }

    /// The bias's range in the flat vector.
    pub fn bias(&self) -> std::ops::Range<usize> {
        self.b..self.b + self.d_out
    }
}

/// Hands out consecutive layers.
#[derive(Debug, Clone, Default)]
pub struct NetLayout {
    len: usize,
    layers: Vec<Dense>,
}

impl NetLayout {
    /// The next layer, `d_in → d_out`.
    pub fn dense(&mut self, d_in: usize, d_out: usize) -> Dense {
        let w = self.len;
        let b = w + d_in * d_out;
        self.len = b + d_out;
        let layer = Dense { d_in, d_out, w, b };
        self.layers.push(layer);
        layer
    }

    /// The layers, in order.
    pub fn layers(&self) -> &[Dense] {
        &self.layers
    }

    /// Values in the whole vector.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no layer was added.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// `flat` cut into its parameters in visit order (weight, bias, weight, bias, ...).
    pub fn split(&self, flat: &[f32]) -> Vec<Vec<f32>> {
        self.layers.iter().flat_map(|l| [flat[l.weight()].to_vec(), flat[l.bias()].to_vec()]).collect()
    }
}

/// The actor's layers: `obs → h1 → h2 → {mean, log_std}`.
#[derive(Debug, Clone, Copy)]
pub struct ActorLayout {
    /// Observation to first hidden layer.
    pub l1: Dense,
    /// First to second hidden layer.
    pub l2: Dense,
    /// Mean head.
    pub mean: Dense,
    /// Log-std head.
    pub log_std: Dense,
}

/// One critic's layers: `[obs, a] → h1 → h2 → Q`.
#[derive(Debug, Clone, Copy)]
pub struct CriticLayout {
    /// Input to first hidden layer.
    pub l1: Dense,
    /// First to second hidden layer.
    pub l2: Dense,
    /// Second hidden layer to the value.
    pub out: Dense,
}

impl ActorLayout {
    /// The layout and its vector's bookkeeping for `obs` inputs and hidden widths `h1`, `h2`.
    pub fn new(obs: usize, h1: usize, h2: usize) -> (Self, NetLayout) {
        let mut n = NetLayout::default();
        let l = ActorLayout {
            l1: n.dense(obs, h1),
            l2: n.dense(h1, h2),
            mean: n.dense(h2, acc_core::ACT_DIM),
            log_std: n.dense(h2, acc_core::ACT_DIM),
        };
        (l, n)
    }
}

impl CriticLayout {
    /// Both critics of the twin (`q1` then `q2`, one vector) for `obs` inputs and hidden widths
    /// `h1`, `h2`.
    pub fn twin(obs: usize, h1: usize, h2: usize) -> ([Self; 2], NetLayout) {
        let mut n = NetLayout::default();
        let one = |n: &mut NetLayout| CriticLayout {
            l1: n.dense(obs + acc_core::ACT_DIM, h1),
            l2: n.dense(h1, h2),
            out: n.dense(h2, 1),
        };
        let q1 = one(&mut n);
        let q2 = one(&mut n);
        ([q1, q2], n)
    }
}
