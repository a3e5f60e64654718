//! The distributional heads' softmax, evaluated row by row with tract's own
//! exponential kernel.
//!
//! A Rainbow or C51 head ends in a softmax over `[1, 10, 51]`: ten short
//! rows. Tract's `Softmax` runs three of its kernels per row (max, exp-sum,
//! scale), and its max and scale kernels each cost some 0.4 us on a row this
//! short, through their aligned scratch copies: the op took 8.6 us of a
//! 23 us inference (decision 0019). Here the max and the scaling are plain
//! loops and only the exponential goes through tract's kernel, on the same
//! row and max as tract's softmax gives it, so for rows without NaN the
//! result is bit for bit tract's (a NaN makes its row NaN in both).
//!
//! The replacement is the last step before `into_runnable`: `RowSoftmax`
//! takes part in no further optimisation.

use std::sync::OnceLock;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::nn::{Softmax, SoftmaxKind};
use tract_onnx::tract_core::tract_linalg::reduce::MapReduce;
use tract_onnx::tract_core::tract_linalg::routines::Func;
use tract_onnx::tract_core::{as_op, op_as_typed_op, op_out_of_plan};

/// A float32 softmax over the last axis.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RowSoftmax;

/// Tract's own op for the same softmax: the fallback for a tensor that is
/// not laid out row by row.
fn tracts(rank: usize) -> Softmax {
    Softmax::new(tvec!(rank - 1), None, SoftmaxKind::Softmax)
}

/// The exp-and-sum kernel tract's softmax uses on this machine, looked up
/// once.
fn exp_sum() -> TractResult<&'static dyn MapReduce<f32, f32>> {
    static KERNEL: OnceLock<Box<dyn MapReduce<f32, f32>>> = OnceLock::new();
    if let Some(k) = KERNEL.get() {
        return Ok(k.as_ref());
    }
    let k = Func::Softmax2.map_reduce_f32()?;
    Ok(KERNEL.get_or_init(|| k).as_ref())
}

/// Replaces every float32 softmax over the last axis in an optimised
/// model by [`RowSoftmax`]; returns how many it replaced. Where tract has a
/// whole-buffer row kernel for the row length (aarch64 and wasm, rows of a
/// multiple of 4), its softmax is left alone.
pub fn replace_softmaxes(model: &mut TypedModel) -> TractResult<usize> {
    let rows_kernel = tract_onnx::tract_core::tract_linalg::routines::softmax_rows_f32().is_some();
    let targets = model
        .nodes()
        .iter()
        .filter(|n| {
            let Some(op) = n.op_as::<Softmax>() else {
                return false;
            };
            let Ok(fact) = model.outlet_fact(n.inputs[0]) else {
                return false;
            };
            op.kind == SoftmaxKind::Softmax
                && op.quant_output_dt.is_none()
                && fact.datum_type == f32::datum_type()
                && fact.rank() >= 1
                && op.axes.as_slice() == [fact.rank() - 1]
                && !(rows_kernel
                    && fact.shape[fact.rank() - 1]
                        .to_usize()
                        .is_ok_and(|n| n % 4 == 0))
        })
        .map(|n| n.id)
        .collect::<Vec<_>>();
    if !targets.is_empty() {
        exp_sum()?;
    }
    for &id in &targets {
        model.node_mut(id).op = Box::new(RowSoftmax);
    }
    Ok(targets.len())
}

impl Op for RowSoftmax {
    fn name(&self) -> StaticName {
        "RowSoftmax".into()
    }

    op_as_typed_op!();
}

impl EvalOp for RowSoftmax {
    op_out_of_plan!();

    fn eval(&self, ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let input = args_1!(inputs);
        let rank = input.rank();
        ensure!(rank >= 1, "softmax of a scalar");
        if input.strides() != &*Tensor::natural_strides(input.shape()) {
            return tracts(rank).eval(ctx, tvec!(input));
        }
        let row = input.shape()[rank - 1];
        let mut output = input.into_tensor();
        if row > 0 {
            let kernel = exp_sum()?;
            let mut plain = output.try_as_plain_ram_mut()?;
            for r in plain.as_slice_mut::<f32>()?.chunks_mut(row) {
                // f32::MIN, as tract's max starts from.
                let max = r.iter().copied().fold(f32::MIN, f32::max);
                let sum = kernel.run_with_params(r, max)?;
                let scale = sum.recip();
                r.iter_mut().for_each(|x| *x *= scale);
            }
        }
        Ok(tvec!(output.into_tvalue()))
    }
}

impl TypedOp for RowSoftmax {
    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        ensure!(
            inputs[0].datum_type == f32::datum_type(),
            "RowSoftmax is float32 only"
        );
        Ok(tvec!(f32::fact(inputs[0].shape.clone())))
    }

    as_op!();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::OBS_SIZE;
    use crate::policy::onnx::{DEFAULT_POLICY, optimised_model};
    use prost::Message;
    use rand::{RngExt, SeedableRng};
    use tract_onnx::pb;

    fn optimised(model: TypedModel) -> TypedModel {
        model.into_optimized().unwrap()
    }

    fn run(model: TypedModel, input: &Tensor) -> Tensor {
        let out = model
            .into_runnable()
            .unwrap()
            .run(tvec!(input.clone().into()))
            .unwrap();
        out[0].clone().into_tensor()
    }

    fn bits(t: &Tensor) -> Vec<u32> {
        let plain = t.try_as_plain_ram().unwrap();
        plain
            .as_slice::<f32>()
            .unwrap()
            .iter()
            .map(|x| x.to_bits())
            .collect()
    }

    /// A model that is one softmax over the last axis of `shape`.
    fn softmax_only(shape: &[usize]) -> TypedModel {
        let mut m = TypedModel::default();
        let x = m.add_source("x", f32::fact(shape)).unwrap();
        let axis = shape.len() - 1;
        let y = m
            .wire_node(
                "softmax",
                Softmax::new(tvec!(axis), None, SoftmaxKind::Softmax),
                &[x],
            )
            .unwrap();
        m.select_output_outlets(&y).unwrap();
        optimised(m)
    }

    #[test]
    fn equals_tracts_softmax_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for shape in [[1, 10, 51], [3, 7, 5], [2, 1, 64], [1, 4, 1]] {
            let n: usize = shape.iter().product();
            let mut values: Vec<f32> = (0..n).map(|_| rng.random_range(-30.0..30.0)).collect();
            // Rows far apart, an underflowing tail and -inf logits too.
            values[0] = -1e4;
            values[n - 1] = f32::NEG_INFINITY;
            let input = Tensor::from_shape(&shape, &values).unwrap();
            let tract = softmax_only(&shape);
            let mut ours = tract.clone();
            let rows_kernel =
                tract_onnx::tract_core::tract_linalg::routines::softmax_rows_f32().is_some();
            if rows_kernel && shape[2] % 4 == 0 {
                assert_eq!(replace_softmaxes(&mut ours).unwrap(), 0, "left to tract");
                continue;
            }
            assert_eq!(replace_softmaxes(&mut ours).unwrap(), 1);
            assert_eq!(
                bits(&run(ours, &input)),
                bits(&run(tract, &input)),
                "{shape:?}"
            );
        }
    }

    #[test]
    fn the_shipped_policy_gives_tracts_values_with_its_one_softmax_replaced() {
        let proto = pb::ModelProto::decode(DEFAULT_POLICY).unwrap();
        let tract = optimised_model(&proto).unwrap();
        let mut ours = tract.clone();
        assert_eq!(replace_softmaxes(&mut ours).unwrap(), 1);
        let ours = ours.into_runnable().unwrap();
        let tract = tract.into_runnable().unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        for _ in 0..200 {
            let mut s = [0.0f32; OBS_SIZE];
            for m in &mut s[..7] {
                *m = rng.random_range(0.0..=100.0);
            }
            s[7] = rng.random_range(0..2) as f32;
            s[8] = rng.random_range(0..2) as f32;
            s[9] = rng.random_range(0..3) as f32;
            s[10] = rng.random_range(0..4) as f32;
            let input = Tensor::from_shape(&[1, OBS_SIZE], &s).unwrap();
            let a = ours.run(tvec!(input.clone().into())).unwrap();
            let b = tract.run(tvec!(input.into())).unwrap();
            assert_eq!(
                bits(&a[0].clone().into_tensor()),
                bits(&b[0].clone().into_tensor())
            );
        }
    }

    #[test]
    fn a_nan_logit_makes_its_row_nan_as_in_tract() {
        let tract = softmax_only(&[1, 3, 4]);
        let mut ours = tract.clone();
        replace_softmaxes(&mut ours).unwrap();
        let values = [
            0.0,
            1.0,
            f32::NAN,
            2.0,
            0.0,
            0.0,
            0.0,
            0.0,
            f32::INFINITY,
            0.0,
            -1.0,
            1.0,
        ];
        let input = Tensor::from_shape(&[1, 3, 4], &values).unwrap();
        let nan = |t: &Tensor| -> Vec<bool> {
            let v = t.try_as_plain_ram().unwrap();
            v.as_slice::<f32>()
                .unwrap()
                .iter()
                .map(|x| x.is_nan())
                .collect()
        };
        let (a, b) = (run(ours, &input), run(tract, &input));
        assert_eq!(nan(&a), nan(&b));
        assert_eq!(bits(&a)[4..8], bits(&b)[4..8]);
        let v = a.try_as_plain_ram().unwrap();
        let v = v.as_slice::<f32>().unwrap();
        // A NaN or an infinite logit: the whole row is NaN, for the
        // node's fallback to see.
        assert!(v[..4].iter().all(|x| x.is_nan()), "{v:?}");
        assert!(v[4..8].iter().all(|x| *x == 0.25), "{v:?}");
        assert!(v[8..].iter().all(|x| x.is_nan()), "{v:?}");
    }

    #[test]
    fn other_softmaxes_are_left_to_tract() {
        let mut m = TypedModel::default();
        let x = m.add_source("x", f32::fact([2, 3])).unwrap();
        let y = m
            .wire_node(
                "softmax",
                Softmax::new(tvec!(0), None, SoftmaxKind::Softmax),
                &[x],
            )
            .unwrap();
        let z = m
            .wire_node(
                "log_softmax",
                Softmax::new(tvec!(1), None, SoftmaxKind::LogSoftmax),
                &y,
            )
            .unwrap();
        m.select_output_outlets(&z).unwrap();
        let mut m = optimised(m);
        assert_eq!(replace_softmaxes(&mut m).unwrap(), 0);
    }
}
