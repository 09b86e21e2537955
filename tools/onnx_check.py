#!/usr/bin/python3
"""Checks a policy written by export_onnx without any of our C++: onnx's own checker
(`onnx.checker.check_model(model, full_check=True)`, which also runs strict shape inference),
then a replay of <model>.steps.bin (the C++ policy's recorded control steps) through the graph
with a small numpy evaluator in float64. The recurrent state (h, z, the previous action) is
carried by the graph's own outputs from step to step, reset to (initial_deter, 0, 0) where the
recording says the episode restarted, so errors would accumulate as they would on a robot.

    tools/onnx_check.py MODEL.onnx [--tolerance 1e-5]

Prints the largest |ONNX - C++| of the action, h and z; exits 1 when one exceeds the tolerance,
77 (CTest's skip code) when python3-onnx is not installed.

The C++ policy runs in float32 and this evaluator in float64 on the same float32 weights, so the
difference measures our float32 rounding. It is compared with the tolerance relative to the
size of the quantity, max(1, max |C++ value|): a float32 result is only that exact.
"""
import argparse
import os
import sys

try:
    import numpy as np
    import onnx
    from onnx import helper, numpy_helper
except ImportError as missing:
    print(f"onnx_check: skipped: {missing} (apt-get install python3-onnx python3-numpy)")
    sys.exit(77)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import wmloco_weights  # noqa: E402


def _conv(x, w, b, strides, pads):
    """2-D convolution, NCHW, no dilation or groups: one matrix product per kernel offset."""
    n, c, h, wd = x.shape
    cout, _, kh, kw = w.shape
    sh, sw = strides
    x = np.pad(x, ((0, 0), (0, 0), (pads[0], pads[2]), (pads[1], pads[3])))
    oh = (x.shape[2] - kh) // sh + 1
    ow = (x.shape[3] - kw) // sw + 1
    y = np.zeros((n, cout, oh, ow))
    for i in range(kh):
        for j in range(kw):
            patch = x[:, :, i:i + sh * oh:sh, j:j + sw * ow:sw]  # [n, c, oh, ow]
            y += np.einsum("nchw,oc->nohw", patch, w[:, :, i, j])
    return y + (0 if b is None else b.reshape(1, -1, 1, 1))


def _layer_norm(x, scale, bias, axis, epsilon):
    axes = tuple(range(axis % x.ndim, x.ndim))
    mean = x.mean(axis=axes, keepdims=True)
    var = ((x - mean) ** 2).mean(axis=axes, keepdims=True)
    return (x - mean) / np.sqrt(var + epsilon) * scale + bias


def _softmax(x, axis):
    e = np.exp(x - x.max(axis=axis, keepdims=True))
    return e / e.sum(axis=axis, keepdims=True)


def _slice(x, starts, ends, axes=None, steps=None):
    index = [slice(None)] * x.ndim
    axes = range(len(starts)) if axes is None else axes
    steps = [1] * len(starts) if steps is None else steps
    for s, e, a, k in zip(starts, ends, axes, steps):
        index[int(a)] = slice(int(s), int(e), int(k))
    return x[tuple(index)]


def _gemm(a, b, c=None, alpha=1.0, beta=1.0, transA=0, transB=0):
    y = alpha * ((a.T if transA else a) @ (b.T if transB else b))
    return y if c is None else y + beta * c


# every op export_onnx emits: inputs (None for an absent optional one), attributes -> output
OPS = {
    "Gemm": lambda i, a: _gemm(*i, **a),
    "MatMul": lambda i, a: i[0] @ i[1],
    "Add": lambda i, a: i[0] + i[1],
    "Sub": lambda i, a: i[0] - i[1],
    "Mul": lambda i, a: i[0] * i[1],
    "Div": lambda i, a: i[0] / i[1],
    "Tanh": lambda i, a: np.tanh(i[0]),
    "Sigmoid": lambda i, a: 1 / (1 + np.exp(-i[0])),
    "Elu": lambda i, a: np.where(i[0] > 0, i[0], a.get("alpha", 1.0) * np.expm1(np.minimum(i[0], 0))),
    "Relu": lambda i, a: np.maximum(i[0], 0),
    "Softmax": lambda i, a: _softmax(i[0], a.get("axis", -1)),
    "Concat": lambda i, a: np.concatenate(i, axis=a["axis"]),
    "Slice": lambda i, a: _slice(*i),
    "Flatten": lambda i, a: i[0].reshape(int(np.prod(i[0].shape[:a.get("axis", 1)])), -1),
    "Identity": lambda i, a: i[0],
    "Clip": lambda i, a: np.clip(i[0], i[1], i[2]),
    "Conv": lambda i, a: _conv(i[0], i[1], i[2] if len(i) > 2 else None, a["strides"], a["pads"]),
    "LayerNormalization": lambda i, a: _layer_norm(*i, a.get("axis", -1), a.get("epsilon", 1e-5)),
}


class Evaluator:
    """Runs a graph's nodes in their (topological) order on float64 numpy arrays."""

    def __init__(self, model):
        self.graph = model.graph
        self.constants = {}
        for t in self.graph.initializer:
            v = numpy_helper.to_array(t)
            self.constants[t.name] = v.astype(np.float64) if v.dtype == np.float32 else v
        self.nodes = []
        for n in self.graph.node:
            if n.op_type not in OPS:
                raise ValueError(f"node {n.name}: op {n.op_type} is not in this evaluator")
            attrs = {a.name: helper.get_attribute_value(a) for a in n.attribute}
            self.nodes.append((OPS[n.op_type], list(n.input), attrs, list(n.output)))

    def __call__(self, feeds):
        values = dict(self.constants)
        values.update({k: np.asarray(v, dtype=np.float64) for k, v in feeds.items()})
        for op, inputs, attrs, outputs in self.nodes:
            values[outputs[0]] = op([values[i] if i else None for i in inputs], attrs)
        return {o.name: values[o.name] for o in self.graph.output}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("model", help="an ONNX file written by export_onnx (beside its .steps.bin)")
    parser.add_argument("--tolerance", type=float, default=1e-5,
                        help="largest accepted |ONNX - C++| / max(1, max |C++|) (default 1e-5)")
    args = parser.parse_args()
    model = onnx.load(args.model)
    onnx.checker.check_model(model, full_check=True)
    opsets = {o.domain: o.version for o in model.opset_import}
    meta = {p.key: p.value for p in model.metadata_props}
    print(f"{args.model}: onnx.checker full_check passed (IR {model.ir_version}, opset "
          f"{opsets.get('', '?')}, {len(model.graph.node)} nodes, method {meta.get('method', '?')})")

    steps, _ = wmloco_weights.read(args.model + ".steps.bin")
    evaluate = Evaluator(model)
    inputs = {i.name for i in model.graph.input}
    recurrent = "h" in inputs
    depth_shape = [d.dim_value for d in next(
        (i for i in model.graph.input if i.name == "depth"), model.graph.input[0]
    ).type.tensor_type.shape.dim[1:]]
    count = steps["action"].shape[1]
    errors = {"action": 0.0, "h": 0.0, "z": 0.0} if recurrent else {"action": 0.0}
    sizes = dict.fromkeys(errors, 0.0)
    def observations(k):
        feeds = {"proprio": steps["proprio"][:, k][None]}
        if "command" in inputs:
            feeds["command"] = steps["command"][:, k][None]
        if "depth" in inputs:
            feeds["depth"] = steps["depth"][:, k].reshape([1] + depth_shape)
        if "latent_noise" in inputs:  # the policy samples its latent: the draws it made
            feeds["latent_noise"] = steps["latent_noise"][:, k][None]
        return feeds

    if recurrent:
        # a fresh episode's state: the learned initial h (a graph output), z = 0, no action
        zeros = {"h": np.zeros((1, len(steps["h"]))), "z": np.zeros((1, len(steps["z"]))),
                 "prev_action": np.zeros((1, len(steps["action"])))}
        fresh = {**zeros, "h": evaluate({**observations(0), **zeros})["initial_deter"]}
    for k in range(count):
        feeds = observations(k)
        if recurrent:
            if steps["start"][0, k]:
                h, z, prev_action = fresh["h"], fresh["z"], fresh["prev_action"]
            feeds.update({"h": h, "z": z, "prev_action": prev_action})
        out = evaluate(feeds)
        got = {"action": out["action"]}
        if recurrent:
            got.update({"h": out["h_next"], "z": out["z_next"]})
            h, z, prev_action = out["h_next"], out["z_next"], out["action"]
        for name, value in got.items():
            want = steps[name][:, k].astype(np.float64)
            errors[name] = max(errors[name], float(np.abs(value[0] - want).max()))
            sizes[name] = max(sizes[name], float(np.abs(want).max()))
    worst = 0.0
    for name in errors:
        relative = errors[name] / max(1.0, sizes[name])
        worst = max(worst, relative)
        print(f"  {name:7s} max |ONNX - C++| = {errors[name]:.3e} over {count} steps "
              f"(max |C++| {sizes[name]:.3g}; relative {relative:.3e})")
    passed = worst <= args.tolerance
    print(f"parity {'within' if passed else 'ABOVE'} {args.tolerance:g}: "
          f"{int(steps['start'].sum())} episode start(s) in {count} steps")
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
