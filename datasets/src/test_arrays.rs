//! Small arrays the unit tests build.

use ndarray::{ArrayD, IxDyn};

use crate::Array;

/// A float32 array of `shape` holding `v`.
pub(crate) fn f32a(shape: &[usize], v: Vec<f32>) -> Array {
    Array::F32(ArrayD::from_shape_vec(IxDyn(shape), v).expect("shape"))
}

/// A 1-D bool array holding `v`.
pub(crate) fn boola(v: Vec<bool>) -> Array {
    Array::Bool(ArrayD::from_shape_vec(IxDyn(&[v.len()]), v).expect("shape"))
}
