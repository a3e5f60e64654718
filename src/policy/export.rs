//! Writing a policy as an ONNX file under contract `state11-action10/v1`
//! (SPEC section 3): input `state [N, 11]` in raw units, the normalisation
//! inside the graph, output `action_values [N, 10]`, a distributional
//! head's expectation folded in.
//!
//! The graph is built directly as ONNX protobuf (tract's `pb` types, encoded
//! with prost), opset 13, from plain weights.

use prost::Message;
use tract_onnx::pb::tensor_shape_proto::{Dimension, dimension::Value as Dim};
use tract_onnx::pb::{self, attribute_proto::AttributeType, tensor_proto::DataType, type_proto};

pub const CONTRACT: &str = "state11-action10/v1";
pub const INPUT: &str = "state";
pub const OUTPUT: &str = "action_values";
pub const OPSET: i64 = 13;

/// One dense layer: `x W + b`, `W` row-major `[inputs, outputs]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    pub inputs: usize,
    pub outputs: usize,
    pub w: Vec<f32>,
    pub b: Vec<f32>,
}

/// How the last layer's outputs become action values.
#[derive(Clone, Debug, PartialEq)]
pub enum Head {
    /// One output per action: Q-values or logits.
    Plain(Dense),
    /// `V + A - mean(A)`.
    Dueling { value: Dense, advantage: Dense },
}

/// A feed-forward policy in plain numbers, ready to be written.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyGraph {
    /// Input normalisation `(x - shift) * scale`.
    pub shift: Vec<f32>,
    pub scale: Vec<f32>,
    /// ReLU layers.
    pub trunk: Vec<Dense>,
    pub head: Head,
    pub actions: usize,
    /// The categorical support; the head then gives `actions x atoms` logits.
    pub support: Option<Vec<f32>>,
}

fn f32_tensor(name: &str, dims: &[usize], data: &[f32]) -> pb::TensorProto {
    pb::TensorProto {
        name: name.into(),
        dims: dims.iter().map(|&d| d as i64).collect(),
        data_type: DataType::Float as i32,
        float_data: data.to_vec(),
        ..Default::default()
    }
}

fn i64_tensor(name: &str, data: &[i64]) -> pb::TensorProto {
    pb::TensorProto {
        name: name.into(),
        dims: vec![data.len() as i64],
        data_type: DataType::Int64 as i32,
        int64_data: data.to_vec(),
        ..Default::default()
    }
}

fn value_info(name: &str, width: usize) -> pb::ValueInfoProto {
    let dims = [Dim::DimParam("N".into()), Dim::DimValue(width as i64)];
    let shape = pb::TensorShapeProto {
        dim: dims
            .into_iter()
            .map(|d| Dimension {
                value: Some(d),
                ..Default::default()
            })
            .collect(),
    };
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(type_proto::Value::TensorType(type_proto::Tensor {
                elem_type: DataType::Float as i32,
                shape: Some(shape),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

fn ints(name: &str, v: Vec<i64>) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: AttributeType::Ints as i32,
        ints: v,
        ..Default::default()
    }
}

fn int(name: &str, v: i64) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: AttributeType::Int as i32,
        i: v,
        ..Default::default()
    }
}

/// Accumulates nodes and initializers with unique names.
#[derive(Default)]
struct Builder {
    nodes: Vec<pb::NodeProto>,
    init: Vec<pb::TensorProto>,
}

impl Builder {
    fn node(
        &mut self,
        op: &str,
        inputs: &[&str],
        output: &str,
        attribute: Vec<pb::AttributeProto>,
    ) -> String {
        self.nodes.push(pb::NodeProto {
            op_type: op.into(),
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.into()],
            name: output.into(),
            attribute,
            ..Default::default()
        });
        output.to_string()
    }

    fn gemm(&mut self, x: &str, d: &Dense, name: &str) -> String {
        let (w, b) = (format!("{name}.w"), format!("{name}.b"));
        self.init.push(f32_tensor(&w, &[d.inputs, d.outputs], &d.w));
        self.init.push(f32_tensor(&b, &[d.outputs], &d.b));
        self.node("Gemm", &[x, &w, &b], name, vec![])
    }
}

impl PolicyGraph {
    /// The ONNX model, with `metadata` added after the contract key.
    pub fn to_onnx(&self, metadata: &[(&str, String)]) -> Vec<u8> {
        let mut g = Builder::default();
        let inputs = self.shift.len();
        g.init
            .push(f32_tensor("norm.shift", &[inputs], &self.shift));
        g.init
            .push(f32_tensor("norm.scale", &[inputs], &self.scale));
        g.node("Sub", &[INPUT, "norm.shift"], "norm.centred", vec![]);
        let mut x = g.node("Mul", &["norm.centred", "norm.scale"], "norm.out", vec![]);
        for (k, layer) in self.trunk.iter().enumerate() {
            let h = g.gemm(&x, layer, &format!("trunk{k}"));
            x = g.node("Relu", &[&h], &format!("trunk{k}.relu"), vec![]);
        }
        let (a, z) = (
            self.actions as i64,
            self.support.as_ref().map_or(1, Vec::len) as i64,
        );
        // Head outputs shaped [N, actions, atoms] (atoms 1 without a support).
        g.init.push(i64_tensor("shape.naz", &[0, a, z]));
        let out = match &self.head {
            Head::Plain(d) => {
                let flat = g.gemm(&x, d, "head");
                g.node("Reshape", &[&flat, "shape.naz"], "head.naz", vec![])
            }
            Head::Dueling { value, advantage } => {
                g.init.push(i64_tensor("shape.n1z", &[0, 1, z]));
                let v = g.gemm(&x, value, "value");
                let v = g.node("Reshape", &[&v, "shape.n1z"], "value.n1z", vec![]);
                let adv = g.gemm(&x, advantage, "advantage");
                let adv = g.node("Reshape", &[&adv, "shape.naz"], "advantage.naz", vec![]);
                let mean = g.node(
                    "ReduceMean",
                    &[&adv],
                    "advantage.mean",
                    vec![ints("axes", vec![1]), int("keepdims", 1)],
                );
                let centred = g.node("Sub", &[&adv, &mean], "advantage.centred", vec![]);
                g.node("Add", &[&v, &centred], "dueling.naz", vec![])
            }
        };
        g.init.push(i64_tensor("shape.na", &[0, a]));
        match &self.support {
            None => {
                g.node("Reshape", &[&out, "shape.na"], OUTPUT, vec![]);
            }
            Some(support) => {
                // E[Z] = softmax(logits) . support, as a MatMul with [atoms, 1].
                g.init
                    .push(f32_tensor("support", &[support.len(), 1], support));
                let p = g.node("Softmax", &[&out], "probabilities", vec![int("axis", 2)]);
                let e = g.node("MatMul", &[&p, "support"], "expectation", vec![]);
                g.node("Reshape", &[&e, "shape.na"], OUTPUT, vec![]);
            }
        }
        let mut props = vec![pb::StringStringEntryProto {
            key: "mini_decision.contract".into(),
            value: CONTRACT.into(),
        }];
        props.extend(metadata.iter().map(|(k, v)| pb::StringStringEntryProto {
            key: format!("mini_decision.{k}"),
            value: v.clone(),
        }));
        let model = pb::ModelProto {
            ir_version: 8,
            producer_name: "mini-decision".into(),
            producer_version: env!("CARGO_PKG_VERSION").into(),
            opset_import: vec![pb::OperatorSetIdProto {
                domain: String::new(),
                version: OPSET,
            }],
            metadata_props: props,
            graph: Some(pb::GraphProto {
                name: "policy".into(),
                node: g.nodes,
                initializer: g.init,
                input: vec![value_info(INPUT, inputs)],
                output: vec![value_info(OUTPUT, self.actions)],
                ..Default::default()
            }),
            ..Default::default()
        };
        model.encode_to_vec()
    }
}
