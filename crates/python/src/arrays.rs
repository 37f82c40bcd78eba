//! numpy arrays in and out: what drape reads without copying, what it converts, what it refuses.
//!
//! **In.** Positions are read in place when the array is already what drape's `&[Vector3<f64>]` is in
//! memory: a C-contiguous `float64` array of shape `(n, 3)` (or `(3n,)`, the layout of a gradient). Any
//! other real array (float32, integers, a strided view, a Fortran-ordered copy, a list of lists) is
//! converted once by `numpy.ascontiguousarray(x, dtype=float64)`, which is exact for every float32 and
//! for integers up to 2^53. Arrays drape cannot read as numbers (object, complex, bool, strings) are a
//! [`Kind::Dtype`] error; a wrong shape or length, or a NaN or infinity, is a [`Kind::Input`] error that
//! names the argument, the shape found and the one expected, or the first non-finite entry.
//!
//! **Out.** Results are fresh numpy arrays that own their data; gradients are written by drape straight
//! into the array's buffer.

use nalgebra::Vector3;
use numpy::{
    PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{Kind, error};

/// `obj` as a C-contiguous `float64` array: itself when it already is one, else a converted copy.
///
/// # Errors
/// [`Kind::Dtype`] when `obj` is not an array of real numbers.
pub fn real_array<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>()
        && a.is_c_contiguous()
    {
        return Ok(a.clone());
    }
    let py = obj.py();
    let np = py.import("numpy")?;
    let array = np.call_method1("asarray", (obj,)).map_err(|e| {
        error(
            Kind::Dtype,
            format!("{what}: cannot be read as a numpy array ({e}): give an array of real numbers"),
        )
    })?;
    let dtype = array.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        let name: String = dtype.getattr("name")?.extract()?;
        return Err(error(
            Kind::Dtype,
            format!(
                "{what}: an array of dtype {name}, which is not a real number: give float64 (or \
                 another float or integer dtype, converted exactly)"
            ),
        ));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("float64")?)?;
    let converted = np.call_method("ascontiguousarray", (array,), Some(&kwargs))?;
    Ok(converted.cast_into::<PyArrayDyn<f64>>()?)
}

/// Positions of `n` points: an `(n, 3)` or `(3n,)` real array, all finite. The returned view borrows the
/// caller's array when it is C-contiguous `float64` (no copy).
///
/// # Errors
/// [`Kind::Dtype`] for a non-real array, [`Kind::Input`] for a wrong shape or a non-finite entry.
pub fn positions<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
    n: usize,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let array = real_array(obj, what)?;
    let shape = array.shape().to_vec();
    let ok = match shape.as_slice() {
        [rows, 3] => *rows == n,
        [len] => *len == 3 * n,
        _ => false,
    };
    if !ok {
        return Err(error(
            Kind::Input,
            format!(
                "{what}: an array of shape {} where this model has {n} vertices: give shape ({n}, 3) \
                 (or ({},) flattened, vertex v at entries 3v..3v+3)",
                shape_text(&shape),
                3 * n
            ),
        ));
    }
    let view = array.try_readonly()?;
    check_finite(view.as_slice()?, what, 3)?;
    Ok(view)
}

/// A 1-D array of `n` real finite numbers (a midedge shell's director angles, one per edge).
///
/// # Errors
/// As [`positions`].
pub fn scalars<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
    n: usize,
    per: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let array = real_array(obj, what)?;
    let shape = array.shape().to_vec();
    if shape != [n] {
        return Err(error(
            Kind::Input,
            format!(
                "{what}: an array of shape {} where this model has {n} {per}: give shape ({n},)",
                shape_text(&shape)
            ),
        ));
    }
    let view = array.try_readonly()?;
    check_finite(view.as_slice()?, what, 1)?;
    Ok(view)
}

/// The first non-finite entry of `values`, as an error naming its row.
fn check_finite(values: &[f64], what: &str, width: usize) -> PyResult<()> {
    // A NaN or infinity has all exponent bits set. The bitwise OR over a block vectorises (an early-exit
    // search does not): 1M vertices are checked at memory speed, and only a bad block is searched.
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    let bad_block = values.chunks(4096).position(|block| {
        block
            .iter()
            .fold(false, |any, v| any | (v.to_bits() & EXPONENT == EXPONENT))
    });
    let first = bad_block.and_then(|b| {
        values[b * 4096..]
            .iter()
            .position(|v| !v.is_finite())
            .map(|k| b * 4096 + k)
    });
    if let Some(k) = first {
        let (row, col) = (k / width, k % width);
        let place = if width == 1 {
            format!("entry {row}")
        } else {
            format!("row {row}, column {col}")
        };
        return Err(error(
            Kind::Input,
            format!(
                "{what}: {place} is {}: every entry must be a finite number",
                values[k]
            ),
        ));
    }
    Ok(())
}

/// `(3, 4)` for a shape.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A flat `[x0, y0, z0, x1, ...]` slice as vectors (same memory).
pub fn as_vectors(flat: &[f64]) -> &[Vector3<f64>] {
    bytemuck::cast_slice(flat)
}

/// Vectors as a new `(n, 3)` array.
pub fn vectors_out<'py>(
    py: Python<'py>,
    v: &[Vector3<f64>],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: &[f64] = bytemuck::cast_slice(v);
    PyArray1::from_slice(py, flat).reshape([v.len(), 3])
}

/// Triangle corner indices from an `(m, 3)` integer array.
///
/// # Errors
/// [`Kind::Dtype`] for a non-integer array, [`Kind::Input`] for a wrong shape, a negative index or one
/// beyond drape's `u32` vertex ids.
pub fn triangles(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[u32; 3]>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let array = np.call_method1("asarray", (obj,)).map_err(|e| {
        error(
            Kind::Dtype,
            format!("{what}: cannot be read as a numpy array ({e}): give an (m, 3) integer array"),
        )
    })?;
    let dtype = array.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u") {
        let name: String = dtype.getattr("name")?.extract()?;
        return Err(error(
            Kind::Dtype,
            format!(
                "{what}: an array of dtype {name}: triangle corners are 0-based vertex ids, give an \
                 integer array (for example `np.asarray(t, dtype=np.int64)`)"
            ),
        ));
    }
    if !matches!(shape.as_slice(), [_, 3]) {
        return Err(error(
            Kind::Input,
            format!(
                "{what}: an array of shape {}: give shape (m, 3), one row of three vertex ids per \
                 triangle",
                shape_text(&shape)
            ),
        ));
    }
    let target = if kind == "u" { "uint64" } else { "int64" };
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", target)?;
    let converted = np.call_method("ascontiguousarray", (array,), Some(&kwargs))?;
    let mut out = Vec::with_capacity(shape[0]);
    let mut push = |t: usize, ids: [i128; 3]| -> PyResult<()> {
        let mut tri = [0u32; 3];
        for (c, &id) in ids.iter().enumerate() {
            if id < 0 {
                return Err(error(
                    Kind::Input,
                    format!(
                        "{what}: triangle {t} has the negative vertex id {id}: ids are 0-based \
                         (numpy's negative indexing is not supported)"
                    ),
                ));
            }
            if id >= u32::MAX as i128 {
                return Err(error(
                    Kind::Input,
                    format!(
                        "{what}: triangle {t} refers to vertex {id}: drape addresses at most 2^32 - 2 \
                         vertices"
                    ),
                ));
            }
            tri[c] = id as u32;
        }
        out.push(tri);
        Ok(())
    };
    if kind == "u" {
        let a = converted.cast_into::<PyArray2<u64>>()?;
        let view = a.try_readonly()?;
        for (t, row) in view.as_slice()?.chunks_exact(3).enumerate() {
            push(t, [row[0] as i128, row[1] as i128, row[2] as i128])?;
        }
    } else {
        let a = converted.cast_into::<PyArray2<i64>>()?;
        let view = a.try_readonly()?;
        for (t, row) in view.as_slice()?.chunks_exact(3).enumerate() {
            push(t, [row[0] as i128, row[1] as i128, row[2] as i128])?;
        }
    }
    Ok(out)
}

/// A count or an index argument (`cells`, `segments_around`, `steps`, ...), given as a Python int:
/// Python ints are signed and unbounded, so a negative or huge one is a `drape.InputError` that names
/// the argument, not PyO3's bare `OverflowError` for a Rust `usize`.
pub fn count<T: TryFrom<i128>>(value: i128, what: &str) -> PyResult<T> {
    if value < 0 {
        return Err(error(
            Kind::Input,
            format!("{what} = {value}: a count or an index cannot be negative; give 0 or more"),
        ));
    }
    T::try_from(value).map_err(|_| {
        error(
            Kind::Input,
            format!(
                "{what} = {value}: too large (at most {}); give a smaller value",
                max_of::<T>()
            ),
        )
    })
}

/// The largest `i128` that converts to `T` (for the message of [`count`]).
fn max_of<T: TryFrom<i128>>() -> i128 {
    // bisect on the powers of two: T is one of u32, u64, usize
    let mut bits = 1;
    while bits < 127 && T::try_from((1i128 << bits) - 1).is_ok() {
        bits += 1;
    }
    (1i128 << (bits - 1)) - 1
}

/// [`count`] over a list.
pub fn counts<T: TryFrom<i128>>(values: Vec<i128>, what: &str) -> PyResult<Vec<T>> {
    values
        .into_iter()
        .enumerate()
        .map(|(k, v)| count(v, &format!("{what}[{k}]")))
        .collect()
}
