//! Reading a numeric `.npy` array exactly: npyz parses the header; here the rest is checked
//! before anything is allocated (a shape whose product overflows, or data shorter or longer
//! than the shape says, is an error, not a panic or a silent misread), Fortran order is refused,
//! and float32 or float64 come back as f64.

use crate::error::GeometryError;

fn format_error(message: impl Into<String>) -> GeometryError {
    GeometryError::Format { message: message.into() }
}

/// A C-order float array.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

/// Where the data starts: after the magic, the version, the header length and the header.
fn data_offset(bytes: &[u8]) -> Result<usize, GeometryError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(format_error("not a valid .npy file (no \\x93NUMPY magic)"));
    }
    let (len_bytes, start) = match bytes[6] {
        1 => (2, 8),
        2 | 3 => (4, 8),
        v => return Err(format_error(format!("unknown .npy version {v}"))),
    };
    if bytes.len() < start + len_bytes {
        return Err(format_error("truncated .npy header"));
    }
    let mut len = 0usize;
    for (k, &b) in bytes[start..start + len_bytes].iter().enumerate() {
        len |= (b as usize) << (8 * k);
    }
    Ok(start + len_bytes + len)
}

/// The header's `'shape': (a, b, ..)`, read before npyz sees it: npyz multiplies the dimensions
/// unchecked (an overflow panic in debug builds).
fn header_shape(bytes: &[u8], offset: usize) -> Result<Vec<u64>, GeometryError> {
    let header = String::from_utf8_lossy(&bytes[..offset.min(bytes.len())]);
    let at = header.find("'shape'").ok_or_else(|| format_error("the .npy header has no 'shape'"))?;
    let rest = &header[at..];
    let (open, close) = (
        rest.find('(').ok_or_else(|| format_error("bad 'shape' in the .npy header"))?,
        rest.find(')').ok_or_else(|| format_error("bad 'shape' in the .npy header"))?,
    );
    if close < open {
        return Err(format_error("bad 'shape' in the .npy header"));
    }
    rest[open + 1..close]
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.trim_end_matches('L')
                .parse::<u64>()
                .map_err(|_| format_error(format!("bad dimension '{t}' in the .npy shape")))
        })
        .collect()
}

/// A version-1 `.npy` file with the header dictionary `header` (numpy's padding) and `data`
/// after it, the bytes unchecked: for tests of what a reader does with any header.
pub fn with_header(header: &str, data: &[u8]) -> Vec<u8> {
    let mut h = header.to_string();
    while !(10 + h.len() + 1).is_multiple_of(64) {
        h.push(' ');
    }
    h.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(h.len() as u16).to_le_bytes());
    b.extend_from_slice(h.as_bytes());
    b.extend_from_slice(data);
    b
}

pub fn read(bytes: &[u8]) -> Result<NpyArray, GeometryError> {
    let offset = data_offset(bytes)?;
    // A header longer than the file: npyz would allocate what it claims (found by fuzzing).
    if offset > bytes.len() {
        return Err(format_error(format!(
            "the .npy header claims {offset} bytes, the file has {}",
            bytes.len()
        )));
    }
    let dims = header_shape(bytes, offset)?;
    if dims.iter().try_fold(8u64, |n, &d| n.checked_mul(d)).is_none_or(|b| b > isize::MAX as u64) {
        return Err(format_error(format!("shape {dims:?} is too large")));
    }
    let npy = npyz::NpyFile::new(bytes).map_err(|e| format_error(format!("not a valid .npy file: {e}")))?;
    if npy.order() != npyz::Order::C {
        return Err(format_error("Fortran-order array: save it in C order (numpy.ascontiguousarray)"));
    }
    let shape: Vec<usize> = npy
        .shape()
        .iter()
        .map(|&s| {
            usize::try_from(s).map_err(|_| format_error(format!("shape {:?} is too large", npy.shape())))
        })
        .collect::<Result<_, _>>()?;
    let dtype = match npy.dtype() {
        npyz::DType::Plain(t) => t.to_string(),
        other => return Err(format_error(format!("dtype {other:?}: expected float32 or float64"))),
    };
    let item = match dtype.trim_start_matches(['<', '>', '|', '=']) {
        "f8" => 8,
        "f4" => 4,
        _ => return Err(format_error(format!("dtype {dtype}: expected float32 (<f4) or float64 (<f8)"))),
    };
    let count = shape.iter().try_fold(1usize, |n, &s| n.checked_mul(s));
    let size = count.and_then(|c| c.checked_mul(item));
    let (Some(count), Some(size)) = (count, size) else {
        return Err(format_error(format!("shape {shape:?} is too large")));
    };
    let have = bytes.len().saturating_sub(offset);
    if have != size {
        return Err(format_error(format!(
            "shape {shape:?} of {dtype} needs {size} bytes of data, the file has {have}"
        )));
    }
    let data: Vec<f64> = if item == 8 {
        npy.into_vec::<f64>().map_err(|e| format_error(format!("cannot read data: {e}")))?
    } else {
        npy.into_vec::<f32>()
            .map_err(|e| format_error(format!("cannot read data: {e}")))?
            .into_iter()
            .map(f64::from)
            .collect()
    };
    debug_assert_eq!(data.len(), count);
    Ok(NpyArray { shape, data })
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::with_header as npy;

    #[test]
    fn exact_arrays_read_and_bad_ones_are_errors() {
        let two: Vec<u8> = [1.0f32, 2.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let ok = npy("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 2), }", &two);
        assert_eq!(read(&ok).unwrap(), NpyArray { shape: vec![1, 2], data: vec![1.0, 2.0] });
        let cases = [
            (npy("{'descr': '<f4', 'fortran_order': True, 'shape': (1, 2), }", &two), "Fortran"),
            (npy("{'descr': '<f8', 'fortran_order': False, 'shape': (1, 2), }", &two), "needs 16 bytes"),
            (npy("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 1), }", &two), "needs 4 bytes"),
            (
                npy("{'descr': '<f4', 'fortran_order': False, 'shape': (4611686018427387904, 8), }", &two),
                "too large",
            ),
            (
                npy("{'descr': '<f4', 'fortran_order': False, 'shape': (4, 4611686018427387904), }", &two),
                "too large",
            ),
            (npy("{'descr': '<i4', 'fortran_order': False, 'shape': (1, 2), }", &two), "expected float32"),
            (b"not numpy".to_vec(), "not a valid .npy file"),
        ];
        for (bytes, needle) in cases {
            let e = read(&bytes).unwrap_err().to_string();
            assert!(e.contains(needle), "{e:?} should mention {needle:?}");
        }
    }
}
