#!/usr/bin/python3
"""PyTorch reference fixtures for the wmloco nn module (tests/nn/parity_test.cpp).

Run from the repository root with the Python that has PyTorch 1.13:

    /usr/bin/python3 tools/torch_reference/make_nn_fixtures.py tests/nn/data

Every case draws its inputs and weights in float32 from a fixed seed (so C++ reads exactly the
same numbers), then evaluates the forward pass, a loss L = sum(y * seed) and its gradients in
float64, so the reference carries no float32 rounding of its own.

File format (one file per case, text): lines starting with '#' are comments; each tensor is a
line "tensor <name> <rows> <cols>" followed by one line of rows*cols values in %.17g, in wmloco's
column-major layout: a batch of vectors is [features x batch], a Linear weight is [out x in],
Conv2d weights [Cout, Cin, kh, kw] are [Cin*kh*kw x Cout] and ConvTranspose2d weights
[Cin, Cout, kh, kw] are [Cout*kh*kw x Cin] (PyTorch's contiguous memory, unchanged). Names of
weights are the arena names the C++ layers register; "d.<name>" is dL/d<name>.
"""
import os
import sys

import numpy as np
import torch
import torch.nn.functional as F

torch.set_default_dtype(torch.float64)


def draw(gen, *shape, scale=1.0):
    """float32 normal numbers, returned as float64 tensors (exactly representable)."""
    x = torch.randn(*shape, generator=gen, dtype=torch.float32) * scale
    return x.to(torch.float64).requires_grad_(True)


class Writer:
    def __init__(self, path, comment):
        self.f = open(path, "w")
        self.f.write("# " + comment + "\n")

    def matrix(self, name, m):
        """m: a 2-D array already in wmloco's orientation."""
        m = np.asarray(m.detach() if torch.is_tensor(m) else m, dtype=np.float64)
        if m.ndim == 1:
            m = m.reshape(-1, 1)
        rows, cols = m.shape
        self.f.write(f"tensor {name} {rows} {cols}\n")
        self.f.write(" ".join(f"{v:.17g}" for v in m.flatten(order="F")) + "\n")

    def batch(self, name, x):
        """x: [batch, ...] in PyTorch's layout -> [features x batch]."""
        self.matrix(name, x.detach().reshape(x.shape[0], -1).T)

    def flat(self, name, x, rows, cols):
        """PyTorch's contiguous memory of x seen as a column-major rows x cols matrix."""
        v = x.detach().contiguous().reshape(-1).numpy()
        self.matrix(name, v.reshape(cols, rows).T)

    def close(self):
        self.f.close()


def loss_and_grads(y, seed, tensors):
    loss = (y * seed).sum()
    return torch.autograd.grad(loss, tensors)


def linear_case(out_dir):
    g = torch.Generator().manual_seed(11)
    w, b, x = draw(g, 4, 5), draw(g, 4), draw(g, 3, 5)
    y = F.linear(x, w, b)
    seed = draw(g, *y.shape)
    dx, dw, db = loss_and_grads(y, seed, [x, w, b])
    f = Writer(os.path.join(out_dir, "linear.txt"), "nn.Linear(5, 4), batch 3")
    f.matrix("l.w", w), f.matrix("l.b", b), f.batch("x", x), f.batch("seed", seed)
    f.batch("y", y), f.batch("dx", dx), f.matrix("d.l.w", dw), f.matrix("d.l.b", db)
    f.close()


def layer_norm_case(out_dir):
    g = torch.Generator().manual_seed(12)
    x, gamma, beta = draw(g, 4, 6, scale=2.0), draw(g, 6), draw(g, 6)
    y = F.layer_norm(x, (6,), gamma, beta, eps=1e-3)
    seed = draw(g, *y.shape)
    dx, dg, db = loss_and_grads(y, seed, [x, gamma, beta])
    f = Writer(os.path.join(out_dir, "layer_norm.txt"), "nn.LayerNorm(6, eps=1e-3), batch 4")
    f.matrix("ln.gamma", gamma), f.matrix("ln.beta", beta), f.batch("x", x)
    f.batch("seed", seed), f.batch("y", y), f.batch("dx", dx)
    f.matrix("d.ln.gamma", dg), f.matrix("d.ln.beta", db)
    f.close()


def gru_case(out_dir):
    """The DreamerV3 / WMP LayerNorm-GRU cell, written out from its definition."""
    g = torch.Generator().manual_seed(13)
    inp, deter, batch = 5, 4, 3
    w = draw(g, 3 * deter, inp + deter, scale=0.5)
    gamma, beta = draw(g, 3 * deter), draw(g, 3 * deter)
    x, h = draw(g, batch, inp), draw(g, batch, deter)
    parts = F.layer_norm(F.linear(torch.cat([x, h], -1), w), (3 * deter,), gamma, beta, eps=1e-3)
    reset, cand, update = torch.split(parts, deter, -1)
    reset = torch.sigmoid(reset)
    cand = torch.tanh(reset * cand)
    update = torch.sigmoid(update - 1)
    y = update * cand + (1 - update) * h
    seed = draw(g, *y.shape)
    dx, dh, dw, dg, db = loss_and_grads(y, seed, [x, h, w, gamma, beta])
    f = Writer(os.path.join(out_dir, "gru.txt"), "LN-GRU cell, input 5, deter 4, batch 3")
    f.matrix("gru.w", w), f.matrix("gru.ln.gamma", gamma), f.matrix("gru.ln.beta", beta)
    f.batch("x", x), f.batch("h", h), f.batch("seed", seed), f.batch("y", y)
    f.batch("dx", dx), f.batch("dh", dh), f.matrix("d.gru.w", dw)
    f.matrix("d.gru.ln.gamma", dg), f.matrix("d.gru.ln.beta", db)
    f.close()


def conv_case(out_dir):
    g = torch.Generator().manual_seed(14)
    cin, cout, k = 2, 3, 4
    w, b, x = draw(g, cout, cin, k, k), draw(g, cout), draw(g, 2, cin, 6, 7)
    y = F.conv2d(x, w, b, stride=2, padding=1)
    seed = draw(g, *y.shape)
    dx, dw, db = loss_and_grads(y, seed, [x, w, b])
    f = Writer(os.path.join(out_dir, "conv2d.txt"),
               "nn.Conv2d(2, 3, 4, stride 2, padding 1) on 2 x 6 x 7, batch 2 -> 3 x 3 x 3")
    f.flat("c.w", w, cin * k * k, cout), f.matrix("c.b", b), f.batch("x", x)
    f.batch("seed", seed), f.batch("y", y), f.batch("dx", dx)
    f.flat("d.c.w", dw, cin * k * k, cout), f.matrix("d.c.b", db)
    f.close()


def conv_transpose_case(out_dir):
    g = torch.Generator().manual_seed(15)
    cin, cout, k = 3, 2, 4
    w, b, x = draw(g, cin, cout, k, k), draw(g, cout), draw(g, 2, cin, 3, 4)
    y = F.conv_transpose2d(x, w, b, stride=2, padding=1, output_padding=(1, 0))
    seed = draw(g, *y.shape)
    dx, dw, db = loss_and_grads(y, seed, [x, w, b])
    f = Writer(os.path.join(out_dir, "conv_transpose2d.txt"),
               "nn.ConvTranspose2d(3, 2, 4, stride 2, padding 1, output_padding (1, 0)) on "
               "3 x 3 x 4, batch 2 -> 2 x 7 x 8")
    f.flat("ct.w", w, cout * k * k, cin), f.matrix("ct.b", b), f.batch("x", x)
    f.batch("seed", seed), f.batch("y", y), f.batch("dx", dx)
    f.flat("d.ct.w", dw, cout * k * k, cin), f.matrix("d.ct.b", db)
    f.close()


def moe_case(out_dir):
    """Softmax gate over 3 experts, each Linear(5, 6) -> ELU -> Linear(6, 3)."""
    g = torch.Generator().manual_seed(16)
    inp, out, experts, hidden, batch = 5, 3, 3, 6, 4
    gate_w, gate_b = draw(g, experts, inp), draw(g, experts)
    ew = [(draw(g, hidden, inp, scale=0.5), draw(g, hidden), draw(g, out, hidden, scale=0.5),
           draw(g, out)) for _ in range(experts)]
    x = draw(g, batch, inp)
    gates = torch.softmax(F.linear(x, gate_w, gate_b), -1)
    y = sum(gates[:, k:k + 1] * F.linear(F.elu(F.linear(x, w0, b0)), w1, b1)
            for k, (w0, b0, w1, b1) in enumerate(ew))
    seed = draw(g, *y.shape)
    tensors = [x, gate_w, gate_b] + [t for e in ew for t in e]
    grads = loss_and_grads(y, seed, tensors)
    f = Writer(os.path.join(out_dir, "moe.txt"), "MoE: 3 experts [5 -> 6 ELU -> 3], batch 4")
    f.batch("x", x), f.batch("seed", seed), f.batch("y", y), f.batch("dx", grads[0])
    names = ["moe.gate.w", "moe.gate.b"] + [f"moe.expert{k}.{n}" for k in range(experts)
                                            for n in ("l0.w", "l0.b", "l1.w", "l1.b")]
    for name, t, d in zip(names, tensors[1:], grads[1:]):
        f.matrix(name, t), f.matrix("d." + name, d)
    f.close()


def adam_case(out_dir):
    """torch.optim.Adam (lr 1e-2, weight_decay 0.01) for 5 steps on a 3 x 2 tensor."""
    g = torch.Generator().manual_seed(17)
    p = draw(g, 3, 2).detach().requires_grad_(True)
    f = Writer(os.path.join(out_dir, "adam.txt"),
               "torch.optim.Adam(lr=1e-2, betas=(0.9, 0.999), eps=1e-8, weight_decay=0.01)")
    f.matrix("p0", p)
    opt = torch.optim.Adam([p], lr=1e-2, betas=(0.9, 0.999), eps=1e-8, weight_decay=0.01)
    for step in range(1, 6):
        grad = draw(g, 3, 2, scale=10.0 ** (1 - step)).detach()
        p.grad = grad.clone()
        opt.step()
        f.matrix(f"g{step}", grad), f.matrix(f"p{step}", p)
    f.close()


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else "tests/nn/data"
    os.makedirs(out_dir, exist_ok=True)
    for case in (linear_case, layer_norm_case, gru_case, conv_case, conv_transpose_case,
                 moe_case, adam_case):
        case(out_dir)


if __name__ == "__main__":
    main()
