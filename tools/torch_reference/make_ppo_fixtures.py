"""PyTorch reference values for tests/ppo: GAE with dones and time-outs, and the PPO loss with
its gradients, computed the way rsl_rl 2.x computes them (rsl_rl/algorithms/ppo.py,
rsl_rl/storage/rollout_storage.py), written independently here from that description.

Run (Debian's python3-torch, PyTorch 1.13):
    /usr/bin/python3 tools/torch_reference/make_ppo_fixtures.py
Writes tests/ppo/data/{gae,ppo_loss}.txt. Deterministic (fixed seed).
"""
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(__file__))
from fixture_io import write_fixture  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
torch.manual_seed(20261212)
torch.set_default_dtype(torch.float64)

# ---- GAE over T = 12 steps of N = 5 envs with dones and time-outs ---------------------------
T, N, gamma, lam = 12, 5, 0.99, 0.95
rewards = torch.randn(T, N)
values = torch.randn(T, N)
last_values = torch.randn(1, N)
dones = (torch.rand(T, N) < 0.15).double()
time_outs = dones * (torch.rand(T, N) < 0.5).double()
boot = rewards + gamma * values * time_outs  # rsl_rl: bootstrap time-outs at collection
returns = torch.zeros(T, N)
advantage = torch.zeros(N)
for step in reversed(range(T)):
    next_values = last_values[0] if step == T - 1 else values[step + 1]
    not_terminal = 1.0 - dones[step]
    delta = boot[step] + not_terminal * gamma * next_values - values[step]
    advantage = delta + not_terminal * gamma * lam * advantage
    returns[step] = advantage + values[step]
adv = returns - values
adv_norm = (adv - adv.mean()) / (adv.std() + 1e-8)
write_fixture(os.path.join(ROOT, "tests/ppo/data/gae.txt"),
              {"rewards": rewards, "values": values, "last_values": last_values,
               "dones": dones, "time_outs": time_outs, "returns": returns,
               "advantages_normalized": adv_norm},
              f"GAE reference, gamma {gamma}, lambda {lam}; make_ppo_fixtures.py, torch "
              f"{torch.__version__}")

# ---- PPO loss on a batch of B = 32 samples, action dim A = 4 --------------------------------
B, A, clip, vcoef, ecoef = 32, 4, 0.2, 1.0, 0.01
mean = torch.randn(A, B, requires_grad=True)
log_std = (0.3 * torch.randn(A, 1)).requires_grad_(True)
value = torch.randn(1, B, requires_grad=True)
actions = torch.randn(A, B)
old_log_prob = torch.distributions.Normal(mean.detach() + 0.1 * torch.randn(A, B),
                                          log_std.detach().exp()).log_prob(actions).sum(0,
                                                                                      keepdim=True)
advantages = torch.randn(1, B)
returns_b = torch.randn(1, B)
old_values = value.detach() + 0.3 * torch.randn(1, B)

dist = torch.distributions.Normal(mean, log_std.exp().expand(A, B))
log_prob = dist.log_prob(actions).sum(0, keepdim=True)
entropy = dist.entropy().sum(0, keepdim=True)
ratio = torch.exp(log_prob - old_log_prob)
surrogate = -advantages * ratio
surrogate_clipped = -advantages * torch.clamp(ratio, 1.0 - clip, 1.0 + clip)
surrogate_loss = torch.max(surrogate, surrogate_clipped).mean()
value_clipped = old_values + (value - old_values).clamp(-clip, clip)
value_loss = torch.max((value - returns_b).pow(2), (value_clipped - returns_b).pow(2)).mean()
loss = surrogate_loss + vcoef * value_loss - ecoef * entropy.mean()
loss.backward()
write_fixture(os.path.join(ROOT, "tests/ppo/data/ppo_loss.txt"),
              {"mean": mean, "log_std": log_std, "value": value, "actions": actions,
               "old_log_prob": old_log_prob, "advantages": advantages, "returns": returns_b,
               "old_values": old_values, "surrogate_loss": surrogate_loss,
               "value_loss": value_loss, "entropy": entropy.mean(), "loss": loss,
               "d_mean": mean.grad, "d_log_std": log_std.grad, "d_value": value.grad},
              f"PPO loss reference (clip {clip}, value coef {vcoef}, entropy coef {ecoef}); "
              f"make_ppo_fixtures.py, torch {torch.__version__}")
print("wrote tests/ppo/data/gae.txt and tests/ppo/data/ppo_loss.txt")
