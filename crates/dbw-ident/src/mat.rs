//! The part of the MATLAB 5 MAT-file format that the UTFSM earthquake record uses: a
//! 128-byte header, then data elements, of which the first real double matrix is read
//! (stored plainly or inside a zlib-compressed element). Little-endian files only.

use std::io::Read;
use std::path::Path;

use crate::error::{IdentError, Result};

const MI_INT8: u32 = 1;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MX_DOUBLE_CLASS: u32 = 6;
const HEADER_BYTES: usize = 128;
/// The complex flag in the array-flags word.
const COMPLEX_FLAG: u32 = 0x0800;

/// A real two-dimensional double matrix, column-major as MATLAB stores it.
#[derive(Debug, Clone, PartialEq)]
pub struct DoubleMatrix {
    /// The variable's name.
    pub name: String,
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// The values, column after column.
    pub values: Vec<f64>,
    /// Byte offset of the matrix element in the file (for messages).
    pub offset: usize,
}

impl DoubleMatrix {
    /// Column `c` (0-based).
    pub fn column(&self, c: usize) -> &[f64] {
        &self.values[c * self.rows..(c + 1) * self.rows]
    }
}

struct Element<'a> {
    kind: u32,
    data: &'a [u8],
    /// Offset just past the element, padded to 8 bytes.
    next: usize,
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    bytes
        .get(at..at + 4)
        .and_then(|b| b.try_into().ok())
        .map(u32::from_le_bytes)
}

fn bad(path: &Path, offset: usize, message: impl Into<String>) -> IdentError {
    IdentError::Binary {
        file: path.to_path_buf(),
        offset,
        message: message.into(),
    }
}

/// One data element at `at`, in the normal (8-byte tag) or the small (4-byte tag) form.
fn element<'a>(bytes: &'a [u8], at: usize, path: &Path) -> Result<Element<'a>> {
    let word = u32_at(bytes, at).ok_or_else(|| bad(path, at, "element tag cut short"))?;
    if word >> 16 != 0 {
        // Small element: the high half is the byte count, the data fill the next 4 bytes.
        let n = (word >> 16) as usize;
        if n > 4 {
            return Err(bad(path, at, format!("small element of {n} bytes")));
        }
        let data = bytes
            .get(at + 4..at + 4 + n)
            .ok_or_else(|| bad(path, at, "small element cut short"))?;
        return Ok(Element {
            kind: word & 0xffff,
            data,
            next: at + 8,
        });
    }
    let n = u32_at(bytes, at + 4).ok_or_else(|| bad(path, at, "element size cut short"))? as usize;
    let data = bytes.get(at + 8..at + 8 + n).ok_or_else(|| {
        bad(
            path,
            at,
            format!(
                "element of {n} bytes runs past the end ({} bytes)",
                bytes.len()
            ),
        )
    })?;
    // Elements are padded to 8 bytes, except compressed ones, which MATLAB writes back to
    // back.
    let padded = if word == MI_COMPRESSED {
        n
    } else {
        n.div_ceil(8) * 8
    };
    Ok(Element {
        kind: word,
        data,
        next: at + 8 + padded,
    })
}

/// Reads a miMATRIX element's body as a real double matrix, or None for another class.
fn matrix(body: &[u8], offset: usize, path: &Path) -> Result<Option<DoubleMatrix>> {
    let flags = element(body, 0, path)?;
    if flags.kind != MI_UINT32 || flags.data.len() < 8 {
        return Err(bad(path, offset, "matrix without array flags"));
    }
    let word = u32_at(flags.data, 0).unwrap_or(0);
    if word & 0xff != MX_DOUBLE_CLASS || word & COMPLEX_FLAG != 0 {
        return Ok(None);
    }
    let dims = element(body, flags.next, path)?;
    if dims.kind != MI_INT32 || dims.data.len() != 8 {
        return Err(bad(path, offset, "only two-dimensional matrices are read"));
    }
    let rows = u32_at(dims.data, 0).unwrap_or(0) as usize;
    let cols = u32_at(dims.data, 4).unwrap_or(0) as usize;
    let name_el = element(body, dims.next, path)?;
    if name_el.kind != MI_INT8 {
        return Err(bad(path, offset, "matrix without a name"));
    }
    let name = String::from_utf8_lossy(name_el.data).into_owned();
    let real = element(body, name_el.next, path)?;
    if real.kind != MI_DOUBLE {
        return Err(bad(
            path,
            offset,
            format!(
                "matrix `{name}` stores its values as MAT type {}, not miDOUBLE",
                real.kind
            ),
        ));
    }
    if real.data.len() != rows * cols * 8 {
        return Err(bad(
            path,
            offset,
            format!(
                "matrix `{name}` is {rows}x{cols} but holds {} bytes of values",
                real.data.len()
            ),
        ));
    }
    let values = real
        .data
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect();
    Ok(Some(DoubleMatrix {
        name,
        rows,
        cols,
        values,
        offset,
    }))
}

/// The first real double matrix in the MAT-file `bytes` (already gunzipped).
pub fn read_double_matrix(bytes: &[u8], path: &Path) -> Result<DoubleMatrix> {
    if bytes.len() < HEADER_BYTES || !bytes.starts_with(b"MATLAB 5.0 MAT-file") {
        return Err(bad(
            path,
            0,
            "not a MATLAB 5 MAT-file (header text missing)",
        ));
    }
    if &bytes[126..128] != b"IM" {
        return Err(bad(path, 126, "only little-endian MAT-files are read"));
    }
    let mut at = HEADER_BYTES;
    while at < bytes.len() {
        let el = element(bytes, at, path)?;
        match el.kind {
            MI_MATRIX => {
                if let Some(m) = matrix(el.data, at, path)? {
                    return Ok(m);
                }
            }
            MI_COMPRESSED => {
                let mut inflated = Vec::new();
                flate2::read::ZlibDecoder::new(el.data)
                    .read_to_end(&mut inflated)
                    .map_err(|e| bad(path, at, format!("compressed element is corrupt: {e}")))?;
                let inner = element(&inflated, 0, path)?;
                if inner.kind == MI_MATRIX
                    && let Some(m) = matrix(inner.data, at, path)?
                {
                    return Ok(m);
                }
            }
            _ => {}
        }
        at = el.next;
    }
    Err(bad(path, at, "no real double matrix in the file"))
}
