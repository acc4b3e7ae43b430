//! The deterministic actor: a fixed-size f32 MLP, `IN → H1 → H2 → OUT`, ReLU hidden layers and
//! an `action_scale · tanh` output (docs/SEMANTICS.md §7: `2·tanh(mean)`).

use crate::{ACT_DIM, Error, OBS_DIM, model, observation::Layout};

/// A dense layer `y = W x + b` with `weight[out][in]` (the row-major layout of the model file
/// and of the JSON interop format; burn stores `[in, out]`, the exporter transposes).
#[derive(Debug, Clone, PartialEq)]
pub struct Dense<const I: usize, const O: usize> {
    /// `weight[o][i]`: the weight from input `i` to output `o`.
    pub weight: [[f32; I]; O],
    /// One bias per output.
    pub bias: [f32; O],
}

impl<const I: usize, const O: usize> Dense<I, O> {
    /// All-zero weights and biases.
    pub const fn zeroed() -> Self {
        Dense { weight: [[0.0; I]; O], bias: [0.0; O] }
    }

    /// `y = W x + b`: each output starts from its bias and adds `w_oi · x_i` from input 0
    /// upwards (the order that defines the bits; nothing is reassociated or fused).
    ///
    /// Eight rows go in lockstep, each in its own accumulator: the same additions in the same
    /// order per row, so the same bits as one row at a time, but eight independent chains keep
    /// the adder busy (a single chain waits out the add latency at every input).
    #[inline]
    pub fn forward(&self, x: &[f32; I], y: &mut [f32; O]) {
        let (rows, rest) = self.weight.as_chunks::<8>();
        let (ys, y_rest) = y.as_chunks_mut::<8>();
        let (bs, b_rest) = self.bias.as_chunks::<8>();
        for ((r8, y8), b8) in rows.iter().zip(ys).zip(bs) {
            let mut acc = *b8;
            for (i, &xi) in x.iter().enumerate() {
                for (a, row) in acc.iter_mut().zip(r8) {
                    *a += row[i] * xi;
                }
            }
            *y8 = acc;
        }
        for ((yo, row), b) in y_rest.iter_mut().zip(rest).zip(b_rest) {
            let mut acc = *b;
            for (w, xi) in row.iter().zip(x) {
                acc += w * xi;
            }
            *yo = acc;
        }
    }

    /// Whether every weight and bias is finite.
    pub fn is_finite(&self) -> bool {
        self.weight.iter().flatten().chain(&self.bias).all(|w| w.is_finite())
    }
}

/// The actor MLP `IN → H1 → H2 → OUT` with ReLU after both hidden layers and
/// `action_scale · tanh` at the output.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp<const IN: usize, const H1: usize, const H2: usize, const OUT: usize> {
    /// Input to first hidden layer.
    pub l1: Dense<IN, H1>,
    /// First to second hidden layer.
    pub l2: Dense<H1, H2>,
    /// Second hidden layer to the pre-tanh mean.
    pub l3: Dense<H2, OUT>,
    /// The output scale: the action is `action_scale · tanh(mean)`.
    pub action_scale: f32,
    /// What the inputs are (its [`width`](Layout::width) is `IN`), recorded in the model file.
    pub observation: Layout,
}

/// The actor of this crate's environment: `IN` inputs (the paper's `OBS_DIM` readings unless
/// said; see [`crate::observation`]) → `H1` → `H2` → one acceleration (`ACT_DIM`).
pub type Actor<const H1: usize, const H2: usize, const IN: usize = OBS_DIM> = Mlp<IN, H1, H2, ACT_DIM>;

/// The paper's actor: `[v, v_lead, d]` → 256 → 256 → acceleration.
pub type PaperActor = Actor<256, 256>;

impl<const IN: usize, const H1: usize, const H2: usize, const OUT: usize> Mlp<IN, H1, H2, OUT> {
    const NONEMPTY: () = assert!(IN > 0 && H1 > 0 && H2 > 0 && OUT > 0, "every layer needs a width");

    /// The shapes of this policy type, as recorded in model files.
    pub const SHAPE: model::Shape = model::Shape::new(IN, H1, H2, OUT);

    /// All-zero weights with the given output scale, for the paper's layout (set
    /// [`Mlp::observation`] for another; decoding a file sets the file's).
    pub const fn zeroed(action_scale: f32) -> Self {
        let () = Self::NONEMPTY;
        Mlp { l1: Dense::zeroed(), l2: Dense::zeroed(), l3: Dense::zeroed(), action_scale, observation: Layout::PAPER }
    }

    /// The pre-tanh mean of the action distribution.
    pub fn mean(&self, x: &[f32; IN]) -> [f32; OUT] {
        let mut h1 = [0.0; H1];
        let mut h2 = [0.0; H2];
        let mut out = [0.0; OUT];
        self.l1.forward(x, &mut h1);
        relu(&mut h1);
        self.l2.forward(&h1, &mut h2);
        relu(&mut h2);
        self.l3.forward(&h2, &mut out);
        out
    }

    /// The deterministic action `action_scale · tanh(mean(x))` (tanh from `libm`).
    pub fn forward(&self, x: &[f32; IN]) -> [f32; OUT] {
        self.mean(x).map(|m| self.action_scale * libm::tanhf(m))
    }

    /// Whether every parameter is finite.
    pub fn is_finite(&self) -> bool {
        self.l1.is_finite() && self.l2.is_finite() && self.l3.is_finite() && self.action_scale.is_finite()
    }

    /// Encodes this policy as an f32 model file into `buf`, returning the bytes written.
    ///
    /// # Errors
    ///
    /// [`Error::BadLayout`] when the layout is not `IN` wide; [`Error::BufferTooSmall`].
    pub fn encode(&self, meta: &model::Metadata<'_>, buf: &mut [u8]) -> Result<usize, Error> {
        if self.observation.width() != IN {
            return Err(Error::BadLayout);
        }
        let mut w = model::Writer::begin(
            buf,
            &model::Header {
                number_format: model::NumberFormat::F32,
                shape: Self::SHAPE,
                action_scale: self.action_scale,
                metadata: *meta,
                observation: self.observation,
            },
        )?;
        w.blob_f32(self.l1.weight.as_flattened());
        w.blob_f32(&self.l1.bias);
        w.blob_f32(self.l2.weight.as_flattened());
        w.blob_f32(&self.l2.bias);
        w.blob_f32(self.l3.weight.as_flattened());
        w.blob_f32(&self.l3.bias);
        w.finish()
    }

    /// Encodes this policy as an f32 model file.
    #[cfg(feature = "alloc")]
    pub fn to_model_bytes(&self, meta: &model::Metadata<'_>) -> Result<alloc::vec::Vec<u8>, Error> {
        model::encode_to_vec(|buf| self.encode(meta, buf))
    }

    /// Decodes an f32 model file into `self` without allocating, returning its header. On error
    /// `self` may hold part of the file's weights.
    pub fn decode_into<'a>(&mut self, bytes: &'a [u8]) -> Result<model::Header<'a>, Error> {
        let (header, mut blobs) = model::parse(bytes)?;
        header.expect(model::NumberFormat::F32, Self::SHAPE)?;
        blobs.read_f32(self.l1.weight.as_flattened_mut())?;
        blobs.read_f32(&mut self.l1.bias)?;
        blobs.read_f32(self.l2.weight.as_flattened_mut())?;
        blobs.read_f32(&mut self.l2.bias)?;
        blobs.read_f32(self.l3.weight.as_flattened_mut())?;
        blobs.read_f32(&mut self.l3.bias)?;
        blobs.finish()?;
        self.action_scale = header.action_scale;
        self.observation = header.observation;
        if !self.is_finite() {
            return Err(Error::BadWeights);
        }
        Ok(header)
    }
}

#[inline]
fn relu(x: &mut [f32]) {
    for v in x {
        *v = libm::fmaxf(*v, 0.0);
    }
}

#[cfg(feature = "alloc")]
mod owned {
    use alloc::{boxed::Box, vec::Vec};

    use super::{Dense, Mlp};
    use crate::{Error, model, model::Shape, observation::Layout};

    /// A layer's activation in the JSON interop format.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
    #[serde(rename_all = "lowercase")]
    pub enum Activation {
        /// `max(0, x)`.
        Relu,
        /// `action_scale · tanh(x)` on the output layer.
        Tanh,
    }

    /// One layer of the JSON interop format.
    #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
    pub struct LayerWeights {
        /// `weight[out][in]`.
        pub weight: Vec<Vec<f32>>,
        /// One bias per output.
        pub bias: Vec<f32>,
        /// The activation after this layer.
        pub activation: Activation,
    }

    /// Owned, variably sized actor weights: the JSON interop layout of docs/SEMANTICS.md §10,
    /// `{"layers": [{"weight": [[out][in]], "bias": [..], "activation": ".."}], "action_scale": 2.0}`.
    #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
    pub struct Weights {
        /// The three layers, input first.
        pub layers: Vec<LayerWeights>,
        /// The output scale.
        pub action_scale: f32,
        /// What the inputs are (absent in the JSON: the paper's `[v, v_lead, d]`).
        #[serde(default, skip_serializing_if = "is_paper")]
        pub observation: Layout,
    }

    fn is_paper(l: &Layout) -> bool {
        l.is_paper()
    }

    fn dense_from<const I: usize, const O: usize>(l: &LayerWeights, d: &mut Dense<I, O>) {
        for (row, src) in d.weight.iter_mut().zip(&l.weight) {
            row.copy_from_slice(src);
        }
        d.bias.copy_from_slice(&l.bias);
    }

    fn layer_of<const I: usize, const O: usize>(d: &Dense<I, O>, activation: Activation) -> LayerWeights {
        LayerWeights { weight: d.weight.iter().map(|r| r.to_vec()).collect(), bias: d.bias.to_vec(), activation }
    }

    impl Weights {
        /// The shapes these weights describe, or `None` when they are not a three-layer MLP
        /// (wrong layer count, ragged rows, a bias of the wrong length, inputs that do not chain).
        pub fn shape(&self) -> Option<Shape> {
            let [a, b, c] = self.layers.as_slice() else {
                return None;
            };
            let dims = |l: &LayerWeights| {
                let o = l.weight.len();
                let i = l.weight.first().map_or(0, Vec::len);
                (o > 0 && i > 0 && l.bias.len() == o && l.weight.iter().all(|r| r.len() == i)).then_some((i, o))
            };
            let ((i1, o1), (i2, o2), (i3, o3)) = (dims(a)?, dims(b)?, dims(c)?);
            (o1 == i2 && o2 == i3).then(|| Shape::new(i1, o1, o2, o3))
        }

        /// Converts into a fixed-size policy, checking shapes, activations (relu, relu, tanh)
        /// and that every number is finite.
        pub fn to_mlp<const IN: usize, const H1: usize, const H2: usize, const OUT: usize>(
            &self,
        ) -> Result<Box<Mlp<IN, H1, H2, OUT>>, Error> {
            let expected = Mlp::<IN, H1, H2, OUT>::SHAPE;
            let found = self.shape().ok_or(Error::Malformed)?;
            if found != expected {
                return Err(Error::ShapeMismatch { found, expected });
            }
            let acts: Vec<Activation> = self.layers.iter().map(|l| l.activation).collect();
            if acts != [Activation::Relu, Activation::Relu, Activation::Tanh] {
                return Err(Error::Malformed);
            }
            let mut m = Box::new(Mlp::zeroed(self.action_scale));
            m.observation = self.observation;
            dense_from(&self.layers[0], &mut m.l1);
            dense_from(&self.layers[1], &mut m.l2);
            dense_from(&self.layers[2], &mut m.l3);
            if !m.is_finite() {
                return Err(Error::BadWeights);
            }
            Ok(m)
        }

        /// Encodes these weights as an f32 model file, whatever their shapes (the same bytes as
        /// [`Mlp::to_model_bytes`] of the fixed-size policy they convert to).
        pub fn to_model_bytes(&self, meta: &model::Metadata<'_>) -> Result<Vec<u8>, Error> {
            let shape = self.shape().ok_or(Error::Malformed)?;
            if shape.input as usize != self.observation.width() {
                return Err(Error::BadLayout);
            }
            if !self.layers.iter().all(|l| l.weight.iter().flatten().chain(&l.bias).all(|w| w.is_finite()))
                || !self.action_scale.is_finite()
            {
                return Err(Error::BadWeights);
            }
            let header = model::Header {
                number_format: model::NumberFormat::F32,
                shape,
                action_scale: self.action_scale,
                metadata: *meta,
                observation: self.observation,
            };
            let flat: Vec<(Vec<f32>, &[f32])> =
                self.layers.iter().map(|l| (l.weight.concat(), l.bias.as_slice())).collect();
            model::encode_to_vec(|buf| {
                let mut w = model::Writer::begin(buf, &header)?;
                for (weight, bias) in &flat {
                    w.blob_f32(weight);
                    w.blob_f32(bias);
                }
                w.finish()
            })
        }

        /// Decodes an f32 model file of any shape into owned weights and its header.
        pub fn from_model_bytes(bytes: &[u8]) -> Result<(Self, model::Header<'_>), Error> {
            let (header, mut blobs) = model::parse(bytes)?;
            if header.number_format != model::NumberFormat::F32 {
                return Err(Error::WrongNumberFormat {
                    found: header.number_format,
                    expected: model::NumberFormat::F32,
                });
            }
            let s = header.shape;
            let dims = [(s.input, s.hidden1), (s.hidden1, s.hidden2), (s.hidden2, s.output)];
            let acts = [Activation::Relu, Activation::Relu, Activation::Tanh];
            let mut layers = Vec::with_capacity(3);
            for ((i, o), activation) in dims.into_iter().zip(acts) {
                let (i, o) = (i as usize, o as usize);
                // A header can claim more weights than the payload holds: check every size
                // against the file's length before allocating (found by the fuzzer: a bias of
                // 2^32 floats).
                let fits = |n: usize| n.saturating_mul(4) <= bytes.len();
                let n = i.checked_mul(o).filter(|&n| fits(n) && fits(o)).ok_or(Error::Malformed)?;
                let mut flat = alloc::vec![0.0f32; n];
                blobs.read_f32(&mut flat)?;
                let mut bias = alloc::vec![0.0f32; o];
                blobs.read_f32(&mut bias)?;
                let weight = if i == 0 { Vec::new() } else { flat.chunks(i).map(<[f32]>::to_vec).collect() };
                layers.push(LayerWeights { weight, bias, activation });
            }
            blobs.finish()?;
            let w = Weights { layers, action_scale: header.action_scale, observation: header.observation };
            if w.shape() != Some(s) {
                return Err(Error::Malformed);
            }
            Ok((w, header))
        }

        /// The weights of a fixed-size policy.
        pub fn from_mlp<const IN: usize, const H1: usize, const H2: usize, const OUT: usize>(
            m: &Mlp<IN, H1, H2, OUT>,
        ) -> Self {
            Weights {
                layers: alloc::vec![
                    layer_of(&m.l1, Activation::Relu),
                    layer_of(&m.l2, Activation::Relu),
                    layer_of(&m.l3, Activation::Tanh)
                ],
                action_scale: m.action_scale,
                observation: m.observation,
            }
        }
    }
}

#[cfg(feature = "alloc")]
pub use owned::{Activation, LayerWeights, Weights};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_rows_give_the_one_row_loops_bits() {
        // 19 rows: two blocks of eight and a remainder of three.
        let mut d = Dense::<37, 19>::zeroed();
        let mut s = 0x51ed_270bu32;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s as f32 / u32::MAX as f32 - 0.5) * 3.0
        };
        d.weight.iter_mut().flatten().for_each(|w| *w = r());
        d.bias.iter_mut().for_each(|b| *b = r());
        for _ in 0..50 {
            let x: [f32; 37] = core::array::from_fn(|_| r() * 40.0);
            let mut y = [0.0; 19];
            d.forward(&x, &mut y);
            for (o, (row, b)) in d.weight.iter().zip(&d.bias).enumerate() {
                let mut acc = *b;
                for (w, xi) in row.iter().zip(&x) {
                    acc += w * xi;
                }
                assert_eq!(y[o].to_bits(), acc.to_bits(), "row {o}");
            }
        }
    }

    #[test]
    fn forward_by_hand() {
        let mut m = Mlp::<2, 2, 1, 1>::zeroed(2.0);
        m.l1.weight = [[1.0, 0.0], [0.0, -1.0]];
        m.l1.bias = [0.0, 0.5];
        m.l2.weight = [[1.0, 1.0]];
        m.l2.bias = [0.0];
        m.l3.weight = [[0.5]];
        m.l3.bias = [0.1];
        // x = [1, 2]: h1 = relu([1, -1.5]) = [1, 0]; h2 = [1]; mean = 0.6
        let mean = m.mean(&[1.0, 2.0]);
        assert!((mean[0] - 0.6).abs() < 1e-7);
        assert_eq!(m.forward(&[1.0, 2.0]), [2.0 * libm::tanhf(mean[0])]);
        // the output is bounded by the scale
        m.l3.bias = [1e6];
        assert_eq!(m.forward(&[0.0, 0.0]), [2.0]);
    }
}
