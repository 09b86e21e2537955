"""Writes tensors in the fixture format read by tests/support/fixture.hpp.

Each tensor: a line `tensor <name> <rows> <cols>` and its values column-major on one line.
A 1-D tensor of n values is written as n x 1. Values are float64 printed with 17 digits so the
C++ side reads exactly what PyTorch computed.
"""
import torch


def write_fixture(path, tensors, comment):
    with open(path, "w") as f:
        for line in comment.strip().splitlines():
            f.write(f"# {line}\n")
        for name, t in tensors.items():
            t = t.detach().to(torch.float64)
            if t.dim() == 0:
                t = t.reshape(1, 1)
            elif t.dim() == 1:
                t = t.reshape(-1, 1)
            assert t.dim() == 2, f"{name}: write 2-D tensors (got {tuple(t.shape)})"
            rows, cols = t.shape
            values = t.t().contiguous().reshape(-1).tolist()  # column-major
            f.write(f"tensor {name} {rows} {cols}\n")
            f.write(" ".join(f"{v:.17g}" for v in values) + "\n")
