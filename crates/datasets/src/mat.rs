//! A MAT-file level-5 reader and writer (the format of MATLAB v5–v7 and of
//! `scipy.io.savemat`): numeric, logical, char, cell, struct and sparse
//! arrays, zlib-compressed or not, little-endian.
//!
//! Written for untrusted input: every length is checked against the bytes
//! that are there, nesting is limited, element counts are bounded by the
//! data they need, and decompression is capped, so a corrupt or truncated
//! file gives a [`MatError`] naming the byte offset, never a panic.
//!
//! # References
//! MathWorks, "MAT-File Format" (level 5: the 128-byte header; tagged data
//! elements, 8-byte aligned, with the small-element form; `miMATRIX` made of
//! array flags, dimensions, name and the class-specific parts; `miCOMPRESSED`
//! holding one zlib stream).

use std::io::{Read, Write};

/// A decoded array. Dimensions are MATLAB's (at least two); data are
/// column-major, as in the file.
#[derive(Clone, Debug, PartialEq)]
pub enum MatValue {
    /// A numeric or logical array, converted to `f64` (every integer class
    /// of the files met here fits exactly).
    Numeric {
        /// Its MATLAB class.
        class: NumClass,
        /// Dimensions.
        dims: Vec<usize>,
        /// The real part.
        data: Vec<f64>,
        /// Whether the logical flag is set.
        logical: bool,
    },
    /// A char array; a row vector is one string, rows are joined by `\n`.
    Char {
        /// Dimensions.
        dims: Vec<usize>,
        /// The text.
        text: String,
    },
    /// A cell array.
    Cell {
        /// Dimensions.
        dims: Vec<usize>,
        /// Its elements, column-major.
        items: Vec<MatValue>,
    },
    /// A struct array.
    Struct {
        /// Dimensions.
        dims: Vec<usize>,
        /// Field names, in file order.
        fields: Vec<String>,
        /// `values[element · fields.len() + field]`, elements column-major.
        values: Vec<MatValue>,
    },
    /// A sparse array (kept as its triplets).
    Sparse {
        /// Dimensions.
        dims: Vec<usize>,
        /// Row index of every stored value.
        rows: Vec<i32>,
        /// Column start offsets (`dims[1] + 1` of them).
        col_starts: Vec<i32>,
        /// The stored values (real part; 1 for a logical array).
        values: Vec<f64>,
        /// Whether the logical flag is set.
        logical: bool,
    },
}

/// The numeric classes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NumClass {
    /// `double`.
    Double,
    /// `single`.
    Single,
    /// `int8`.
    Int8,
    /// `uint8`.
    Uint8,
    /// `int16`.
    Int16,
    /// `uint16`.
    Uint16,
    /// `int32`.
    Int32,
    /// `uint32`.
    Uint32,
    /// `int64`.
    Int64,
    /// `uint64`.
    Uint64,
}

impl NumClass {
    fn code(self) -> u8 {
        match self {
            NumClass::Double => 6,
            NumClass::Single => 7,
            NumClass::Int8 => 8,
            NumClass::Uint8 => 9,
            NumClass::Int16 => 10,
            NumClass::Uint16 => 11,
            NumClass::Int32 => 12,
            NumClass::Uint32 => 13,
            NumClass::Int64 => 14,
            NumClass::Uint64 => 15,
        }
    }

    fn from_code(c: u8) -> Option<NumClass> {
        Some(match c {
            6 => NumClass::Double,
            7 => NumClass::Single,
            8 => NumClass::Int8,
            9 => NumClass::Uint8,
            10 => NumClass::Int16,
            11 => NumClass::Uint16,
            12 => NumClass::Int32,
            13 => NumClass::Uint32,
            14 => NumClass::Int64,
            15 => NumClass::Uint64,
            _ => return None,
        })
    }

    /// The data type (`miXXX`) the class is written with.
    fn data_type(self) -> u32 {
        match self {
            NumClass::Double => MI_DOUBLE,
            NumClass::Single => MI_SINGLE,
            NumClass::Int8 => MI_INT8,
            NumClass::Uint8 => MI_UINT8,
            NumClass::Int16 => MI_INT16,
            NumClass::Uint16 => MI_UINT16,
            NumClass::Int32 => MI_INT32,
            NumClass::Uint32 => MI_UINT32,
            NumClass::Int64 => MI_INT64,
            NumClass::Uint64 => MI_UINT64,
        }
    }
}

/// What went wrong where.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MatError {
    /// Byte offset in the file (or in a decompressed element, counted from
    /// the compressed element's start).
    pub offset: usize,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for MatError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "byte {}: {}", self.offset, self.message)
    }
}

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MI_UTF8: u32 = 16;
const MI_UTF16: u32 = 17;
const MI_UTF32: u32 = 18;

const CLASS_CELL: u8 = 1;
const CLASS_STRUCT: u8 = 2;
const CLASS_CHAR: u8 = 4;
const CLASS_SPARSE: u8 = 5;
const FLAG_COMPLEX: u32 = 0x0800;
const FLAG_LOGICAL: u32 = 0x0200;

/// Deepest nesting of cells and structs accepted.
const MAX_DEPTH: usize = 64;
/// Largest decompressed element accepted (bytes).
const MAX_INFLATED: u64 = 1 << 30;

fn err<T>(offset: usize, message: impl Into<String>) -> Result<T, MatError> {
    Err(MatError { offset, message: message.into() })
}

/// One tagged element: its type, its data and where the next one starts.
struct Element<'a> {
    kind: u32,
    data: &'a [u8],
    /// Offset of the data (for messages).
    at: usize,
    next: usize,
}

fn u32_at(b: &[u8], i: usize) -> Option<u32> {
    b.get(i..i + 4).map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

/// Reads the element at `pos` of `buf` (`base` is `buf`'s offset in the
/// file, for messages).
fn element(buf: &[u8], pos: usize, base: usize) -> Result<Element<'_>, MatError> {
    let Some(first) = u32_at(buf, pos) else {
        return err(base + pos, "truncated: an element tag needs 8 bytes");
    };
    if first >> 16 != 0 {
        // Small element: type and length in the first word, ≤ 4 bytes of
        // data in the second.
        let (kind, n) = (first & 0xffff, (first >> 16) as usize);
        if n > 4 {
            return err(base + pos, format!("small element of {n} bytes (at most 4)"));
        }
        let Some(data) = buf.get(pos + 4..pos + 4 + n) else {
            return err(base + pos, "truncated small element");
        };
        if buf.len() < pos + 8 {
            return err(base + pos, "truncated small element");
        }
        return Ok(Element { kind, data, at: base + pos + 4, next: pos + 8 });
    }
    let Some(n) = u32_at(buf, pos + 4) else {
        return err(base + pos, "truncated: an element tag needs 8 bytes");
    };
    let n = n as usize;
    let start = pos + 8;
    let Some(data) = start.checked_add(n).and_then(|end| buf.get(start..end)) else {
        return err(
            base + pos,
            format!("element of {n} bytes but only {} left", buf.len().saturating_sub(start)),
        );
    };
    // Compressed elements are not padded; all others are, to 8 bytes.
    let next = if first == MI_COMPRESSED { start + n } else { start + n.div_ceil(8) * 8 };
    Ok(Element { kind: first, data, at: base + start, next })
}

/// Decodes every variable of a MAT level-5 file.
///
/// # Errors
/// A [`MatError`] for a short or non-level-5 header, a big-endian file, a
/// truncated or inconsistent element, an unsupported class (objects,
/// function handles), a corrupt zlib stream or one inflating beyond 1 GiB.
pub fn read_mat(bytes: &[u8]) -> Result<Vec<(String, MatValue)>, MatError> {
    if bytes.len() < 128 {
        return err(
            bytes.len(),
            format!("{} bytes: a MAT file has a 128-byte header", bytes.len()),
        );
    }
    match &bytes[126..128] {
        b"IM" => {}
        b"MI" => return err(126, "big-endian MAT files are not supported"),
        _ => return err(126, "no MAT level-5 endian indicator (a v4 or HDF5/v7.3 file?)"),
    }
    let version = u16::from_le_bytes([bytes[124], bytes[125]]);
    if version != 0x0100 {
        return err(124, format!("version {version:#06x}, expected 0x0100"));
    }
    let body = &bytes[128..];
    let mut pos = 0;
    let mut vars = Vec::new();
    while pos < body.len() {
        if body.len() - pos < 8 && body[pos..].iter().all(|&b| b == 0) {
            break; // trailing alignment padding
        }
        let e = element(body, pos, 128)?;
        pos = e.next;
        match e.kind {
            MI_MATRIX => vars.push(matrix(e.data, e.at, 0)?),
            MI_COMPRESSED => {
                let mut inflated = Vec::new();
                flate2::read::ZlibDecoder::new(e.data)
                    .take(MAX_INFLATED + 1)
                    .read_to_end(&mut inflated)
                    .or_else(|x| err(e.at, format!("corrupt zlib stream: {x}")))?;
                if inflated.len() as u64 > MAX_INFLATED {
                    return err(e.at, "a compressed element inflates beyond 1 GiB");
                }
                let inner = element(&inflated, 0, e.at)?;
                if inner.kind != MI_MATRIX {
                    return err(
                        e.at,
                        format!("compressed element holds type {}, not a matrix", inner.kind),
                    );
                }
                vars.push(matrix(inner.data, inner.at, 0)?);
            }
            k => return err(e.at - 8, format!("top-level element of type {k}, expected a matrix")),
        }
    }
    Ok(vars)
}

/// Numbers of a numeric data element.
fn numbers(e: &Element<'_>) -> Result<Vec<f64>, MatError> {
    let d = e.data;
    let size = match e.kind {
        MI_INT8 | MI_UINT8 | MI_UTF8 => 1,
        MI_INT16 | MI_UINT16 | MI_UTF16 => 2,
        MI_INT32 | MI_UINT32 | MI_SINGLE | MI_UTF32 => 4,
        MI_DOUBLE | MI_INT64 | MI_UINT64 => 8,
        k => return err(e.at, format!("data of type {k} is not numeric")),
    };
    if d.len() % size != 0 {
        return err(e.at, format!("{} bytes of {size}-byte numbers", d.len()));
    }
    let c = d.chunks_exact(size);
    Ok(match e.kind {
        MI_INT8 => c.map(|b| b[0] as i8 as f64).collect(),
        MI_UINT8 | MI_UTF8 => c.map(|b| b[0] as f64).collect(),
        MI_INT16 => c.map(|b| i16::from_le_bytes([b[0], b[1]]) as f64).collect(),
        MI_UINT16 | MI_UTF16 => c.map(|b| u16::from_le_bytes([b[0], b[1]]) as f64).collect(),
        MI_INT32 => c.map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64).collect(),
        MI_UINT32 | MI_UTF32 => {
            c.map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64).collect()
        }
        MI_SINGLE => c.map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64).collect(),
        MI_DOUBLE => c.map(|b| f64::from_le_bytes(b.try_into().expect("8-byte chunk"))).collect(),
        MI_INT64 => {
            c.map(|b| i64::from_le_bytes(b.try_into().expect("8-byte chunk")) as f64).collect()
        }
        _ => c.map(|b| u64::from_le_bytes(b.try_into().expect("8-byte chunk")) as f64).collect(),
    })
}

fn int32s(e: &Element<'_>, what: &str) -> Result<Vec<i32>, MatError> {
    if e.kind != MI_INT32 || e.data.len() % 4 != 0 {
        return err(
            e.at,
            format!("{what}: expected int32 data, got type {} ({} bytes)", e.kind, e.data.len()),
        );
    }
    Ok(e.data.chunks_exact(4).map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect())
}

/// Parses the body of an `miMATRIX` element into (name, value).
fn matrix(d: &[u8], at: usize, depth: usize) -> Result<(String, MatValue), MatError> {
    if depth > MAX_DEPTH {
        return err(at, format!("nesting deeper than {MAX_DEPTH}"));
    }
    if d.is_empty() {
        // An empty matrix ([] in a struct field or cell).
        let v = MatValue::Numeric {
            class: NumClass::Double,
            dims: vec![0, 0],
            data: vec![],
            logical: false,
        };
        return Ok((String::new(), v));
    }
    let flags = element(d, 0, at)?;
    if flags.kind != MI_UINT32 || flags.data.len() != 8 {
        return err(flags.at, "array flags must be two uint32");
    }
    let word = u32_at(flags.data, 0).expect("8 bytes checked");
    let class = (word & 0xff) as u8;
    let logical = word & FLAG_LOGICAL != 0;
    let complex = word & FLAG_COMPLEX != 0;
    let de = element(d, flags.next, at)?;
    let dims_i = int32s(&de, "dimensions")?;
    if dims_i.len() < 2 || dims_i.iter().any(|&x| x < 0) {
        return err(de.at, format!("bad dimensions {dims_i:?}"));
    }
    let dims: Vec<usize> = dims_i.iter().map(|&x| x as usize).collect();
    let count = dims.iter().try_fold(1usize, |a, &x| a.checked_mul(x)).ok_or_else(|| MatError {
        offset: de.at,
        message: format!("dimensions {dims:?} overflow"),
    })?;
    let ne = element(d, de.next, at)?;
    if ne.kind != MI_INT8 {
        return err(ne.at, format!("array name must be int8, got type {}", ne.kind));
    }
    let name = String::from_utf8_lossy(ne.data).into_owned();
    let mut pos = ne.next;
    let value = match class {
        CLASS_CELL => {
            // Every element needs at least an 8-byte tag.
            if count > (d.len() - pos.min(d.len())) / 8 {
                return err(at, format!("{count} cells in {} bytes", d.len()));
            }
            let mut items = Vec::with_capacity(count);
            for _ in 0..count {
                let e = element(d, pos, at)?;
                if e.kind != MI_MATRIX {
                    return err(
                        e.at,
                        format!("cell element of type {}, expected a matrix", e.kind),
                    );
                }
                items.push(matrix(e.data, e.at, depth + 1)?.1);
                pos = e.next;
            }
            MatValue::Cell { dims, items }
        }
        CLASS_STRUCT => {
            let le = element(d, pos, at)?;
            let len = int32s(&le, "field name length")?;
            let len = match len.as_slice() {
                [n] if *n > 0 => *n as usize,
                _ => return err(le.at, format!("bad field name length {len:?}")),
            };
            let fe = element(d, le.next, at)?;
            if fe.kind != MI_INT8 || fe.data.len() % len != 0 {
                return err(fe.at, "field names must be int8, a multiple of the name length");
            }
            let fields: Vec<String> = fe
                .data
                .chunks_exact(len)
                .map(|c| {
                    let end = c.iter().position(|&b| b == 0).unwrap_or(c.len());
                    String::from_utf8_lossy(&c[..end]).into_owned()
                })
                .collect();
            pos = fe.next;
            let total = count.saturating_mul(fields.len());
            if total > (d.len() - pos.min(d.len())) / 8 {
                return err(
                    at,
                    format!("{count} structs of {} fields in {} bytes", fields.len(), d.len()),
                );
            }
            let mut values = Vec::with_capacity(total);
            for _ in 0..total {
                let e = element(d, pos, at)?;
                if e.kind != MI_MATRIX {
                    return err(
                        e.at,
                        format!("struct field of type {}, expected a matrix", e.kind),
                    );
                }
                values.push(matrix(e.data, e.at, depth + 1)?.1);
                pos = e.next;
            }
            MatValue::Struct { dims, fields, values }
        }
        CLASS_CHAR => {
            let e = element(d, pos, at)?;
            let units = numbers(&e)?;
            // UTF-8 data count bytes, which may exceed the characters.
            if units.len() != count && !(e.kind == MI_UTF8 && units.len() >= count) {
                return err(e.at, format!("{} characters for dimensions {dims:?}", units.len()));
            }
            let text = if e.kind == MI_UTF8 {
                // Bytes of UTF-8 (count = bytes for scipy's files).
                String::from_utf8_lossy(e.data).into_owned()
            } else {
                let (rows, cols) = (dims[0], count / dims[0].max(1));
                let mut s = String::new();
                for r in 0..rows {
                    if r > 0 {
                        s.push('\n');
                    }
                    for c in 0..cols {
                        let u = units[c * rows + r] as u32;
                        s.push(char::from_u32(u).unwrap_or(char::REPLACEMENT_CHARACTER));
                    }
                }
                s
            };
            MatValue::Char { dims, text }
        }
        CLASS_SPARSE => {
            let ie = element(d, pos, at)?;
            let rows = int32s(&ie, "sparse row indices")?;
            let je = element(d, ie.next, at)?;
            let col_starts = int32s(&je, "sparse column starts")?;
            let ve = element(d, je.next, at)?;
            let values = numbers(&ve)?;
            if col_starts.len() != dims[1] + 1 {
                return err(
                    je.at,
                    format!("{} column starts for {} columns", col_starts.len(), dims[1]),
                );
            }
            let nnz = *col_starts.last().expect("non-empty") as usize;
            if col_starts.windows(2).any(|w| w[0] > w[1]) || col_starts[0] != 0 || rows.len() < nnz
            {
                return err(je.at, "inconsistent sparse structure");
            }
            if rows[..nnz].iter().any(|&r| r < 0 || r as usize >= dims[0]) {
                return err(ie.at, "sparse row index out of range");
            }
            let values = if values.is_empty() && logical { vec![1.0; nnz] } else { values };
            MatValue::Sparse { dims, rows, col_starts, values, logical }
        }
        c => {
            let Some(nc) = NumClass::from_code(c) else {
                return err(
                    flags.at,
                    format!(
                        "unsupported array class {c} (objects and function handles are not read)"
                    ),
                );
            };
            let e = element(d, pos, at)?;
            let data = numbers(&e)?;
            if data.len() != count {
                return err(e.at, format!("{} values for dimensions {dims:?}", data.len()));
            }
            if complex {
                // The imaginary part must be there; it is dropped.
                let im = element(d, e.next, at)?;
                numbers(&im)?;
            }
            MatValue::Numeric { class: nc, dims, data, logical }
        }
    };
    Ok((name, value))
}

impl MatValue {
    /// A `double` array.
    pub fn doubles(dims: Vec<usize>, data: Vec<f64>) -> MatValue {
        MatValue::Numeric { class: NumClass::Double, dims, data, logical: false }
    }

    /// A 1×1 `double`.
    pub fn scalar(x: f64) -> MatValue {
        MatValue::doubles(vec![1, 1], vec![x])
    }

    /// A 1×n char row.
    pub fn text(s: &str) -> MatValue {
        MatValue::Char { dims: vec![1, s.encode_utf16().count()], text: s.to_string() }
    }

    /// A 1×1 struct of the given fields.
    pub fn record(fields: Vec<(&str, MatValue)>) -> MatValue {
        let (names, values) = fields.into_iter().map(|(n, v)| (n.to_string(), v)).unzip();
        MatValue::Struct { dims: vec![1, 1], fields: names, values }
    }

    /// A 1×n struct array whose elements all have the same fields.
    ///
    /// # Panics
    /// If the elements do not share field names (a programming error).
    pub fn struct_row(elements: Vec<Vec<(&str, MatValue)>>) -> MatValue {
        let names: Vec<String> = elements
            .first()
            .map(|e| e.iter().map(|(n, _)| n.to_string()).collect())
            .unwrap_or_default();
        let n = elements.len();
        let mut values = Vec::new();
        for e in elements {
            assert!(e.iter().map(|(k, _)| *k).eq(names.iter().map(String::as_str)), "same fields");
            values.extend(e.into_iter().map(|(_, v)| v));
        }
        MatValue::Struct { dims: vec![1, n], fields: names, values }
    }

    /// Dimensions.
    pub fn dims(&self) -> &[usize] {
        match self {
            MatValue::Numeric { dims, .. }
            | MatValue::Char { dims, .. }
            | MatValue::Cell { dims, .. }
            | MatValue::Struct { dims, .. }
            | MatValue::Sparse { dims, .. } => dims,
        }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.dims().iter().product()
    }

    /// Whether it has no element.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A short name of the kind, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            MatValue::Numeric { logical: true, .. } => "logical array",
            MatValue::Numeric { .. } => "numeric array",
            MatValue::Char { .. } => "char array",
            MatValue::Cell { .. } => "cell array",
            MatValue::Struct { .. } => "struct",
            MatValue::Sparse { .. } => "sparse array",
        }
    }

    /// Field `name` of element `k` of a struct array.
    pub fn field_of(&self, k: usize, name: &str) -> Option<&MatValue> {
        match self {
            MatValue::Struct { fields, values, .. } => {
                let f = fields.iter().position(|x| x == name)?;
                values.get(k * fields.len() + f)
            }
            _ => None,
        }
    }

    /// Field `name` of a 1×1 struct.
    pub fn field(&self, name: &str) -> Option<&MatValue> {
        self.field_of(0, name)
    }

    /// The numbers of a numeric array.
    pub fn numbers(&self) -> Option<&[f64]> {
        match self {
            MatValue::Numeric { data, .. } => Some(data),
            _ => None,
        }
    }

    /// The value of a numeric array with one element.
    pub fn as_scalar(&self) -> Option<f64> {
        match self.numbers()? {
            [x] => Some(*x),
            _ => None,
        }
    }

    /// The text of a char array.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            MatValue::Char { text, .. } => Some(text),
            _ => None,
        }
    }
}

/// Writes variables as a MAT level-5 file (`compress`: each variable in an
/// `miCOMPRESSED` element, as MATLAB's default and `savemat(...,
/// do_compression=True)`).
pub fn write_mat(vars: &[(&str, &MatValue)], compress: bool) -> Vec<u8> {
    let mut out = Vec::new();
    let mut header = b"MATLAB 5.0 MAT-file, written by carseg3d datasets".to_vec();
    header.resize(116, b' ');
    out.extend_from_slice(&header);
    out.extend_from_slice(&[0u8; 8]);
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(b"IM");
    for (name, v) in vars {
        let mut m = Vec::new();
        put_matrix(&mut m, name, v);
        if compress {
            let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
            z.write_all(&m).expect("writing to a Vec cannot fail");
            let z = z.finish().expect("writing to a Vec cannot fail");
            out.extend_from_slice(&MI_COMPRESSED.to_le_bytes());
            out.extend_from_slice(&(z.len() as u32).to_le_bytes());
            out.extend_from_slice(&z);
        } else {
            out.extend_from_slice(&m);
        }
    }
    out
}

fn put_element(out: &mut Vec<u8>, kind: u32, data: &[u8]) {
    out.extend_from_slice(&kind.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    out.resize(out.len().div_ceil(8) * 8, 0);
}

fn put_matrix(out: &mut Vec<u8>, name: &str, v: &MatValue) {
    let mut body = Vec::new();
    let (class, flags) = match v {
        MatValue::Numeric { class, logical, .. } => {
            (class.code(), if *logical { FLAG_LOGICAL } else { 0 })
        }
        MatValue::Char { .. } => (CLASS_CHAR, 0),
        MatValue::Cell { .. } => (CLASS_CELL, 0),
        MatValue::Struct { .. } => (CLASS_STRUCT, 0),
        MatValue::Sparse { logical, .. } => (CLASS_SPARSE, if *logical { FLAG_LOGICAL } else { 0 }),
    };
    let nzmax = match v {
        MatValue::Sparse { values, .. } => values.len() as u32,
        _ => 0,
    };
    let mut fl = Vec::with_capacity(8);
    fl.extend_from_slice(&(class as u32 | flags).to_le_bytes());
    fl.extend_from_slice(&nzmax.to_le_bytes());
    put_element(&mut body, MI_UINT32, &fl);
    let dims: Vec<u8> = v.dims().iter().flat_map(|&d| (d as i32).to_le_bytes()).collect();
    put_element(&mut body, MI_INT32, &dims);
    put_element(&mut body, MI_INT8, name.as_bytes());
    match v {
        MatValue::Numeric { class, data, .. } => {
            let bytes = encode(class.data_type(), data);
            put_element(&mut body, class.data_type(), &bytes);
        }
        MatValue::Char { text, dims } => {
            // Rows joined by '\n' go back column-major.
            let rows: Vec<Vec<u16>> =
                text.split('\n').map(|r| r.encode_utf16().collect()).collect();
            let (nr, nc) = (dims[0].max(1), dims.get(1).copied().unwrap_or(0));
            let mut units = Vec::with_capacity(nr * nc * 2);
            for c in 0..nc {
                for r in 0..nr {
                    let u = rows.get(r).and_then(|row| row.get(c)).copied().unwrap_or(b' ' as u16);
                    units.extend_from_slice(&u.to_le_bytes());
                }
            }
            put_element(&mut body, MI_UINT16, &units);
        }
        MatValue::Cell { items, .. } => {
            for it in items {
                put_matrix(&mut body, "", it);
            }
        }
        MatValue::Struct { fields, values, .. } => {
            let len = fields.iter().map(|f| f.len() + 1).max().unwrap_or(1).max(32);
            put_element(&mut body, MI_INT32, &(len as i32).to_le_bytes());
            let mut names = Vec::with_capacity(len * fields.len());
            for f in fields {
                let mut b = f.as_bytes().to_vec();
                b.resize(len, 0);
                names.extend_from_slice(&b);
            }
            put_element(&mut body, MI_INT8, &names);
            for x in values {
                put_matrix(&mut body, "", x);
            }
        }
        MatValue::Sparse { rows, col_starts, values, .. } => {
            let ir: Vec<u8> = rows.iter().flat_map(|r| r.to_le_bytes()).collect();
            let jc: Vec<u8> = col_starts.iter().flat_map(|r| r.to_le_bytes()).collect();
            put_element(&mut body, MI_INT32, &ir);
            put_element(&mut body, MI_INT32, &jc);
            put_element(&mut body, MI_DOUBLE, &encode(MI_DOUBLE, values));
        }
    }
    put_element(out, MI_MATRIX, &body);
}

fn encode(kind: u32, data: &[f64]) -> Vec<u8> {
    let mut b = Vec::new();
    for &x in data {
        match kind {
            MI_INT8 => b.push(x as i8 as u8),
            MI_UINT8 => b.push(x as u8),
            MI_INT16 => b.extend_from_slice(&(x as i16).to_le_bytes()),
            MI_UINT16 => b.extend_from_slice(&(x as u16).to_le_bytes()),
            MI_INT32 => b.extend_from_slice(&(x as i32).to_le_bytes()),
            MI_UINT32 => b.extend_from_slice(&(x as u32).to_le_bytes()),
            MI_SINGLE => b.extend_from_slice(&(x as f32).to_le_bytes()),
            MI_INT64 => b.extend_from_slice(&(x as i64).to_le_bytes()),
            MI_UINT64 => b.extend_from_slice(&(x as u64).to_le_bytes()),
            _ => b.extend_from_slice(&x.to_le_bytes()),
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> MatValue {
        MatValue::record(vec![
            ("name", MatValue::text("car")),
            ("bbox", MatValue::doubles(vec![1, 4], vec![1.0, 2.0, 30.5, 40.0])),
            (
                "mask",
                MatValue::Numeric {
                    class: NumClass::Uint8,
                    dims: vec![2, 3],
                    data: vec![0.0, 7.0, 7.0, 0.0, 255.0, 1.0],
                    logical: false,
                },
            ),
            (
                "objects",
                MatValue::struct_row(vec![
                    vec![("class", MatValue::text("car")), ("v", MatValue::scalar(-3.0))],
                    vec![
                        ("class", MatValue::text("bus")),
                        ("v", MatValue::doubles(vec![0, 0], vec![])),
                    ],
                ]),
            ),
            (
                "cells",
                MatValue::Cell {
                    dims: vec![2, 1],
                    items: vec![MatValue::scalar(1.0), MatValue::text("x")],
                },
            ),
            (
                "edges",
                MatValue::Sparse {
                    dims: vec![3, 2],
                    rows: vec![0, 2],
                    col_starts: vec![0, 1, 2],
                    values: vec![1.0, 1.0],
                    logical: true,
                },
            ),
        ])
    }

    #[test]
    fn written_files_read_back_compressed_or_not() {
        let v = sample();
        for compress in [false, true] {
            let bytes = write_mat(&[("record", &v), ("n", &MatValue::scalar(5.0))], compress);
            let vars = read_mat(&bytes).unwrap();
            assert_eq!(vars.len(), 2);
            assert_eq!(vars[0].0, "record");
            assert_eq!(vars[0].1, v);
            assert_eq!(vars[1].1.as_scalar(), Some(5.0));
            assert_eq!(
                vars[0].1.field_of(0, "objects").unwrap().field_of(1, "class").unwrap().as_str(),
                Some("bus")
            );
        }
    }

    /// Every truncation and many byte flips give an error or a value,
    /// never a panic; truncations inside the data give an error.
    #[test]
    fn damaged_files_never_panic() {
        let v = sample();
        for compress in [false, true] {
            let bytes = write_mat(&[("record", &v)], compress);
            for cut in 0..bytes.len() {
                // Only the whole 128-byte header alone is a valid (empty) file.
                assert!(read_mat(&bytes[..cut]).is_err() || cut == 128, "cut at {cut} read fine");
            }
            let mut seed = 12345u64;
            for _ in 0..3000 {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                let mut b = bytes.clone();
                // Anywhere, the 128-byte header (text, version, endian
                // mark) included.
                let i = (seed as usize >> 3) % b.len();
                b[i] ^= 1 << (seed % 8);
                let _ = read_mat(&b);
            }
        }
        assert!(read_mat(b"short").is_err());
        let mut bad = write_mat(&[], false);
        bad[126] = b'X';
        assert!(read_mat(&bad).unwrap_err().message.contains("endian"));
        // Every flip of the endian mark or the version is an error or a
        // value, never a panic, even with data after it.
        let bytes = write_mat(&[("record", &v)], false);
        for i in 124..128 {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[i] ^= 1 << bit;
                let _ = read_mat(&b);
            }
        }
    }
}
