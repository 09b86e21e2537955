#!/usr/bin/env python3
"""The running normaliser's update (nn::Normalizer) in float32 against float64, 1 M single-sample
updates of one feature with mean mu0 -> mu1 (a linear drift) and std sigma: how far the running
mean and std end from the data's. Needs numpy. docs/results/gym/README.md quotes it.

  normaliser_precision.py
"""
import numpy as np

SAMPLES = 1_000_000


def running_stats(x, dtype):
    mean, var, count = dtype(0), dtype(1), 0.0
    for value in x.astype(dtype):
        count += 1.0
        rate = dtype(1.0 / count)
        delta = value - mean
        mean = dtype(mean + rate * delta)
        var = dtype(var + rate * (dtype(0) - var + delta * (value - mean)))
    return float(mean), float(np.sqrt(var))


def main():
    rng = np.random.default_rng(0)
    for mu0, mu1, sigma in [(1.3, 1.3, 0.05), (1.2, 1.4, 0.05), (8.0, 8.5, 0.02)]:
        x = np.linspace(mu0, mu1, SAMPLES) + sigma * rng.standard_normal(SAMPLES)
        for dtype in (np.float32, np.float64):
            mean, std = running_stats(x, dtype)
            print(f"mean {mu0} -> {mu1}, std {sigma}, {dtype.__name__}: mean off by "
                  f"{(mean - x.mean()) / sigma:+.3f} std, std x {std / x.std():.4f}")


if __name__ == "__main__":
    main()
