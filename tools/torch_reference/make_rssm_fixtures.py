#!/usr/bin/python3
"""PyTorch reference for tests/rssm/parity_test.cpp: the RSSM world model of
include/wmloco/rssm (LN-GRU transition, Gaussian prior / posterior with std = 2·sigmoid(x/2) + 0.1,
learned initial state, proprio / depth / reward decoders, feature head) and L_WM, written here
from the architecture's description with torch.nn layers, torch.distributions for the KL and
autograd for the gradients.

Run from anywhere with Debian's python3-torch (PyTorch 1.13):
    /usr/bin/python3 tools/torch_reference/make_rssm_fixtures.py
Writes tests/rssm/data/{weights,observe_step,unroll}.txt. Deterministic (fixed seed).

Weights (PyTorch's default initialisation, LayerNorm affines and h0 perturbed so that they
matter) and inputs are drawn in float32 and the reference is evaluated in float64. The
reparameterisation noise eps is exported, so the C++ side replays the same latents. Tensor
names are the arena names of rssm::make_weights(cfg, arena, "wm", rng); "d.<name>" is
dL_WM/d<name>, batches are [features x samples], sequences time-major (column t·N + n).
"""
import math
import os
import sys

import torch
import torch.nn.functional as F
from torch import nn
from torch.distributions import Normal, kl_divergence

sys.path.insert(0, os.path.dirname(__file__))
from fixture_io import write_fixture  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
OUT = os.path.join(ROOT, "tests", "rssm", "data")

# the rssm::Config of the C++ test (parity_config there)
DETER, STOCH, HIDDEN, EMBED, ACTION, PROPRIO = 12, 6, 8, 5, 3, 4
IMAGE = (1, 5, 4)  # depth C, H, W: 5 x 4 -> 2 x 2 -> 1 x 1, so the decoder needs output padding
STAGES, KERNEL, STRIDE, PADDING = [2, 4], 4, 2, 1
DECODER_HIDDEN, FEATURE_HIDDEN, FEATURE = [8], [8], 4
LN_EPS, MIN_STD = 1e-3, 0.1
FEAT = DETER + STOCH
T, N = 16, 3
STARTS = [(0, 1), (6, 0), (11, 2)]  # (step, env) episode starts of the unroll

# the two loss settings: the defaults, and KL balancing with free nats and unequal scales
PLAIN = dict(proprio=1.0, depth=1.0, reward=1.0, beta=1.0, balancing=False, free_nats=0.0)
BALANCED = dict(proprio=0.5, depth=2.0, reward=0.3, balancing=True, dyn=0.5, rep=0.1,
                free_nats=1.0)


class Mlp(nn.Module):
    """Per hidden layer Linear -> [LayerNorm] -> act ("l<i>", "ln<i>"), then a Linear out."""

    def __init__(self, inp, hidden, out, act, norm):
        super().__init__()
        self.act, self.norm, self.layers = act, norm, len(hidden)
        for i, h in enumerate(hidden):
            self.add_module(f"l{i}", nn.Linear(inp, h))
            if norm:
                self.add_module(f"ln{i}", nn.LayerNorm(h, eps=LN_EPS))
            inp = h
        self.add_module(f"l{len(hidden)}", nn.Linear(inp, out))

    def forward(self, x):
        for i in range(self.layers):
            x = getattr(self, f"l{i}")(x)
            if self.norm:
                x = getattr(self, f"ln{i}")(x)
            x = self.act(x)
        return getattr(self, f"l{self.layers}")(x)


class LnGru(nn.Module):
    """DreamerV3's cell: [r; c; u] = LN(W [x; h]), h' = u tanh(σ(r) c) + (1 - u) h, u = σ(ũ - 1)."""

    def __init__(self, inp, size):
        super().__init__()
        self.size = size
        self.w = nn.Parameter(torch.empty(3 * size, inp + size))
        nn.init.kaiming_uniform_(self.w, a=math.sqrt(5))  # nn.Linear's default
        self.ln = nn.LayerNorm(3 * size, eps=LN_EPS)

    def forward(self, x, h):
        reset, cand, update = self.ln(F.linear(torch.cat([x, h], -1), self.w)).split(self.size, -1)
        cand = torch.tanh(torch.sigmoid(reset) * cand)
        update = torch.sigmoid(update - 1)
        return update * cand + (1 - update) * h


class DepthDecoder(nn.Module):
    """Linear -> LN -> SiLU to the deepest encoder grid, then ConvTranspose2d back through the
    encoder's grids (LN over the whole C x H x W map and SiLU after all but the last)."""

    def __init__(self):
        super().__init__()
        grids = [IMAGE[1:]]
        for _ in STAGES:
            h, w = grids[-1]
            grids.append(((h + 2 * PADDING - KERNEL) // STRIDE + 1,
                          (w + 2 * PADDING - KERNEL) // STRIDE + 1))
        self.grid = (STAGES[-1],) + grids[-1]
        self.fc = nn.Linear(FEAT, math.prod(self.grid))
        self.ln_fc = nn.LayerNorm(math.prod(self.grid), eps=LN_EPS)
        self.order = list(reversed(range(len(STAGES))))  # deconv<i> maps grid i + 1 to grid i
        for i in self.order:
            (h, w), (th, tw) = grids[i + 1], grids[i]
            pad = (th - ((h - 1) * STRIDE - 2 * PADDING + KERNEL),
                   tw - ((w - 1) * STRIDE - 2 * PADDING + KERNEL))
            cout = IMAGE[0] if i == 0 else STAGES[i - 1]
            self.add_module(f"deconv{i}", nn.ConvTranspose2d(STAGES[i], cout, KERNEL, STRIDE,
                                                             PADDING, output_padding=pad))
            if i > 0:
                self.add_module(f"ln{i}", nn.LayerNorm((cout, th, tw), eps=LN_EPS))

    def forward(self, x):
        x = F.silu(self.ln_fc(self.fc(x))).reshape(-1, *self.grid)
        for i in self.order:
            x = getattr(self, f"deconv{i}")(x)
            if i > 0:
                x = F.silu(getattr(self, f"ln{i}")(x))
        return x.reshape(x.shape[0], -1)


class Rssm(nn.Module):
    def __init__(self):
        super().__init__()
        self.input = nn.Linear(STOCH + ACTION, HIDDEN, bias=False)
        self.input_norm = nn.LayerNorm(HIDDEN, eps=LN_EPS)
        self.gru = LnGru(HIDDEN, DETER)
        self.prior = Mlp(DETER, [HIDDEN], 2 * STOCH, F.silu, True)
        self.posterior = Mlp(DETER + EMBED, [HIDDEN], 2 * STOCH, F.silu, True)
        self.initial = nn.Parameter(torch.zeros(DETER))
        self.proprio_decoder = Mlp(FEAT, DECODER_HIDDEN, PROPRIO, F.silu, True)
        self.depth_decoder = DepthDecoder()
        self.reward_decoder = Mlp(FEAT, DECODER_HIDDEN, 1, F.silu, True)
        self.feature_head = Mlp(DETER, FEATURE_HIDDEN, FEATURE, F.elu, False)

    def observe(self, h, z, a, e, start, eps):
        """One posterior step; `start` [N] bool resets (h, z, a) to (tanh(h0), 0, 0) first."""
        s = start[:, None]
        h = torch.where(s, torch.tanh(self.initial).expand_as(h), h)
        z = torch.where(s, torch.zeros_like(z), z)
        a = torch.where(s, torch.zeros_like(a), a)
        h = self.gru(F.silu(self.input_norm(self.input(torch.cat([z, a], -1)))), h)
        prior = self.prior(h)
        posterior = self.posterior(torch.cat([h, e], -1))
        mean, std = gaussian(posterior)
        return h, mean + std * eps, prior, posterior

    def decode(self, h, z):
        feat = torch.cat([h, z], -1)
        return self.proprio_decoder(feat), self.depth_decoder(feat), self.reward_decoder(feat)


def gaussian(stats):
    mean, raw = stats.split(STOCH, -1)
    return mean, 2 * torch.sigmoid(raw / 2) + MIN_STD


def arena_tensors(model):
    """(arena name, parameter) in wmloco's names; layouts converted by `wm`."""
    names = {nn.Linear: ("w", "b"), nn.ConvTranspose2d: ("w", "b"), nn.LayerNorm: ("gamma", "beta")}
    out = []
    for mname, module in model.named_modules():
        for pname, p in module.named_parameters(recurse=False):
            kind = names.get(type(module))
            leaf = kind[("weight", "bias").index(pname)] if kind else pname
            out.append((f"wm.{mname}.{leaf}" if mname else f"wm.{leaf}", p))
    return out


def wm(t):
    """A parameter in wmloco's layout: ConvTranspose2d [Cin, Cout, kh, kw] -> [Cout·kh·kw x Cin]
    (the contiguous memory), a map LayerNorm's [C, H, W] -> [C·H·W x 1], vectors -> [n x 1]."""
    if t.dim() == 4:
        return t.reshape(t.shape[0], -1).t()
    if t.dim() == 3:
        return t.reshape(-1)
    return t


def batch(x):
    """[samples, ...] -> [features x samples]."""
    return x.reshape(x.shape[0], -1).t()


def draw(*shape):
    """float32 normals as float64 (exactly representable)."""
    return torch.randn(*shape, dtype=torch.float32).double()


def make_model():
    torch.manual_seed(20260303)
    model = Rssm()  # float32 default initialisation
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, nn.LayerNorm):
                m.weight.add_(0.3 * torch.randn_like(m.weight))
                m.bias.add_(0.3 * torch.randn_like(m.bias))
        model.initial.copy_(0.5 * torch.randn(DETER))
    return model.double()


def observe_case(model):
    h, z = torch.tanh(draw(N, DETER)), draw(N, STOCH)
    a, e, eps = draw(N, ACTION), draw(N, EMBED), draw(N, STOCH)
    start = torch.tensor([False, True, False])
    with torch.no_grad():
        h1, z1, prior, posterior = model.observe(h, z, a, e, start, eps)
        proprio, depth, reward = model.decode(h1, z1)
        feature = model.feature_head(h1)
    (pm, ps), (qm, qs) = gaussian(prior), gaussian(posterior)
    tensors = {"h_prev": h, "z_prev": z, "action": a, "embed": e, "start": start.double(),
               "eps": eps, "h": h1, "z": z1, "prior_mean": pm, "prior_std": ps,
               "posterior_mean": qm, "posterior_std": qs, "proprio": proprio, "depth": depth,
               "reward": reward, "feature": feature}
    write_fixture(os.path.join(OUT, "observe_step.txt"),
                  {k: batch(v) for k, v in tensors.items()},
                  f"one RSSM observe step of {N} envs, env 1 starting an episode, then the "
                  f"decoders and the feature head; make_rssm_fixtures.py, "
                  f"torch {torch.__version__}")


def loss_terms(model, seq, opt):
    """L_WM over the unroll of `seq` (time-major [T, N, ...] tensors)."""
    h, z = seq["h_init"], seq["z_init"]
    hs, zs, priors, posts = [], [], [], []
    for k in range(T):
        h, z, prior, post = model.observe(h, z, seq["action"][k], seq["embed"][k],
                                          seq["start"][k], seq["eps"][k])
        hs.append(h), zs.append(z), priors.append(prior), posts.append(post)
    flat = lambda xs: torch.stack(xs).reshape(T * N, -1)  # noqa: E731
    h, z, prior, post = flat(hs), flat(zs), flat(priors), flat(posts)
    proprio, depth, reward = model.decode(h, z)
    terms = {"proprio": F.mse_loss(proprio, seq["proprio"].reshape(T * N, -1)),
             "depth": F.mse_loss(depth, seq["depth"].reshape(T * N, -1)),
             "reward": F.mse_loss(reward, seq["reward"].reshape(T * N, -1))}

    def kl(q, p):  # per sample, then the free-nats floor, then the mean
        value = kl_divergence(Normal(*gaussian(q)), Normal(*gaussian(p))).sum(-1)
        return torch.clamp(value, min=opt["free_nats"]).mean(), value

    if opt["balancing"]:
        terms["kl_dyn"], per_sample = kl(post.detach(), prior)
        terms["kl_rep"], _ = kl(post, prior.detach())
        terms["kl"] = opt["dyn"] * terms["kl_dyn"] + opt["rep"] * terms["kl_rep"]
        kl_term = terms["kl"]
    else:
        terms["kl"], per_sample = kl(post, prior)
        kl_term = opt["beta"] * terms["kl"]
    terms["total"] = (opt["proprio"] * terms["proprio"] + opt["depth"] * terms["depth"]
                      + opt["reward"] * terms["reward"] + kl_term)
    return terms, per_sample.detach()


def unroll_case(model):
    seq = {"h_init": torch.tanh(draw(N, DETER)), "z_init": draw(N, STOCH),
           "embed": draw(T, N, EMBED).requires_grad_(True), "action": draw(T, N, ACTION),
           "eps": draw(T, N, STOCH), "proprio": draw(T, N, PROPRIO),
           "depth": torch.rand(T, N, math.prod(IMAGE), dtype=torch.float32).double(),
           "reward": draw(T, N, 1)}
    seq["start"] = torch.zeros(T, N, dtype=torch.bool)
    for k, n in STARTS:
        seq["start"][k, n] = True
    time_major = lambda x: x.reshape(T * N, -1).t()  # noqa: E731
    tensors = {"h_init": batch(seq["h_init"]), "z_init": batch(seq["z_init"])}
    for key in ("embed", "action", "eps", "proprio", "depth", "reward"):
        tensors[key] = time_major(seq[key])
    tensors["start"] = time_major(seq["start"].double())
    params = arena_tensors(model)
    for prefix, opt in (("plain", PLAIN), ("balanced", BALANCED)):
        terms, per_sample = loss_terms(model, seq, opt)
        if opt["free_nats"] > 0:
            # the floor must bind for some samples and not others, away from the kink
            below = (per_sample < opt["free_nats"]).sum().item()
            assert 0.2 * T * N < below < 0.8 * T * N, f"free nats binds {below} of {T * N}"
            margin = (per_sample - opt["free_nats"]).abs().min().item()
            assert margin > 1e-3, f"a sample's KL is {margin} from the floor"
            print(f"{prefix}: free nats {opt['free_nats']} binds {below} of {T * N} samples, "
                  f"the closest KL {margin:.3g} away")
        inputs = [p for _, p in params] + [seq["embed"]]
        grads = torch.autograd.grad(terms["total"], inputs, allow_unused=True)
        grads = [torch.zeros_like(x) if g is None else g for x, g in zip(inputs, grads)]
        for key, value in terms.items():
            tensors[f"{prefix}.{key}"] = value
        for (name, p), g in zip(params, grads):
            tensors[f"{prefix}.d.{name}"] = wm(g)
        tensors[f"{prefix}.d.embed"] = time_major(grads[-1])
    write_fixture(os.path.join(OUT, "unroll.txt"), tensors,
                  f"a {T}-step unroll of {N} envs with episode starts at (step, env) {STARTS}, "
                  f"L_WM terms and gradients for\nplain: {PLAIN}\nbalanced: {BALANCED}\n"
                  f"make_rssm_fixtures.py, torch {torch.__version__}")


def main():
    os.makedirs(OUT, exist_ok=True)
    model = make_model()
    write_fixture(os.path.join(OUT, "weights.txt"),
                  {name: wm(p) for name, p in arena_tensors(model)},
                  f"RSSM weights (arena names under 'wm'), deter {DETER}, stoch {STOCH}, hidden "
                  f"{HIDDEN}, embed {EMBED}, action {ACTION}, proprio {PROPRIO}, depth {IMAGE}, "
                  f"stages {STAGES}, decoder hidden {DECODER_HIDDEN}, feature hidden "
                  f"{FEATURE_HIDDEN} -> {FEATURE}; make_rssm_fixtures.py, torch "
                  f"{torch.__version__}")
    torch.manual_seed(20260304)
    observe_case(model)
    unroll_case(model)
    for f in sorted(os.listdir(OUT)):
        print(f"wrote tests/rssm/data/{f} ({os.path.getsize(os.path.join(OUT, f))} bytes)")


if __name__ == "__main__":
    main()
