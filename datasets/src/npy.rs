//! The `.npy` format, read with every declared size checked before it is allocated.
//!
//! The header (a Python dict literal: `descr`, `fortran_order`, `shape`) is parsed once; the
//! data must be exactly `shape.product() × itemsize` bytes of what the caller says is available
//! (the file's length, or the npz entry's declared size), and its in-memory size must be within
//! [`ReadLimits::max_array_bytes`]. The data is then read in bounded chunks straight into the
//! typed vector, and a stream longer than declared is an error too.

use std::io::Read;
use std::path::Path;

use ndarray::{ArrayD, IxDyn, ShapeBuilder};

use crate::{Array, DatasetError, ReadLimits, Result};

const MAGIC: &[u8; 6] = b"\x93NUMPY";
/// Longest header accepted (NumPy itself refuses headers over 10 000 bytes by default).
const MAX_HEADER: u64 = 1 << 20;
/// Deepest nesting of tuples/lists accepted in a header.
const MAX_DEPTH: usize = 16;
/// Bytes read per step when filling an array.
const CHUNK: usize = 1 << 16;

/// The element type of an array as the file stores it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Dtype {
    /// `f`, `i`, `u` or `b`.
    kind: u8,
    /// Bytes per element.
    size: usize,
    /// `>` in the descr.
    big_endian: bool,
}

impl Dtype {
    fn parse(descr: &str) -> std::result::Result<Self, String> {
        let unsupported = || format!("dtype '{descr}' is not supported (supported: f8, f4, bool, int8..int64, u1, u2, u4)");
        let bytes = descr.as_bytes();
        let (order, rest) = match bytes.first() {
            Some(c @ (b'<' | b'>' | b'|' | b'=')) => (*c, &descr[1..]),
            _ => (b'=', descr),
        };
        let mut chars = rest.chars();
        let kind = match chars.next() {
            Some(c @ ('f' | 'i' | 'u' | 'b')) => c as u8,
            _ => return Err(unsupported()),
        };
        let size: usize = chars.as_str().parse().map_err(|_| unsupported())?;
        let ok = matches!((kind, size), (b'f', 4 | 8) | (b'i', 1 | 2 | 4 | 8) | (b'u', 1 | 2 | 4) | (b'b', 1));
        if !ok {
            return Err(unsupported());
        }
        if order == b'|' && size > 1 {
            return Err(format!("dtype '{descr}' has no byte order but {size}-byte elements"));
        }
        Ok(Dtype { kind, size, big_endian: order == b'>' || (order == b'=' && cfg!(target_endian = "big")) })
    }

    /// Bytes per element once read (integers are widened to int64).
    fn memory_size(&self) -> usize {
        match (self.kind, self.size) {
            (b'i', _) | (b'u', 2 | 4) => 8,
            _ => self.size,
        }
    }
}

/// What an `.npy` header declares.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Header {
    dtype: Dtype,
    fortran_order: bool,
    shape: Vec<usize>,
}

/// A value of the header's Python literal.
#[derive(Debug, Clone, PartialEq)]
enum Lit {
    Str(String),
    Bool(bool),
    Int(u64),
    Seq(Vec<Lit>),
    Dict(Vec<(Lit, Lit)>),
    None,
}

/// A recursive-descent parser of the Python literals NumPy writes (depth bounded).
struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn ws(&mut self) {
        while self.s.get(self.i).is_some_and(|c| c.is_ascii_whitespace()) {
            self.i += 1;
        }
    }

    fn eat(&mut self, c: u8) -> bool {
        self.ws();
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn value(&mut self, depth: usize) -> std::result::Result<Lit, String> {
        if depth > MAX_DEPTH {
            return Err("header nests too deeply".into());
        }
        self.ws();
        let Some(&c) = self.s.get(self.i) else { return Err("header ends inside a value".into()) };
        match c {
            b'\'' | b'"' => {
                self.i += 1;
                let start = self.i;
                while self.s.get(self.i).is_some_and(|&x| x != c) {
                    self.i += 1;
                }
                if self.i >= self.s.len() {
                    return Err("unterminated string in header".into());
                }
                let text = std::str::from_utf8(&self.s[start..self.i]).map_err(|_| "header string is not UTF-8")?;
                self.i += 1;
                Ok(Lit::Str(text.to_string()))
            }
            b'(' | b'[' => {
                let close = if c == b'(' { b')' } else { b']' };
                self.i += 1;
                let mut items = Vec::new();
                loop {
                    if self.eat(close) {
                        return Ok(Lit::Seq(items));
                    }
                    items.push(self.value(depth + 1)?);
                    if !self.eat(b',') {
                        if self.eat(close) {
                            return Ok(Lit::Seq(items));
                        }
                        return Err("expected ',' or a closing bracket in header".into());
                    }
                }
            }
            b'{' => {
                self.i += 1;
                let mut items = Vec::new();
                loop {
                    if self.eat(b'}') {
                        return Ok(Lit::Dict(items));
                    }
                    let k = self.value(depth + 1)?;
                    if !self.eat(b':') {
                        return Err("expected ':' in header dict".into());
                    }
                    let v = self.value(depth + 1)?;
                    items.push((k, v));
                    if !self.eat(b',') {
                        if self.eat(b'}') {
                            return Ok(Lit::Dict(items));
                        }
                        return Err("expected ',' or '}' in header dict".into());
                    }
                }
            }
            b'0'..=b'9' => {
                let start = self.i;
                while self.s.get(self.i).is_some_and(u8::is_ascii_digit) {
                    self.i += 1;
                }
                let digits = std::str::from_utf8(&self.s[start..self.i]).map_err(|_| "bad number")?;
                let n = digits.parse().map_err(|_| format!("number {digits} in header is too large"))?;
                // Python 2 NumPy wrote long integers as `3L`.
                if self.s.get(self.i) == Some(&b'L') {
                    self.i += 1;
                }
                Ok(Lit::Int(n))
            }
            _ => {
                for (word, lit) in [("True", Lit::Bool(true)), ("False", Lit::Bool(false)), ("None", Lit::None)] {
                    if self.s[self.i..].starts_with(word.as_bytes()) {
                        self.i += word.len();
                        return Ok(lit);
                    }
                }
                Err(format!("unexpected character {:?} in header", char::from(c)))
            }
        }
    }
}

fn parse_header(text: &[u8]) -> std::result::Result<Header, String> {
    let mut p = Parser { s: text, i: 0 };
    let Lit::Dict(items) = p.value(0)? else { return Err("header is not a dict".into()) };
    p.ws();
    if p.i != text.len() {
        return Err("trailing characters after the header dict".into());
    }
    let get = |name: &str| {
        items.iter().find(|(k, _)| matches!(k, Lit::Str(s) if s == name)).map(|(_, v)| v).ok_or_else(|| format!("header has no '{name}'"))
    };
    let dtype = match get("descr")? {
        Lit::Str(d) => Dtype::parse(d)?,
        _ => return Err("structured dtypes are not supported (descr is not a string)".into()),
    };
    let fortran_order = match get("fortran_order")? {
        Lit::Bool(b) => *b,
        _ => return Err("fortran_order is not True/False".into()),
    };
    let shape = match get("shape")? {
        Lit::Seq(dims) => dims
            .iter()
            .map(|d| match d {
                Lit::Int(n) => usize::try_from(*n).map_err(|_| format!("dimension {n} is too large")),
                _ => Err("shape holds a non-integer".to_string()),
            })
            .collect::<std::result::Result<Vec<_>, _>>()?,
        _ => return Err("shape is not a tuple".into()),
    };
    Ok(Header { dtype, fortran_order, shape })
}

/// What an `.npy` header declares, as `read_npy_header` reports it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NpyHeader {
    /// NumPy's dtype name (`float32`, `uint8`, `bool`, `int64`, ...).
    pub dtype: &'static str,
    /// The shape.
    pub shape: Vec<usize>,
}

impl Dtype {
    /// NumPy's name of the dtype as stored.
    fn name(&self) -> &'static str {
        match (self.kind, self.size) {
            (b'f', 8) => "float64",
            (b'f', 4) => "float32",
            (b'b', _) => "bool",
            (b'i', 1) => "int8",
            (b'i', 2) => "int16",
            (b'i', 4) => "int32",
            (b'i', _) => "int64",
            (b'u', 1) => "uint8",
            (b'u', 2) => "uint16",
            _ => "uint32",
        }
    }
}

/// Reads only the header of an `.npy` stream (`available` bytes at most, as [`read_npy`]).
pub(crate) fn read_npy_header<R: Read>(r: &mut R, available: u64, file: &Path, key: &str) -> Result<NpyHeader> {
    let (header, _) = read_header(r, available, file, key)?;
    Ok(NpyHeader { dtype: header.dtype.name(), shape: header.shape })
}

/// An `.npy` header as the frame mapper needs it: dtype name, order, shape.
pub(crate) struct HeaderOf {
    /// NumPy's dtype name.
    pub dtype: &'static str,
    /// `fortran_order`.
    pub fortran_order: bool,
    /// The shape.
    pub shape: Vec<usize>,
}

/// Reads the header of an `.npy` stream and returns it with the number of bytes it took.
pub(crate) fn read_header_of<R: Read>(r: &mut R, available: u64, file: &Path, key: &str) -> Result<(HeaderOf, u64)> {
    let (h, len) = read_header(r, available, file, key)?;
    Ok((HeaderOf { dtype: h.dtype.name(), fortran_order: h.fortran_order, shape: h.shape }, len))
}

/// The `.npy` header of a stream and the number of bytes it took.
fn read_header<R: Read>(r: &mut R, available: u64, file: &Path, key: &str) -> Result<(Header, u64)> {
    let fmt = |message: String| DatasetError::Format { path: file.to_path_buf(), message: format!("array '{key}': {message}") };
    let io = |e: std::io::Error| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            fmt("the data ends early (truncated or corrupt)".into())
        } else {
            fmt(e.to_string())
        }
    };
    let mut prefix = [0u8; 8];
    if available < 10 {
        return Err(fmt(format!("{available} bytes is too short for an .npy header")));
    }
    r.read_exact(&mut prefix).map_err(io)?;
    if &prefix[..6] != MAGIC {
        return Err(fmt("no .npy magic (\\x93NUMPY) at the start".into()));
    }
    let (len_bytes, header_len) = match prefix[6] {
        1 => {
            let mut b = [0u8; 2];
            r.read_exact(&mut b).map_err(io)?;
            (2u64, u64::from(u16::from_le_bytes(b)))
        }
        2 | 3 => {
            let mut b = [0u8; 4];
            r.read_exact(&mut b).map_err(io)?;
            (4u64, u64::from(u32::from_le_bytes(b)))
        }
        v => return Err(fmt(format!(".npy format version {v}.{} is not supported", prefix[7]))),
    };
    let header_total = 8 + len_bytes + header_len;
    if header_len > MAX_HEADER || header_total > available {
        return Err(fmt(format!("header declares {header_len} bytes, but {available} bytes are available")));
    }
    let mut text = vec![0u8; header_len as usize];
    r.read_exact(&mut text).map_err(io)?;
    Ok((parse_header(&text).map_err(fmt)?, header_total))
}

/// Reads one `.npy` stream of which at most `available` bytes may be consumed (the file's length
/// or the npz entry's declared size), all of which must belong to the array. `file` and `key`
/// name it in errors.
pub(crate) fn read_npy<R: Read>(r: &mut R, available: u64, file: &Path, key: &str, limits: &ReadLimits) -> Result<Array> {
    let fmt = |message: String| DatasetError::Format { path: file.to_path_buf(), message: format!("array '{key}': {message}") };
    let io = |e: std::io::Error| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            fmt("the data ends early (truncated or corrupt)".into())
        } else {
            fmt(e.to_string())
        }
    };
    let (header, header_total) = read_header(r, available, file, key)?;
    let size_err = |declared: u64, what: &str, available: u64| DatasetError::Size {
        path: file.to_path_buf(),
        key: key.to_string(),
        declared,
        what: what.to_string(),
        available,
    };
    let n = header.shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    let Some((n, data_bytes)) = n.and_then(|n| Some((n, n.checked_mul(header.dtype.size)? as u64))) else {
        return Err(fmt(format!("shape {:?} overflows the address space", header.shape)));
    };
    let data_available = available - header_total;
    if data_bytes != data_available {
        return Err(size_err(data_bytes, "the data after its header is", data_available));
    }
    let memory = (n as u64).saturating_mul(header.dtype.memory_size() as u64);
    if memory > limits.max_array_bytes {
        return Err(size_err(memory, &format!("the read limit ({}) is", crate::limits::MAX_ARRAY_BYTES_ENV), limits.max_array_bytes));
    }
    let dt = header.dtype;
    let array = match (dt.kind, dt.size) {
        (b'f', 8) => Array::F64(shaped(&header, fill(r, n, 8, |b| f64::from_bits(word(b, dt.big_endian))).map_err(io)?, &fmt)?),
        (b'f', 4) => Array::F32(shaped(&header, fill(r, n, 4, |b| f32::from_bits(word(b, dt.big_endian) as u32)).map_err(io)?, &fmt)?),
        (b'u', 1) => Array::U8(shaped(&header, fill(r, n, 1, |b| b[0]).map_err(io)?, &fmt)?),
        (b'b', 1) => {
            let raw = fill(r, n, 1, |b| b[0]).map_err(io)?;
            if let Some(i) = raw.iter().position(|&b| b > 1) {
                return Err(fmt(format!("bool element {i} has the byte value {}, not 0 or 1", raw[i])));
            }
            Array::Bool(shaped(&header, raw.into_iter().map(|b| b == 1).collect(), &fmt)?)
        }
        (b'i', size) => {
            let shift = 64 - 8 * size as u32;
            // Sign-extend the element's bits to 64.
            Array::I64(shaped(&header, fill(r, n, size, |b| ((word(b, dt.big_endian) << shift) as i64) >> shift).map_err(io)?, &fmt)?)
        }
        (b'u', size) => Array::I64(shaped(&header, fill(r, n, size, |b| word(b, dt.big_endian) as i64).map_err(io)?, &fmt)?),
        _ => return Err(fmt(format!("dtype {dt:?} is not supported"))),
    };
    // Nothing may follow the data (for a deflated npz entry this read also checks the CRC).
    let mut extra = [0u8; 1];
    if r.read(&mut extra).map_err(io)? != 0 {
        return Err(fmt("the stream is longer than its declared size".into()));
    }
    Ok(array)
}

/// An unsigned integer of up to 8 bytes, in the given byte order.
fn word(b: &[u8], big_endian: bool) -> u64 {
    let mut v = 0u64;
    if big_endian {
        for &x in b {
            v = (v << 8) | u64::from(x);
        }
    } else {
        for &x in b.iter().rev() {
            v = (v << 8) | u64::from(x);
        }
    }
    v
}

/// Reads `n` elements of `size` bytes, converting each with `conv`, in bounded chunks.
fn fill<T, R: Read>(r: &mut R, n: usize, size: usize, conv: impl Fn(&[u8]) -> T) -> std::io::Result<Vec<T>> {
    let mut out = Vec::with_capacity(n);
    let mut buf = vec![0u8; CHUNK.min(n * size).max(size)];
    let per_chunk = buf.len() / size;
    let mut left = n;
    while left > 0 {
        let k = left.min(per_chunk);
        let bytes = &mut buf[..k * size];
        r.read_exact(bytes)?;
        out.extend(bytes.chunks_exact(size).map(&conv));
        left -= k;
    }
    Ok(out)
}

fn shaped<T>(h: &Header, data: Vec<T>, fmt: &impl Fn(String) -> DatasetError) -> Result<ArrayD<T>> {
    let shape = IxDyn(&h.shape);
    let r = if h.fortran_order { ArrayD::from_shape_vec(shape.f(), data) } else { ArrayD::from_shape_vec(shape, data) };
    r.map_err(|e| fmt(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(header: &str, data: &[u8]) -> Vec<u8> {
        let mut h = header.as_bytes().to_vec();
        h.push(b'\n');
        let mut out = MAGIC.to_vec();
        out.extend([1, 0]);
        out.extend((h.len() as u16).to_le_bytes());
        out.extend(h);
        out.extend(data);
        out
    }

    fn read(bytes: &[u8]) -> Result<Array> {
        read_npy(&mut &bytes[..], bytes.len() as u64, Path::new("x.npy"), "k", &ReadLimits::default())
    }

    #[test]
    fn parses_numpy_headers() {
        let h = parse_header(b"{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }   ").expect("header");
        assert_eq!(h.shape, vec![2, 3]);
        assert!(!h.fortran_order);
        assert_eq!(h.dtype, Dtype { kind: b'f', size: 8, big_endian: false });
        assert_eq!(parse_header(b"{'descr':'|b1','fortran_order':True,'shape':()}").expect("scalar").shape, Vec::<usize>::new());
        assert_eq!(parse_header(b"{\"descr\": \"<i8\", \"fortran_order\": False, \"shape\": (3L,)}").expect("py2").shape, vec![3]);
        for bad in [&b"{'descr': [('a', '<f8')], 'fortran_order': False, 'shape': (1,)}"[..], b"{'descr': '<c16'", b"((((", b""] {
            assert!(parse_header(bad).is_err(), "{}", String::from_utf8_lossy(bad));
        }
        let deep = format!("{{'shape': {}", "(".repeat(10_000));
        assert!(parse_header(deep.as_bytes()).expect_err("deep").contains("deeply"));
    }

    #[test]
    fn reads_orders_widths_and_layouts() {
        let a = read(&npy("{'descr': '>i2', 'fortran_order': False, 'shape': (2,), }", &[0xff, 0xfe, 0, 5])).expect("i2");
        assert_eq!(a, Array::I64(ArrayD::from_shape_vec(IxDyn(&[2]), vec![-2, 5]).expect("shape")));
        let f: Vec<u8> = [1.0f32, 2., 3., 4., 5., 6.].iter().flat_map(|x| x.to_le_bytes()).collect();
        let a = read(&npy("{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }", &f)).expect("fortran");
        let Array::F32(a) = a else { panic!("dtype") };
        assert_eq!(a[[0, 1]], 3.0);
        assert_eq!(a[[1, 0]], 2.0);
        assert!(read(&npy("{'descr': '|b1', 'fortran_order': False, 'shape': (2,), }", &[1, 2])).is_err());
    }

    #[test]
    fn declared_sizes_are_checked_before_allocating() {
        // 2^40 × 3 float64 rows declared over 48 bytes of data: an error, not an abort.
        let bytes = npy("{'descr': '<f8', 'fortran_order': False, 'shape': (1099511627776, 3), }", &[0; 48]);
        let err = read(&bytes).expect_err("huge").to_string();
        assert!(err.contains("x.npy") && err.contains("'k'") && err.contains("26388279066624") && err.contains("48"), "{err}");
        let overflow = npy("{'descr': '<f8', 'fortran_order': False, 'shape': (18446744073709551615, 3), }", &[]);
        assert!(read(&overflow).expect_err("overflow").to_string().contains("overflows"));
        let short = npy("{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }", &[0; 16]);
        assert!(read(&short).is_err());
        let long = npy("{'descr': '<f8', 'fortran_order': False, 'shape': (1,), }", &[0; 16]);
        assert!(read(&long).is_err());
        // The in-memory limit applies to the widened size (int16 → int64).
        let ok = npy("{'descr': '<i2', 'fortran_order': False, 'shape': (4,), }", &[0; 8]);
        let tight = ReadLimits { max_array_bytes: 31, ..ReadLimits::default() };
        let err = read_npy(&mut &ok[..], ok.len() as u64, Path::new("x.npy"), "k", &tight).expect_err("limit").to_string();
        assert!(err.contains("32") && err.contains("31") && err.contains("NSPG_MAX_ARRAY_BYTES"), "{err}");
        assert!(read(&ok).is_ok());
    }
}
