"""PyTorch reference for tests/amp: the AMP discriminator's least-squares GAN loss with the
gradient penalty on expert samples, computed with autograd's double backward
(torch.autograd.grad(create_graph=True)) as amp_rsl_rl does, so it independently checks the
analytic input-gradient construction in amp/discriminator.hpp.

Run: /usr/bin/python3 tools/torch_reference/make_amp_fixtures.py  (writes tests/amp/data/amp_loss.txt)
"""
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(__file__))
from fixture_io import write_fixture  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
torch.manual_seed(7)
torch.set_default_dtype(torch.float64)

state, hidden, lam = 3, [8, 5], 10.0
sizes = [2 * state] + hidden + [1]
layers = [torch.nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:])]
expert = torch.randn(7, 2 * state)
policy = torch.randn(6, 2 * state) + 0.5


def disc(x):
    for layer in layers[:-1]:
        x = torch.relu(layer(x))
    return layers[-1](x)


expert_in = expert.clone().requires_grad_(True)
d_expert = disc(expert_in)
d_policy = disc(policy)
expert_loss = torch.nn.functional.mse_loss(d_expert, torch.ones_like(d_expert))
policy_loss = torch.nn.functional.mse_loss(d_policy, -torch.ones_like(d_policy))
grad = torch.autograd.grad(d_expert, expert_in, torch.ones_like(d_expert), create_graph=True)[0]
grad_pen = lam * grad.norm(2, dim=1).pow(2).mean()
loss = 0.5 * (expert_loss + policy_loss) + grad_pen
loss.backward()

tensors = {"expert": expert.t(), "policy": policy.t(), "input_gradient": grad.detach().t()}
for i, layer in enumerate(layers):
    tensors[f"w{i}"] = layer.weight
    tensors[f"b{i}"] = layer.bias
    tensors[f"dw{i}"] = layer.weight.grad
    tensors[f"db{i}"] = layer.bias.grad
tensors.update({"expert_loss": expert_loss, "policy_loss": policy_loss, "grad_pen": grad_pen,
                "loss": loss})
os.makedirs(os.path.join(ROOT, "tests/amp/data"), exist_ok=True)
write_fixture(os.path.join(ROOT, "tests/amp/data/amp_loss.txt"), tensors,
              f"AMP LSGAN + gradient penalty (lambda {lam}), state {state}, hidden {hidden}; "
              f"make_amp_fixtures.py, torch {torch.__version__}")
print("wrote tests/amp/data/amp_loss.txt")
