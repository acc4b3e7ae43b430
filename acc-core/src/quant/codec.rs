//! The quantised model file (number format [`NumberFormat::Q8Wide`]; [`NumberFormat::Q8`] files,
//! whose first layer is `i8`, still decode): encoding and the allocation-free, fully checked
//! decoder.

use super::infer::{self, QDense, QMlp, Requant, Weight};
use crate::{
    Error,
    model::{self, Header, Metadata, NumberFormat},
};

/// How a first layer of `Self` weights is stored: the file's number format and its tensor.
pub trait FirstLayer: Weight {
    /// The number format of a file whose first layer has these weights.
    const FORMAT: NumberFormat;
    /// Appends the first layer's weights.
    fn write(w: &mut model::Writer<'_>, weights: &[Self]);
    /// Fills `out` with the first layer's weights of a file of number format `format`.
    ///
    /// # Errors
    ///
    /// [`Error::WrongNumberFormat`] for a format these weights cannot hold; the tensor's errors.
    fn read(b: &mut model::Blobs<'_>, format: NumberFormat, out: &mut [Self]) -> Result<(), Error>;
}

impl FirstLayer for i8 {
    const FORMAT: NumberFormat = NumberFormat::Q8;
    fn write(w: &mut model::Writer<'_>, weights: &[i8]) {
        w.blob_i8(weights);
    }
    fn read(b: &mut model::Blobs<'_>, format: NumberFormat, out: &mut [i8]) -> Result<(), Error> {
        match format {
            NumberFormat::Q8 => b.read_i8(out),
            found => Err(Error::WrongNumberFormat { found, expected: NumberFormat::Q8 }),
        }
    }
}

impl FirstLayer for i16 {
    const FORMAT: NumberFormat = NumberFormat::Q8Wide;
    fn write(w: &mut model::Writer<'_>, weights: &[i16]) {
        w.blob_i16(weights);
    }
    fn read(b: &mut model::Blobs<'_>, format: NumberFormat, out: &mut [i16]) -> Result<(), Error> {
        match format {
            NumberFormat::Q8 => b.read_i8_as_i16(out),
            _ => b.read_i16(out),
        }
    }
}

impl<const IN: usize, const H1: usize, const H2: usize, const OUT: usize, W1: FirstLayer> QMlp<IN, H1, H2, OUT, W1> {
    /// The shapes of this policy type.
    pub const SHAPE: model::Shape = model::Shape::new(IN, H1, H2, OUT);

    /// Encodes this policy as a quantised model file. The header's `action_scale` records the
    /// float scale (m/s²) for reference; inference uses `action_scale_mm`.
    ///
    /// Tensors: input multipliers (`i32[IN]`), input shifts (`i8[IN]`), then per layer the
    /// weights (`i16[O][I]` in the first layer, `i8[O][I]` in the others), biases (`i32[O]`),
    /// multipliers (`i32[O]`), shifts (`i8[O]`), and last the output scale (`i32[1]`, mm/s²).
    ///
    /// # Errors
    ///
    /// [`Error::BadLayout`] when the layout is not `IN` wide; [`Error::BufferTooSmall`].
    pub fn encode(&self, meta: &Metadata<'_>, buf: &mut [u8]) -> Result<usize, Error> {
        if self.observation.width() != IN {
            return Err(Error::BadLayout);
        }
        let header = Header {
            number_format: W1::FORMAT,
            shape: Self::SHAPE,
            action_scale: self.action_scale_mm as f32 / 1000.0,
            metadata: *meta,
            observation: self.observation,
        };
        let mut w = model::Writer::begin(buf, &header)?;
        w.blob_i32(&self.input.map(|r| r.multiplier));
        w.blob_i8(&self.input.map(|r| r.shift as i8));
        W1::write(&mut w, self.l1.weight.as_flattened());
        encode_requant(&mut w, &self.l1);
        w.blob_i8(self.l2.weight.as_flattened());
        encode_requant(&mut w, &self.l2);
        w.blob_i8(self.l3.weight.as_flattened());
        encode_requant(&mut w, &self.l3);
        w.blob_i32(&[self.action_scale_mm]);
        w.finish()
    }

    /// Encodes into a `Vec`.
    #[cfg(feature = "alloc")]
    pub fn to_model_bytes(&self, meta: &Metadata<'_>) -> Result<alloc::vec::Vec<u8>, Error> {
        model::encode_to_vec(|buf| self.encode(meta, buf))
    }

    /// Decodes a quantised model file into `self` without allocating.
    pub fn decode_into<'a>(&mut self, bytes: &'a [u8]) -> Result<Header<'a>, Error> {
        let (header, mut blobs) = model::parse(bytes)?;
        header.expect_quantised(Self::SHAPE)?;
        let mut mult = [0i32; IN];
        let mut shift = [0i8; IN];
        blobs.read_i32(&mut mult)?;
        blobs.read_i8(&mut shift)?;
        for ((r, m), s) in self.input.iter_mut().zip(mult).zip(shift) {
            *r = checked_requant(m, s)?;
        }
        decode_first_weights(&mut blobs, header.number_format, &mut self.l1)?;
        decode_requant(&mut blobs, &mut self.l1)?;
        decode_i8_weights(&mut blobs, &mut self.l2)?;
        decode_requant(&mut blobs, &mut self.l2)?;
        decode_i8_weights(&mut blobs, &mut self.l3)?;
        decode_requant(&mut blobs, &mut self.l3)?;
        let mut scale = [0i32; 1];
        blobs.read_i32(&mut scale)?;
        blobs.finish()?;
        if !(0..=1 << 16).contains(&scale[0]) {
            return Err(Error::BadWeights);
        }
        self.action_scale_mm = scale[0];
        self.observation = header.observation;
        Ok(header)
    }
}

fn checked_requant(m: i32, s: i8) -> Result<Requant, Error> {
    if m < 0 || !(1..=62).contains(&s) {
        return Err(Error::BadWeights);
    }
    Ok(Requant { multiplier: m, shift: s as u8 })
}

fn encode_requant<const I: usize, const O: usize, W: infer::Weight>(w: &mut model::Writer<'_>, d: &QDense<I, O, W>) {
    w.blob_i32(&d.bias);
    w.blob_i32(&d.multiplier);
    w.blob_i8(&d.shift.map(|s| s as i8));
}

fn decode_first_weights<const I: usize, const O: usize, W: FirstLayer>(
    b: &mut model::Blobs<'_>,
    format: NumberFormat,
    d: &mut QDense<I, O, W>,
) -> Result<(), Error> {
    W::read(b, format, d.weight.as_flattened_mut())?;
    // The accumulator bound behind `ROW_L1_MAX`; the quantiser never writes the type's most
    // negative value.
    for row in &d.weight {
        let l1: i32 = row.iter().map(|&w| w.into().abs()).sum();
        if row.iter().any(|&w| w.into() < -W::MAX) || l1 > infer::ROW_L1_MAX {
            return Err(Error::BadWeights);
        }
    }
    Ok(())
}

fn decode_i8_weights<const I: usize, const O: usize>(
    b: &mut model::Blobs<'_>,
    d: &mut QDense<I, O>,
) -> Result<(), Error> {
    b.read_i8(d.weight.as_flattened_mut())?;
    // The accumulator bound behind `MAX_WIDTH` assumes |w| ≤ 127; the quantiser never writes −128.
    if d.weight.as_flattened().contains(&i8::MIN) {
        return Err(Error::BadWeights);
    }
    Ok(())
}

fn decode_requant<const I: usize, const O: usize, W: infer::Weight>(
    b: &mut model::Blobs<'_>,
    d: &mut QDense<I, O, W>,
) -> Result<(), Error> {
    b.read_i32(&mut d.bias)?;
    if d.bias.iter().any(|v| !(-infer::BIAS_MAX..=infer::BIAS_MAX).contains(v)) {
        return Err(Error::BadWeights);
    }
    let mut mult = [0i32; O];
    let mut shift = [0i8; O];
    b.read_i32(&mut mult)?;
    b.read_i8(&mut shift)?;
    for (o, (m, s)) in mult.into_iter().zip(shift).enumerate() {
        d.set_requant(o, checked_requant(m, s)?);
    }
    Ok(())
}
