#pragma once
/// \file Conv2d / ConvTranspose2d layers (PyTorch `nn.Conv2d`, `nn.ConvTranspose2d`), and the
/// depth-image encoder and decoder built from them.
///
/// Encoder (stage rule for the 1 × 18 × 32 depth image): `stage_channels.size()` stages of
/// [conv k×k stride s padding p → LayerNorm over the stage's whole C × H × W map → act]; with the
/// defaults (k 4, s 2, p 1, channels 16/32/64) 18 × 32 → 9 × 16 → 4 × 8 → 2 × 4, so the
/// embedding is 64 · 2 · 4 = 512. The decoder mirrors it: Linear → C_last × 2 × 4 → LayerNorm →
/// act, then transposed convs back through the encoder's grid sizes (each output_padding chosen
/// so the sizes match exactly, e.g. 4 × 8 → 9 × 16 needs output_padding (1, 0)), the last one to
/// the image channels with no norm and no activation.

#include <string>
#include <vector>

#include <wmloco/autodiff/conv.hpp>
#include <wmloco/nn/activation.hpp>
#include <wmloco/nn/layer_norm.hpp>
#include <wmloco/nn/linear.hpp>

namespace wmloco::nn {

using autodiff::Conv2dShape;

/// Handles of one (transposed) convolution: "<name>.w" (PyTorch memory layout, see
/// autodiff/conv.hpp) and "<name>.b" [Cout × 1].
struct Conv2d {
  Conv2dShape shape;
  bool transposed = false;
  Param w, b;
  Index in_size() const { return shape.in_channels * shape.height * shape.width; }
  Index out_size() const {
    return transposed ? shape.out_channels * shape.transpose_out_h() * shape.transpose_out_w()
                      : shape.out_channels * shape.conv_out_h() * shape.conv_out_w();
  }
};

/// What make_conv2d builds: the geometry, the direction and whether to learn a bias.
struct Conv2dConfig {
  Conv2dShape shape{};
  bool transposed = false;  ///< ConvTranspose2d instead of Conv2d
  bool bias = true;         ///< learn b [Cout × 1]
};

/// Registers a Conv2d or ConvTranspose2d, initialised as PyTorch does (kaiming-uniform a = √5
/// weights and U(±1/√fan_in) bias, fan_in from init.hpp's rule).
template <Scalar S>
Conv2d make_conv2d(ParamArena<S>& arena, const std::string& name, const Conv2dConfig& cfg,
                   core::Rng& rng) {
  const Conv2dShape& shape = cfg.shape;
  const bool transposed = cfg.transposed, bias = cfg.bias;
  autodiff::validate(shape, transposed);
  const Index k = shape.kernel_h * shape.kernel_w;
  const Index rows = (transposed ? shape.out_channels : shape.in_channels) * k;
  const Index cols = transposed ? shape.in_channels : shape.out_channels;
  Conv2d c{shape, transposed, arena.add(name + ".w", rows, cols), {}};
  if (bias) c.b = arena.add(name + ".b", shape.out_channels, 1);
  const Fans fans{rows, (transposed ? shape.in_channels : shape.out_channels) * k};
  kaiming_uniform(arena.value(c.w), fans, rng);
  if (bias) default_bias(arena.value(c.b), fans, rng);
  return c;
}

/// The convolution on the tape. \param x [in_size() × batch] \return [out_size() × batch]
template <Scalar S>
autodiff::Var forward(autodiff::Tape<S>& t, ParamArena<S>& arena, const Conv2d& c,
                      autodiff::Var x) {
  const auto w = param(t, arena, c.w);
  const auto b = c.b.valid() ? param(t, arena, c.b) : autodiff::Var{};
  return c.transposed ? autodiff::conv_transpose2d(t, x, w, b, c.shape)
                      : autodiff::conv2d(t, x, w, b, c.shape);
}

/// Scratch scalars the tape-free convolution needs for `batch` samples.
inline Index scratch_size(const Conv2d& c, Index batch) {
  return autodiff::conv_scratch_size(c.shape, c.transposed, batch);
}

/// The convolution without a tape. \param x [in_size() × batch] (contiguous)
/// \param y [out_size() × batch], written (contiguous) \param scratch `scratch_size` scalars
template <Scalar S>
void forward(const ParamArena<S>& arena, const Conv2d& c, const S* x, Index batch, S* y,
             S* scratch) {
  const S* b = c.b.valid() ? arena.value(c.b).data() : nullptr;
  if (c.transposed)
    autodiff::conv_transpose2d_forward<S>(c.shape, x, arena.value(c.w).data(), b, batch, y,
                                          scratch);
  else
    autodiff::conv2d_forward<S>(c.shape, x, arena.value(c.w).data(), b, batch, y, scratch);
}

struct ConvEncoderConfig {
  Index channels = 1;  ///< image channels
  Index height = 18;   ///< image rows (the cropped depth image: 18)
  Index width = 32;    ///< image columns (32)
  std::vector<Index> stage_channels{16, 32, 64};  ///< output channels per stage
  Index kernel = 4;    ///< square kernel of every stage
  Index stride = 2;
  Index padding = 1;
  Activation activation = Activation::silu;  ///< DreamerV3 / WMP: SiLU
  bool layer_norm = true;  ///< LayerNorm over each stage's C × H × W map before the activation
  double ln_eps = 1e-3;
};

/// Grid sizes (rows, cols) of the image and after each encoder stage: stages + 1 entries.
inline std::vector<std::pair<Index, Index>> encoder_grids(const ConvEncoderConfig& cfg) {
  WMLOCO_REQUIRE(!cfg.stage_channels.empty(), "ConvEncoderConfig.stage_channels is empty");
  std::vector<std::pair<Index, Index>> grids{{cfg.height, cfg.width}};
  for (std::size_t i = 0; i < cfg.stage_channels.size(); ++i) {
    const auto [h, w] = grids.back();
    const Index oh = (h + 2 * cfg.padding - cfg.kernel) / cfg.stride + 1;
    const Index ow = (w + 2 * cfg.padding - cfg.kernel) / cfg.stride + 1;
    WMLOCO_REQUIRE(h + 2 * cfg.padding >= cfg.kernel && w + 2 * cfg.padding >= cfg.kernel &&
                       oh > 0 && ow > 0,
                   "ConvEncoderConfig: stage ", i, " gets a ", h, "x", w,
                   " map, too small for kernel ", cfg.kernel);
    grids.emplace_back(oh, ow);
  }
  return grids;
}

/// Stages: "<name>.conv<i>", "<name>.ln<i>".
struct ConvEncoder {
  ConvEncoderConfig cfg;
  std::vector<Conv2d> convs;
  std::vector<LayerNorm> norms;
  Index embed_dim() const { return convs.back().out_size(); }
};

template <Scalar S>
ConvEncoder make_conv_encoder(ParamArena<S>& arena, const std::string& name,
                              const ConvEncoderConfig& cfg, core::Rng& rng) {
  const auto grids = encoder_grids(cfg);
  ConvEncoder e{cfg, {}, {}};
  Index cin = cfg.channels;
  for (std::size_t i = 0; i < cfg.stage_channels.size(); ++i) {
    const Conv2dShape s{.in_channels = cin, .height = grids[i].first, .width = grids[i].second,
                        .out_channels = cfg.stage_channels[i], .kernel_h = cfg.kernel,
                        .kernel_w = cfg.kernel, .stride_h = cfg.stride, .stride_w = cfg.stride,
                        .padding_h = cfg.padding, .padding_w = cfg.padding};
    e.convs.push_back(make_conv2d(arena, name + ".conv" + std::to_string(i), {.shape = s}, rng));
    if (cfg.layer_norm)
      e.norms.push_back(make_layer_norm(arena, name + ".ln" + std::to_string(i),
                                        {.features = e.convs.back().out_size(),
                                         .eps = cfg.ln_eps}));
    cin = cfg.stage_channels[i];
  }
  return e;
}

/// The encoder on the tape. \param x [C·H·W × batch] \return [embed_dim() × batch]
template <Scalar S>
autodiff::Var forward(autodiff::Tape<S>& t, ParamArena<S>& arena, const ConvEncoder& e,
                      autodiff::Var x) {
  for (std::size_t i = 0; i < e.convs.size(); ++i) {
    x = forward(t, arena, e.convs[i], x);
    if (e.cfg.layer_norm) x = forward(t, arena, e.norms[i], x);
    x = activate(t, e.cfg.activation, x);
  }
  return x;
}

struct ConvDecoderConfig {
  Index in = 1;  ///< input features (e.g. the RSSM feature [h, z])
  ConvEncoderConfig image{};  ///< the geometry it mirrors (image size, stages, kernel, act)
};

/// "<name>.fc" (Linear), "<name>.ln_fc", then "<name>.deconv<i>" / "<name>.ln<i>" from the
/// deepest stage (i = stages − 1) to the image (i = 0).
struct ConvDecoder {
  ConvDecoderConfig cfg;
  Linear fc;
  LayerNorm fc_norm;
  std::vector<Conv2d> deconvs;  ///< in application order (deepest first)
  std::vector<LayerNorm> norms;  ///< after every deconv but the last
  Index out_size() const { return deconvs.back().out_size(); }
};

template <Scalar S>
ConvDecoder make_conv_decoder(ParamArena<S>& arena, const std::string& name,
                              const ConvDecoderConfig& cfg, core::Rng& rng) {
  const auto& ic = cfg.image;
  const auto grids = encoder_grids(ic);
  const std::size_t n = ic.stage_channels.size();
  ConvDecoder d{cfg, {}, {}, {}, {}};
  const Index first = ic.stage_channels.back() * grids[n].first * grids[n].second;
  d.fc = make_linear(arena, name + ".fc", {.in = cfg.in, .out = first}, rng);
  if (ic.layer_norm)
    d.fc_norm = make_layer_norm(arena, name + ".ln_fc", {.features = first, .eps = ic.ln_eps});
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = n - 1 - k;  // maps grids[i + 1] → grids[i]
    const Index h = grids[i + 1].first, w = grids[i + 1].second;
    const Index base_h = (h - 1) * ic.stride - 2 * ic.padding + ic.kernel;
    const Index base_w = (w - 1) * ic.stride - 2 * ic.padding + ic.kernel;
    const Conv2dShape s{.in_channels = ic.stage_channels[i], .height = h, .width = w,
                        .out_channels = i == 0 ? ic.channels : ic.stage_channels[i - 1],
                        .kernel_h = ic.kernel, .kernel_w = ic.kernel, .stride_h = ic.stride,
                        .stride_w = ic.stride, .padding_h = ic.padding, .padding_w = ic.padding,
                        .output_padding_h = grids[i].first - base_h,
                        .output_padding_w = grids[i].second - base_w};
    d.deconvs.push_back(
        make_conv2d(arena, name + ".deconv" + std::to_string(i),
                    {.shape = s, .transposed = true}, rng));
    if (i > 0 && ic.layer_norm)
      d.norms.push_back(make_layer_norm(arena, name + ".ln" + std::to_string(i),
                                        {.features = d.deconvs.back().out_size(),
                                         .eps = ic.ln_eps}));
  }
  return d;
}

/// The decoder on the tape. \param x [in × batch] \return [C·H·W × batch], no output activation
template <Scalar S>
autodiff::Var forward(autodiff::Tape<S>& t, ParamArena<S>& arena, const ConvDecoder& d,
                      autodiff::Var x) {
  const auto& ic = d.cfg.image;
  x = forward(t, arena, d.fc, x);
  if (ic.layer_norm) x = forward(t, arena, d.fc_norm, x);
  x = activate(t, ic.activation, x);
  for (std::size_t k = 0; k < d.deconvs.size(); ++k) {
    x = forward(t, arena, d.deconvs[k], x);
    if (k + 1 == d.deconvs.size()) break;
    if (ic.layer_norm) x = forward(t, arena, d.norms[k], x);
    x = activate(t, ic.activation, x);
  }
  return x;
}

/// Scratch of the tape-free encoder / decoder, sized once for up to `capacity` samples.
template <Scalar S>
struct ConvNetWorkspace {
  std::vector<MatX<S>> stages;  ///< one output buffer per stage [size × capacity]
  VecX<S> scratch;              ///< the largest convolution scratch
  VecX<S> stats;                ///< [2 · capacity] LayerNorm statistics
  Index capacity = 0;
};

template <Scalar S>
ConvNetWorkspace<S> make_workspace(const ConvEncoder& e, Index capacity) {
  WMLOCO_REQUIRE(capacity > 0, "encoder workspace capacity must be > 0, got ", capacity);
  ConvNetWorkspace<S> ws;
  Index scratch = 0;
  for (const auto& c : e.convs) {
    ws.stages.emplace_back(c.out_size(), capacity);
    scratch = std::max(scratch, scratch_size(c, capacity));
  }
  ws.scratch.resize(scratch);
  ws.stats.resize(2 * capacity);
  ws.capacity = capacity;
  return ws;
}

template <Scalar S>
ConvNetWorkspace<S> make_workspace(const ConvDecoder& d, Index capacity) {
  WMLOCO_REQUIRE(capacity > 0, "decoder workspace capacity must be > 0, got ", capacity);
  ConvNetWorkspace<S> ws;
  ws.stages.emplace_back(d.fc.cfg.out, capacity);
  Index scratch = 0;
  for (const auto& c : d.deconvs) {
    ws.stages.emplace_back(c.out_size(), capacity);
    scratch = std::max(scratch, scratch_size(c, capacity));
  }
  ws.scratch.resize(scratch);
  ws.stats.resize(2 * capacity);
  ws.capacity = capacity;
  return ws;
}

/// The encoder without a tape. \param x [C·H·W × batch] (contiguous columns)
/// \return a view of the embedding [embed_dim() × batch] inside the workspace
template <Scalar S, class X>
auto forward(const ParamArena<S>& arena, const ConvEncoder& e, const X& x,
             ConvNetWorkspace<S>& ws) {
  const Index batch = x.cols();
  WMLOCO_CHECK(batch <= ws.capacity, "encoder: batch ", batch, " > capacity ", ws.capacity);
  WMLOCO_CHECK_SIZE(x.rows(), e.convs.front().in_size(), "encoder: x rows");
  WMLOCO_CHECK(x.outerStride() == x.rows(), "encoder: x columns must be contiguous");
  const S* in = x.data();
  for (std::size_t i = 0; i < e.convs.size(); ++i) {
    auto y = ws.stages[i].leftCols(batch);
    forward(arena, e.convs[i], in, batch, y.data(), ws.scratch.data());
    if (e.cfg.layer_norm) forward(arena, e.norms[i], y, y, ws.stats.data());
    activate_inplace(e.cfg.activation, y);
    in = y.data();
  }
  return ws.stages.back().leftCols(batch);
}

/// The decoder without a tape. \param x [in × batch]
/// \return a view of the image [C·H·W × batch] inside the workspace
template <Scalar S, class X>
auto forward(const ParamArena<S>& arena, const ConvDecoder& d, const X& x,
             ConvNetWorkspace<S>& ws) {
  const Index batch = x.cols();
  WMLOCO_CHECK(batch <= ws.capacity, "decoder: batch ", batch, " > capacity ", ws.capacity);
  const auto& ic = d.cfg.image;
  auto y0 = ws.stages[0].leftCols(batch);
  forward(arena, d.fc, x, y0);
  if (ic.layer_norm) forward(arena, d.fc_norm, y0, y0, ws.stats.data());
  activate_inplace(ic.activation, y0);
  for (std::size_t k = 0; k < d.deconvs.size(); ++k) {
    auto y = ws.stages[k + 1].leftCols(batch);
    forward(arena, d.deconvs[k], ws.stages[k].data(), batch, y.data(), ws.scratch.data());
    if (k + 1 == d.deconvs.size()) break;
    if (ic.layer_norm) forward(arena, d.norms[k], y, y, ws.stats.data());
    activate_inplace(ic.activation, y);
  }
  return ws.stages.back().leftCols(batch);
}

}  // namespace wmloco::nn
