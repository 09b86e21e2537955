#pragma once
/// \file The nn module: parameter arena, layers (Linear, MLP, LayerNorm, LN-GRU, conv encoder /
/// decoder, mixture of experts, diagonal Gaussian), initialisers, Adam, clipping, weight files.
#include <wmloco/nn/activation.hpp>
#include <wmloco/nn/adam.hpp>
#include <wmloco/nn/arena.hpp>
#include <wmloco/nn/conv.hpp>
#include <wmloco/nn/gaussian.hpp>
#include <wmloco/nn/gru.hpp>
#include <wmloco/nn/init.hpp>
#include <wmloco/nn/layer_norm.hpp>
#include <wmloco/nn/linear.hpp>
#include <wmloco/nn/mlp.hpp>
#include <wmloco/nn/moe.hpp>
#include <wmloco/nn/normalizer.hpp>
#include <wmloco/nn/serialize.hpp>
