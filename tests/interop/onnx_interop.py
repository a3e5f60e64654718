"""ONNX interoperability with outside tools (run by .ci/run in a venv).

1. Every policy file given passes onnx.checker.check_model, and ONNX Runtime
   computes the same action values as tract (`mini-decision policy inspect
   --json`) on the probe states.
2. A policy built by hand with the `onnx` package under the contract (MatMul +
   Add + Relu, opset 17: a graph of other ops than our exporter's Gemm) loads
   in `policy inspect`. What torch.onnx.export really writes (Gemm, and
   intermediate shapes with a symbolic batch) is covered by tests/it/onnx.rs and
   python/examples/train_dqn.py.
3. Malformed files are refused with a clear message and a non-zero exit.

Usage: python onnx_interop.py BINARY POLICY.onnx [POLICY.onnx ...]
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper

CONTRACT = "state11-action10/v1"


def inspect(binary, path):
    return subprocess.run([binary, "policy", "inspect", "--json", str(path)], capture_output=True, text=True)


def check_against_ort(binary, path):
    model = onnx.load(str(path))
    onnx.checker.check_model(model, full_check=True)
    out = inspect(binary, path)
    assert out.returncode == 0, f"{path}: policy inspect failed: {out.stderr}"
    report = json.loads(out.stdout)
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    states = np.array([p["state"] for p in report["probes"]], dtype=np.float32)
    (ort_values,) = session.run(["action_values"], {"state": states})
    tract_values = np.array([p["action_values"] for p in report["probes"]], dtype=np.float32)
    scale = np.maximum(1.0, np.abs(ort_values))
    worst = float(np.max(np.abs(ort_values - tract_values) / scale))
    assert worst < 1e-5, f"{path}: ONNX Runtime and tract differ by {worst}"
    print(f"ok  {path}: checker passes, ONNX Runtime == tract (max relative difference {worst:.2e})")


def mlp(width=11, outputs=10, contract=CONTRACT, output_name="action_values"):
    """A two-layer MLP of MatMul + Add + Relu, as other exporters write one."""
    rng = np.random.default_rng(0)
    w1 = numpy_helper.from_array(rng.normal(size=(width, 16)).astype(np.float32) * 0.1, "w1")
    b1 = numpy_helper.from_array(np.zeros(16, np.float32), "b1")
    w2 = numpy_helper.from_array(rng.normal(size=(16, outputs)).astype(np.float32) * 0.1, "w2")
    b2 = numpy_helper.from_array(np.zeros(outputs, np.float32), "b2")
    nodes = [
        helper.make_node("MatMul", ["state", "w1"], ["h0"], name="/fc1/MatMul"),
        helper.make_node("Add", ["h0", "b1"], ["h1"], name="/fc1/Add"),
        helper.make_node("Relu", ["h1"], ["h2"], name="/relu/Relu"),
        helper.make_node("MatMul", ["h2", "w2"], ["h3"], name="/fc2/MatMul"),
        helper.make_node("Add", ["h3", "b2"], [output_name], name="/fc2/Add"),
    ]
    graph = helper.make_graph(
        nodes,
        "main_graph",
        [helper.make_tensor_value_info("state", TensorProto.FLOAT, ["batch", width])],
        [helper.make_tensor_value_info(output_name, TensorProto.FLOAT, ["batch", outputs])],
        [w1, b1, w2, b2],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="pytorch")
    model.ir_version = 8
    props = {"mini_decision.contract": contract, "mini_decision.algorithm": "ppo-pytorch"}
    if contract is None:
        del props["mini_decision.contract"]
    onnx.helper.set_model_props(model, props)
    onnx.checker.check_model(model, full_check=True)
    return model


def refused(binary, path, needle):
    out = inspect(binary, path)
    assert out.returncode != 0, f"{path} was accepted"
    assert needle in out.stderr and "panicked" not in out.stderr, f"{path}: {out.stderr!r}"
    print(f"ok  refused {path.name}: {out.stderr.strip()}")


def main():
    binary, policies = sys.argv[1], sys.argv[2:]
    for p in policies:
        check_against_ort(binary, Path(p))
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        foreign = d / "pytorch_like.onnx"
        onnx.save(mlp(), str(foreign))
        check_against_ort(binary, foreign)

        corrupt = d / "corrupt.onnx"
        corrupt.write_bytes(foreign.read_bytes()[:200])
        refused(binary, corrupt, "corrupt.onnx")
        onnx.save(mlp(width=12), str(d / "wide.onnx"))
        refused(binary, d / "wide.onnx", "state must have shape [N, 11]")
        onnx.save(mlp(output_name="q"), str(d / "no_output.onnx"))
        refused(binary, d / "no_output.onnx", 'expected "action_values"')
        onnx.save(mlp(contract="state11-action10/v0"), str(d / "old_contract.onnx"))
        refused(binary, d / "old_contract.onnx", "contract")
        onnx.save(mlp(contract=None), str(d / "no_contract.onnx"))
        refused(binary, d / "no_contract.onnx", "not a mini-decision policy")
    print("interop: all checks passed")


if __name__ == "__main__":
    main()
