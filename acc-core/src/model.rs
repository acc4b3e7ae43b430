//! The model file: a versioned, checksummed container for a policy's weights (docs/SEMANTICS.md §8).
//!
//! ```text
//! offset  size  field
//! 0       4     magic "ACCP"
//! 4       2     format version, u16 little-endian (this reader: 1 to 3)
//! 6       4     payload length L, u32 little-endian
//! 10      L     payload: postcard(Header); in version 2 then the layout as postcard
//!               (lead_history: u8, previous_command: bool), in version 3 as
//!               (lead_history: u8, previous_command: bool, filters: bool); then the tensors,
//!               each as postcard bytes (LEB128 length, then the raw little-endian values)
//! 10+L    4     CRC-32/ISO-HDLC (the zlib / PNG CRC) of bytes [0, 10+L), u32 little-endian
//! ```
//!
//! The [`Header`] records the number format, the four layer widths, the output scale, the
//! training metadata (schedule, seeds, steps, the resolved config as TOML text) and the
//! observation [`Layout`]. Version 1 has no layout field: its policies see the paper's
//! `[v, v_lead, d]`; version 2's layout has no filters field. A writer writes the oldest version
//! that can say the layout: 1 for the paper's, 2 for one without the lead-speed filters, 3 for one
//! with them. So every file written before a version existed stays byte-identical, and an older
//! reader refuses a richer policy by its version instead of feeding it the wrong inputs.
//!
//! * f32 tensors: `W1[H1][IN]`, `b1[H1]`, `W2[H2][H1]`, `b2[H2]`, `W3[OUT][H2]`, `b3[OUT]`.
//! * int8 tensors: see [`crate::quant`].
//!
//! Reading checks, in order: length, magic, version, payload length, CRC, payload decoding,
//! number format, shapes, tensor sizes and trailing payload. Every failure is an [`Error`]
//! variant, never a panic; the CRC makes every single-bit flip detectable.

use core::fmt;

use serde::{Deserialize, Serialize};

use crate::{Error, observation::Layout};

/// The first four bytes of every model file.
pub const MAGIC: [u8; 4] = *b"ACCP";
/// The newest format version this crate writes and reads: layouts with the lead-speed filters
/// (the others are written as [`PAPER_VERSION`] or [`HISTORY_VERSION`]).
pub const FORMAT_VERSION: u16 = 3;
/// The version of files whose layout has no filters: `(lead_history, previous_command)`.
pub const HISTORY_VERSION: u16 = 2;
/// The version of files whose policy sees the paper's `[v, v_lead, d]`: no layout field.
pub const PAPER_VERSION: u16 = 1;
/// Bytes before the payload: magic, version, payload length.
pub const PREFIX_LEN: usize = 10;
/// Bytes of the trailing checksum.
pub const CRC_LEN: usize = 4;

const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// The number format of a model file's weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum NumberFormat {
    /// IEEE-754 single precision throughout.
    F32,
    /// Integer-only: int8 weights, int32 biases, int16 activations (see [`crate::quant`]). Files
    /// of this format still decode (each first-layer weight widened, the same integers); the
    /// quantiser writes [`NumberFormat::Q8Wide`].
    Q8,
    /// Integer-only as [`NumberFormat::Q8`], the first layer's weights `i16` (each row's
    /// magnitudes summing to at most [`crate::quant::infer::ROW_L1_MAX`]).
    Q8Wide,
}

impl NumberFormat {
    /// Whether the weights are integers (a quantised policy's file).
    pub fn is_quantised(self) -> bool {
        matches!(self, NumberFormat::Q8 | NumberFormat::Q8Wide)
    }
}

impl fmt::Display for NumberFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            NumberFormat::F32 => "f32",
            NumberFormat::Q8 => "int8 (quantised)",
            NumberFormat::Q8Wide => "int8, first layer int16 (quantised)",
        })
    }
}

/// Layer widths `input → hidden1 → hidden2 → output`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shape {
    /// Observation width.
    pub input: u32,
    /// First hidden layer width.
    pub hidden1: u32,
    /// Second hidden layer width.
    pub hidden2: u32,
    /// Action width.
    pub output: u32,
}

impl Shape {
    /// A shape from `usize` widths (saturating at `u32::MAX`).
    pub const fn new(input: usize, hidden1: usize, hidden2: usize, output: usize) -> Self {
        const fn w(x: usize) -> u32 {
            if x > u32::MAX as usize { u32::MAX } else { x as u32 }
        }
        Shape { input: w(input), hidden1: w(hidden1), hidden2: w(hidden2), output: w(output) }
    }
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}→{}→{}→{}", self.input, self.hidden1, self.hidden2, self.output)
    }
}

/// Training metadata carried by a model file. Strings borrow from the file's bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Metadata<'a> {
    /// The training schedule (`curriculum`, `anti`, `baseline`, `mixed`, a phase list...).
    pub schedule: &'a str,
    /// The training seed.
    pub seed: u64,
    /// The profile seed of the training profiles (or 0 when profiles came from CSV files).
    pub profile_seed: u64,
    /// Environment steps trained.
    pub steps: u64,
    /// The fully resolved training configuration, as TOML text (may be empty).
    pub config: &'a str,
}

/// Everything in a model file but the tensors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Header<'a> {
    /// The weights' number format.
    pub number_format: NumberFormat,
    /// The layer widths.
    pub shape: Shape,
    /// The output scale of `action_scale · tanh` (m/s²).
    pub action_scale: f32,
    /// Training metadata.
    #[serde(borrow)]
    pub metadata: Metadata<'a>,
    /// What the policy sees. Not part of the postcard header: versions 2 and 3 write it after the
    /// header, version 1 implies [`Layout::PAPER`].
    #[serde(skip)]
    pub observation: Layout,
}

impl Header<'_> {
    /// Checks the number format and the shapes against what a reader was built for.
    pub fn expect(&self, format: NumberFormat, shape: Shape) -> Result<(), Error> {
        if self.number_format != format {
            return Err(Error::WrongNumberFormat { found: self.number_format, expected: format });
        }
        self.expect_shape(shape)
    }

    /// Checks that the file holds a quantised policy (either integer format) of shape `shape`.
    pub fn expect_quantised(&self, shape: Shape) -> Result<(), Error> {
        if !self.number_format.is_quantised() {
            return Err(Error::WrongNumberFormat { found: self.number_format, expected: NumberFormat::Q8Wide });
        }
        self.expect_shape(shape)
    }

    fn expect_shape(&self, shape: Shape) -> Result<(), Error> {
        if self.shape != shape {
            return Err(Error::ShapeMismatch { found: self.shape, expected: shape });
        }
        Ok(())
    }

    /// The version this header is written as: [`PAPER_VERSION`] for the paper's layout,
    /// [`HISTORY_VERSION`] for another without the filters, else [`FORMAT_VERSION`].
    pub fn version(&self) -> u16 {
        match (self.observation.is_paper(), self.observation.filters()) {
            (true, _) => PAPER_VERSION,
            (false, false) => HISTORY_VERSION,
            (false, true) => FORMAT_VERSION,
        }
    }
}

/// Checks the container (length, magic, version, CRC) and decodes the header; the tensors
/// follow in the returned [`Blobs`].
pub fn parse(bytes: &[u8]) -> Result<(Header<'_>, Blobs<'_>), Error> {
    let magic = bytes.get(0..4).ok_or(Error::Truncated)?;
    if magic != MAGIC {
        return Err(Error::BadMagic);
    }
    let version = u16::from_le_bytes(array(bytes, 4).ok_or(Error::Truncated)?);
    if !(PAPER_VERSION..=FORMAT_VERSION).contains(&version) {
        return Err(Error::UnsupportedVersion(version));
    }
    let len = u32::from_le_bytes(array(bytes, 6).ok_or(Error::Truncated)?) as usize;
    let body_end = PREFIX_LEN.checked_add(len).ok_or(Error::Truncated)?;
    let total = body_end.checked_add(CRC_LEN).ok_or(Error::Truncated)?;
    if bytes.len() < total {
        return Err(Error::Truncated);
    }
    if bytes.len() > total {
        return Err(Error::TrailingBytes(bytes.len() - total));
    }
    let stored = u32::from_le_bytes(array(bytes, body_end).ok_or(Error::Truncated)?);
    let body = bytes.get(..body_end).ok_or(Error::Truncated)?;
    let computed = CRC.checksum(body);
    if stored != computed {
        return Err(Error::BadCrc { stored, computed });
    }
    let payload = body.get(PREFIX_LEN..).ok_or(Error::Truncated)?;
    let (mut header, mut rest): (Header<'_>, _) = postcard::take_from_bytes(payload).map_err(|_| Error::Malformed)?;
    if version != PAPER_VERSION {
        let ((k, prev, filters), after) = if version == HISTORY_VERSION {
            let ((k, prev), after): ((u8, bool), _) = postcard::take_from_bytes(rest).map_err(|_| Error::Malformed)?;
            ((k, prev, false), after)
        } else {
            postcard::take_from_bytes(rest).map_err(|_| Error::Malformed)?
        };
        let layout = Layout::new(usize::from(k), filters, prev)?;
        // A layout is only written in the oldest version that can say it, so no other is
        // accepted either: one policy, one encoding.
        if (Header { observation: layout, ..header }).version() != version {
            return Err(Error::BadLayout);
        }
        (header.observation, rest) = (layout, after);
    }
    if header.shape.input as usize != header.observation.width() {
        return Err(Error::BadLayout);
    }
    Ok((header, Blobs { rest }))
}

/// Reads only the header of a model file (after the container checks).
pub fn read_header(bytes: &[u8]) -> Result<Header<'_>, Error> {
    parse(bytes).map(|(h, _)| h)
}

fn array<const N: usize>(bytes: &[u8], at: usize) -> Option<[u8; N]> {
    bytes.get(at..at.checked_add(N)?)?.try_into().ok()
}

/// The tensors of a model file, read in order.
#[derive(Debug, Clone)]
pub struct Blobs<'a> {
    rest: &'a [u8],
}

impl<'a> Blobs<'a> {
    /// The next tensor's raw bytes, which must be exactly `len` long.
    pub fn next(&mut self, len: usize) -> Result<&'a [u8], Error> {
        let (blob, rest): (&'a [u8], _) = postcard::take_from_bytes(self.rest).map_err(|_| Error::Malformed)?;
        if blob.len() != len {
            return Err(Error::Malformed);
        }
        self.rest = rest;
        Ok(blob)
    }

    /// Fills `out` from the next tensor of little-endian `f32`s.
    pub fn read_f32(&mut self, out: &mut [f32]) -> Result<(), Error> {
        let blob = self.next(out.len() * 4)?;
        for (o, c) in out.iter_mut().zip(blob.chunks_exact(4)) {
            *o = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        }
        Ok(())
    }

    /// Fills `out` from the next tensor of little-endian `i32`s.
    pub fn read_i32(&mut self, out: &mut [i32]) -> Result<(), Error> {
        let blob = self.next(out.len() * 4)?;
        for (o, c) in out.iter_mut().zip(blob.chunks_exact(4)) {
            *o = i32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        }
        Ok(())
    }

    /// Fills `out` from the next tensor of little-endian `i16`s.
    pub fn read_i16(&mut self, out: &mut [i16]) -> Result<(), Error> {
        let blob = self.next(out.len() * 2)?;
        for (o, c) in out.iter_mut().zip(blob.chunks_exact(2)) {
            *o = i16::from_le_bytes([c[0], c[1]]);
        }
        Ok(())
    }

    /// Fills `out` from the next tensor of `i8`s, each widened to `i16`.
    pub fn read_i8_as_i16(&mut self, out: &mut [i16]) -> Result<(), Error> {
        let blob = self.next(out.len())?;
        for (o, &b) in out.iter_mut().zip(blob) {
            *o = i8::from_le_bytes([b]) as i16;
        }
        Ok(())
    }

    /// Fills `out` from the next tensor of `i8`s.
    pub fn read_i8(&mut self, out: &mut [i8]) -> Result<(), Error> {
        let blob = self.next(out.len())?;
        for (o, &b) in out.iter_mut().zip(blob) {
            *o = i8::from_le_bytes([b]);
        }
        Ok(())
    }

    /// Checks that no payload bytes are left.
    pub fn finish(self) -> Result<(), Error> {
        if self.rest.is_empty() { Ok(()) } else { Err(Error::Malformed) }
    }
}

/// Writes a model file into a caller's buffer. Past the buffer's end it keeps counting, so
/// [`Writer::finish`] can say how many bytes were needed.
#[derive(Debug)]
pub struct Writer<'b> {
    buf: &'b mut [u8],
    pos: usize,
}

impl<'b> Writer<'b> {
    /// Starts a file: prefix and header.
    pub fn begin(buf: &'b mut [u8], header: &Header<'_>) -> Result<Self, Error> {
        let mut w = Writer { buf, pos: 0 };
        w.put(&MAGIC);
        w.put(&header.version().to_le_bytes());
        w.put(&[0; 4]);
        w.postcard(header)?;
        let l = header.observation;
        match header.version() {
            PAPER_VERSION => {}
            HISTORY_VERSION => w.postcard(&(l.lead_history() as u8, l.previous_command()))?,
            _ => w.postcard(&(l.lead_history() as u8, l.previous_command(), l.filters()))?,
        }
        Ok(w)
    }

    fn postcard(&mut self, value: &impl Serialize) -> Result<(), Error> {
        let size = postcard::experimental::serialized_size(value).map_err(|_| Error::Malformed)?;
        if let Some(dst) = self.buf.get_mut(self.pos..self.pos + size) {
            postcard::to_slice(value, dst).map_err(|_| Error::Malformed)?;
        }
        self.pos += size;
        Ok(())
    }

    fn put(&mut self, bytes: &[u8]) {
        if let Some(dst) = self.buf.get_mut(self.pos..self.pos + bytes.len()) {
            dst.copy_from_slice(bytes);
        }
        self.pos += bytes.len();
    }

    fn put_len(&mut self, mut n: usize) {
        // postcard's varint: LEB128, seven bits a byte, low bits first.
        loop {
            let byte = (n & 0x7f) as u8;
            n >>= 7;
            if n == 0 {
                self.put(&[byte]);
                break;
            }
            self.put(&[byte | 0x80]);
        }
    }

    /// Appends a tensor of raw bytes.
    pub fn blob(&mut self, bytes: &[u8]) {
        self.put_len(bytes.len());
        self.put(bytes);
    }

    /// Appends a tensor of `f32`s, little-endian.
    pub fn blob_f32(&mut self, values: &[f32]) {
        self.put_len(values.len() * 4);
        for v in values {
            self.put(&v.to_le_bytes());
        }
    }

    /// Appends a tensor of `i32`s, little-endian.
    pub fn blob_i32(&mut self, values: &[i32]) {
        self.put_len(values.len() * 4);
        for v in values {
            self.put(&v.to_le_bytes());
        }
    }

    /// Appends a tensor of `i16`s, little-endian.
    pub fn blob_i16(&mut self, values: &[i16]) {
        self.put_len(values.len() * 2);
        for v in values {
            self.put(&v.to_le_bytes());
        }
    }

    /// Appends a tensor of `i8`s.
    pub fn blob_i8(&mut self, values: &[i8]) {
        self.put_len(values.len());
        for v in values {
            self.put(&v.to_le_bytes());
        }
    }

    /// Writes the payload length and the CRC; returns the file's length.
    pub fn finish(mut self) -> Result<usize, Error> {
        let needed = self.pos + CRC_LEN;
        if needed > self.buf.len() {
            return Err(Error::BufferTooSmall { needed });
        }
        let len = u32::try_from(self.pos - PREFIX_LEN).map_err(|_| Error::BufferTooSmall { needed })?;
        self.buf[6..PREFIX_LEN].copy_from_slice(&len.to_le_bytes());
        let crc = CRC.checksum(&self.buf[..self.pos]);
        self.put(&crc.to_le_bytes());
        Ok(needed)
    }
}

/// Wraps an arbitrary payload in a valid version-1 container (magic, version, length, CRC), so
/// that tests and fuzzers can reach the payload decoder past the checksum.
#[cfg(feature = "alloc")]
pub fn seal(payload: &[u8]) -> alloc::vec::Vec<u8> {
    seal_version(PAPER_VERSION, payload)
}

/// [`seal`] as format version `version`.
#[cfg(feature = "alloc")]
pub fn seal_version(version: u16, payload: &[u8]) -> alloc::vec::Vec<u8> {
    let mut v = alloc::vec::Vec::with_capacity(payload.len() + PREFIX_LEN + CRC_LEN);
    v.extend_from_slice(&MAGIC);
    v.extend_from_slice(&version.to_le_bytes());
    v.extend_from_slice(&u32::try_from(payload.len()).unwrap_or(u32::MAX).to_le_bytes());
    v.extend_from_slice(payload);
    let crc = CRC.checksum(&v);
    v.extend_from_slice(&crc.to_le_bytes());
    v
}

/// Runs an encoder twice, once to size the buffer and once to fill it.
#[cfg(feature = "alloc")]
pub fn encode_to_vec(encode: impl Fn(&mut [u8]) -> Result<usize, Error>) -> Result<alloc::vec::Vec<u8>, Error> {
    let needed = match encode(&mut []) {
        Err(Error::BufferTooSmall { needed }) => needed,
        Ok(n) => n,
        Err(e) => return Err(e),
    };
    let mut buf = alloc::vec![0u8; needed];
    let n = encode(&mut buf)?;
    buf.truncate(n);
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: Header<'static> = Header {
        number_format: NumberFormat::F32,
        shape: Shape { input: 3, hidden1: 16, hidden2: 16, output: 1 },
        action_scale: 2.0,
        metadata: Metadata { schedule: "curriculum", seed: 7, profile_seed: 0, steps: 100, config: "" },
        observation: Layout::PAPER,
    };

    /// A file of four tensors: two f32s, two i32s, two i8s, three raw bytes.
    fn file() -> std::vec::Vec<u8> {
        encode_to_vec(|buf| {
            let mut w = Writer::begin(buf, &HEADER)?;
            w.blob_f32(&[1.5, -2.0]);
            w.blob_i32(&[7, -9]);
            w.blob_i8(&[-3, 4]);
            w.blob(&[1, 2, 3]);
            w.finish()
        })
        .unwrap()
    }

    #[test]
    fn a_written_file_reads_back_tensor_for_tensor() {
        let bytes = file();
        let (header, mut blobs) = parse(&bytes).unwrap();
        assert_eq!(header, HEADER);
        let (mut f, mut i, mut b) = ([0.0f32; 2], [0i32; 2], [0i8; 2]);
        blobs.read_f32(&mut f).unwrap();
        blobs.read_i32(&mut i).unwrap();
        blobs.read_i8(&mut b).unwrap();
        assert_eq!((f, i, b), ([1.5, -2.0], [7, -9], [-3, 4]));
        assert_eq!(blobs.next(3), Ok(&[1u8, 2, 3][..]));
        blobs.finish().unwrap();
        // A tensor of the wrong length, or one left unread, is malformed.
        let (_, mut blobs) = parse(&bytes).unwrap();
        assert_eq!(blobs.read_f32(&mut [0.0; 3]), Err(Error::Malformed));
        let (_, mut blobs) = parse(&bytes).unwrap();
        blobs.read_f32(&mut f).unwrap();
        assert_eq!(blobs.finish(), Err(Error::Malformed));
    }

    #[test]
    fn the_container_names_what_is_wrong() {
        let bytes = file();
        assert_eq!(parse(&bytes[..bytes.len() - 1]).map(|_| ()), Err(Error::Truncated));
        for extra in [1usize, 3] {
            let mut long = bytes.clone();
            long.extend(std::iter::repeat_n(0, extra));
            assert_eq!(parse(&long).map(|_| ()), Err(Error::TrailingBytes(extra)));
        }
        // Writing into too small a buffer says how much is needed: the file's length, 25 bytes
        // short of the four tensors' (each a one-byte length and 8, 8, 2 and 3 bytes).
        let mut small = [0u8; 8];
        let w = Writer::begin(&mut small, &HEADER).unwrap();
        assert_eq!(w.finish(), Err(Error::BufferTooSmall { needed: bytes.len() - 25 }));
    }

    #[test]
    fn the_layout_decides_the_version_and_must_match_the_input_width() {
        let bytes = file();
        assert_eq!(bytes[4..6], PAPER_VERSION.to_le_bytes());
        let rich = Header {
            shape: Shape { input: 7, ..HEADER.shape },
            observation: Layout::new(4, false, true).unwrap(),
            ..HEADER
        };
        let write = |h: &Header<'_>| encode_to_vec(|buf| Writer::begin(buf, h)?.finish()).unwrap();
        let v2 = write(&rich);
        assert_eq!(v2[4..6], HISTORY_VERSION.to_le_bytes());
        assert_eq!(read_header(&v2), Ok(rich));
        // The version-1 header is a prefix of the version-2 one: the same bytes but the layout.
        let v1_of_rich = write(&Header { observation: Layout::PAPER, ..rich });
        assert_eq!(v1_of_rich.len() + 2, v2.len());
        // A width that is not the layout's, a version-2 paper layout, an invalid history.
        assert_eq!(read_header(&v1_of_rich), Err(Error::BadLayout));
        let payload = |v: &[u8]| v[PREFIX_LEN..v.len() - CRC_LEN].to_vec();
        let mut paper_v2 = payload(&write(&HEADER));
        paper_v2.extend([1, 0]); // postcard(Layout::PAPER)
        assert_eq!(read_header(&seal_version(HISTORY_VERSION, &paper_v2)), Err(Error::BadLayout));
        // The layout is the payload's last two bytes, `[lead_history, previous_command]`.
        let mut bad = payload(&v2);
        let n = bad.len();
        assert_eq!(bad[n - 2..], [4, 1]);
        bad[n - 2] = 9;
        assert_eq!(read_header(&seal_version(HISTORY_VERSION, &bad)), Err(Error::BadLayout));
        assert_eq!(read_header(&seal_version(4, &payload(&v2))), Err(Error::UnsupportedVersion(4)));

        // The filters need version 3, whose layout has a third byte; a version-3 file without
        // the filters is never written, so never read.
        let filtered = Header { observation: Layout::from_name("filters+prev").unwrap(), ..rich };
        let v3 = write(&filtered);
        assert_eq!(v3[4..6], FORMAT_VERSION.to_le_bytes());
        assert_eq!(read_header(&v3), Ok(filtered));
        let p3 = payload(&v3);
        assert_eq!(p3[p3.len() - 3..], [1, 1, 1]);
        let mut v3_without = payload(&v2);
        v3_without.push(0);
        assert_eq!(read_header(&seal_version(FORMAT_VERSION, &v3_without)), Err(Error::BadLayout));
        // Read as version 2, the third byte is left over: a width mismatch or trailing data.
        assert!(read_header(&seal_version(HISTORY_VERSION, &p3)).is_err());
    }

    #[test]
    fn formats_and_shapes_print_as_the_errors_show_them() {
        assert_eq!(std::format!("{}", NumberFormat::F32), "f32");
        assert_eq!(std::format!("{}", NumberFormat::Q8), "int8 (quantised)");
        assert_eq!(std::format!("{}", HEADER.shape), "3→16→16→1");
    }
}
