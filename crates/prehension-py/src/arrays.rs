//! numpy to Rust values: genome arrays copied out by dtype, and numpy's broadcast shapes.
//!
//! Everything here copies out of the numpy buffers, so that the GIL can be released while
//! the core works on plain `Vec`s that no Python thread can touch.

use numpy::{Element, PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::args::{a_kind, check_size};
use crate::errors::GenomeError;

/// The values of one or more genomes, row-major, as the caller gave them.
pub enum Values {
    /// 16-bit genes, decoded by the network.
    Genes(Vec<u16>),
    /// Parameter values, used as they are.
    Params(Vec<f64>),
}

/// Genomes copied out of a numpy array.
pub struct Genomes {
    /// The values, `rows` x `n_params`.
    pub values: Values,
    /// Number of genomes.
    pub rows: usize,
    /// The array's shape, to give outputs the same one.
    pub shape: Vec<usize>,
}

/// A numpy shape as Python prints it: `(3,)`, `(2, 381)`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => {
            let dims: Vec<String> = shape.iter().map(ToString::to_string).collect();
            format!("({})", dims.join(", "))
        }
    }
}

/// Copies `obj`, a numpy array of uint16 genes or float64 parameters whose last axis has
/// `n_params` entries, out of Python. `two_d` selects a population `(n >= 1, n_params)`;
/// otherwise one genome `(n_params,)`. Anything else is a `GenomeError` saying what was
/// expected; the values themselves are checked by the core.
pub fn genomes(obj: &Bound<'_, PyAny>, n_params: usize, two_d: bool) -> PyResult<Genomes> {
    let expected = if two_d {
        format!("uint16 genes or float64 parameters of shape (n, {n_params}) with n >= 1")
    } else {
        format!("uint16 genes or float64 parameters of shape ({n_params},)")
    };
    let array = obj.cast::<PyUntypedArray>().map_err(|_| {
        GenomeError::new_err(format!("expected a numpy array of {expected}, got {}", a_kind(obj)))
    })?;
    let shape = array.shape().to_vec();
    let fits = match shape.as_slice() {
        [n, k] => two_d && *n >= 1 && *k == n_params,
        [k] => !two_d && *k == n_params,
        _ => false,
    };
    if !fits {
        return Err(GenomeError::new_err(format!(
            "expected {expected}, got shape {}",
            shape_str(&shape)
        )));
    }
    let rows = if two_d { shape[0] } else { 1 };
    // Before the copy: a broadcast view of a billion rows takes no memory in numpy.
    let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
    let what = format!("a population of shape {}", shape_str(&shape));
    let values = if let Ok(a) = array.cast::<PyArrayDyn<u16>>() {
        check_size(count, 2, &format!("{what} (uint16)")).map_err(GenomeError::new_err)?;
        Values::Genes(copy_out(a)?)
    } else if let Ok(a) = array.cast::<PyArrayDyn<f64>>() {
        check_size(count, 8, &format!("{what} (float64)")).map_err(GenomeError::new_err)?;
        Values::Params(copy_out(a)?)
    } else {
        return Err(GenomeError::new_err(format!(
            "expected {expected}, got dtype {}",
            array.dtype()
        )));
    };
    Ok(Genomes { values, rows, shape })
}

/// The array's elements in row-major order, whatever its strides.
fn copy_out<T: Element + Copy>(array: &Bound<'_, PyArrayDyn<T>>) -> PyResult<Vec<T>> {
    let readonly = array.try_readonly()?;
    let view = readonly.as_array();
    // ndarray's `as_slice` is C order only (numpy's would also take Fortran order).
    Ok(match view.as_slice() {
        Some(slice) => slice.to_vec(),
        None => view.iter().copied().collect(),
    })
}

/// The shape that numpy broadcasting gives arrays of `shapes` (numpy's own
/// `broadcast_shapes`); shapes that do not broadcast are a one-line `ValueError` naming them.
pub fn broadcast_shape(py: Python<'_>, shapes: &[&[usize]]) -> PyResult<Vec<usize>> {
    let tuples = shapes.iter().map(|s| PyTuple::new(py, s.iter())).collect::<PyResult<Vec<_>>>()?;
    let shape =
        py.import("numpy")?.getattr("broadcast_shapes")?.call1(PyTuple::new(py, tuples)?).map_err(
            |e| {
                if !e.is_instance_of::<PyValueError>(py) {
                    return e;
                }
                let all: Vec<String> = shapes.iter().map(|s| shape_str(s)).collect();
                PyValueError::new_err(format!(
                    "operands could not be broadcast together with shapes {}",
                    all.join(" ")
                ))
            },
        )?;
    shape.extract()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_print_like_python() {
        assert_eq!(shape_str(&[]), "()");
        assert_eq!(shape_str(&[3]), "(3,)");
        assert_eq!(shape_str(&[2, 381]), "(2, 381)");
    }
}
