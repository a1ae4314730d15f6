//! numpy to Rust values: genome arrays copied out by dtype, and numpy-style broadcasting.
//!
//! Everything here copies out of the numpy buffers, so that the GIL can be released while
//! the core works on plain `Vec`s that no Python thread can touch.

use numpy::ndarray::{ArrayD, Zip};
use numpy::{Element, PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::args::check_size;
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
        let kind = obj.get_type().name().map_or_else(|_| "?".into(), |n| n.to_string());
        GenomeError::new_err(format!("expected a numpy array of {expected}, got a {kind}"))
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

/// The shape that numpy broadcasting gives `shapes`, or `None` if they are incompatible.
pub fn broadcast_shape(shapes: &[&[usize]]) -> Option<Vec<usize>> {
    let ndim = shapes.iter().map(|s| s.len()).max().unwrap_or(0);
    let mut out = vec![1; ndim];
    for shape in shapes {
        for (o, &d) in out[ndim - shape.len()..].iter_mut().zip(shape.iter()) {
            if *o == 1 {
                *o = d;
            } else if d != 1 && d != *o {
                return None;
            }
        }
    }
    Some(out)
}

/// `f` applied element-wise over four broadcast arrays; `Err` names incompatible shapes.
pub fn broadcast_map4(
    inputs: &[ArrayD<f64>; 4],
    f: impl Fn(f64, f64, f64, f64) -> f64,
) -> Result<ArrayD<f64>, String> {
    let shapes: Vec<&[usize]> = inputs.iter().map(ArrayD::shape).collect();
    let shape = broadcast_shape(&shapes).ok_or_else(|| {
        let all: Vec<String> = shapes.iter().map(|s| shape_str(s)).collect();
        format!("operands could not be broadcast together with shapes {}", all.join(" "))
    })?;
    let [a, b, c, d] = inputs.each_ref().map(|x| {
        x.broadcast(shape.as_slice()).expect("every input broadcasts to the common shape")
    });
    Ok(Zip::from(&a).and(&b).and(&c).and(&d).map_collect(|&a, &b, &c, &d| f(a, b, c, d)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn broadcast_follows_numpy() {
        let s = |v: &[&[usize]]| broadcast_shape(v);
        assert_eq!(s(&[&[], &[]]), Some(vec![]));
        assert_eq!(s(&[&[2, 1], &[7], &[]]), Some(vec![2, 7]));
        assert_eq!(s(&[&[3, 1, 5], &[4, 1]]), Some(vec![3, 4, 5]));
        assert_eq!(s(&[&[0], &[1]]), Some(vec![0]));
        assert_eq!(s(&[&[2], &[3]]), None);
        assert_eq!(s(&[&[0], &[2]]), None);
    }

    #[test]
    fn shapes_print_like_python() {
        assert_eq!(shape_str(&[]), "()");
        assert_eq!(shape_str(&[3]), "(3,)");
        assert_eq!(shape_str(&[2, 381]), "(2, 381)");
    }

    #[test]
    fn map4_broadcasts_and_names_bad_shapes() {
        let a = ArrayD::from_shape_vec(vec![2, 1], vec![1.0, 2.0]).unwrap();
        let b = ArrayD::from_shape_vec(vec![3], vec![10.0, 20.0, 30.0]).unwrap();
        let one = ArrayD::from_elem(vec![], 1.0);
        let out =
            broadcast_map4(&[a.clone(), b, one.clone(), one.clone()], |a, b, c, d| a * b + c + d)
                .unwrap();
        assert_eq!(out.shape(), &[2, 3]);
        assert_eq!(out[[1, 2]], 62.0);
        let bad = ArrayD::from_elem(vec![3, 3], 0.0);
        let err = broadcast_map4(&[a, bad, one.clone(), one], |a, _, _, _| a).unwrap_err();
        assert!(err.contains("(2, 1) (3, 3) () ()"), "{err}");
    }
}
