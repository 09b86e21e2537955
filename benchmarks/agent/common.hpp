#pragma once
// What the agent benchmarks share: the default agent for the G1 env's observations, the thread
// setting of both sides, and the anchor — the same WM-LOCO network built from torch::nn modules
// (Linear, LayerNorm, Conv2d, ConvTranspose2d; the LN-GRU cell and the MoE from torch ops) with
// our initial weights copied in, so both sides compute the same numbers from the same inputs.
#include <dlfcn.h>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <wmloco/agent/agent.hpp>
#include <wmloco/env/config.hpp>

#ifdef WMLOCO_HAVE_TORCH
#include <torch/torch.h>
#endif

namespace wmloco::bench {

/// agent::Config defaults (what examples/common/setup.hpp default_config uses) with the inputs
/// train::agent_inputs takes from the G1 12-DoF task's ObservationSpec under env::Config
/// defaults (env/observation.hpp `observation_spec`: frame 3·joints + 6, privileged
/// 3 + nx·ny + 2).
inline agent::Config g1_agent_config() {
  constexpr Index joints = 12;
  const env::Config e{};
  agent::Config c;
  c.inputs.proprio_frame = 3 * joints + 6;
  c.inputs.proprio = c.inputs.proprio_frame * e.obs.history;
  c.inputs.command = 3;
  c.inputs.privileged = e.obs.privileged ? 3 + Index(e.obs.height_nx) * e.obs.height_ny + 2 : 0;
  c.inputs.action = joints;
  c.inputs.amp_state = 2 * joints + 6;
  c.inputs.depth.height = e.camera.crop_height;
  c.inputs.depth.width = e.camera.crop_width;
  return c;
}

/// Threads of both sides: Eigen's GEMMs (OpenMP), and libtorch's intra-op pool plus OpenBLAS's
/// own pthread pool, which at::set_num_threads does not reach (it stays at the core count, so a
/// "1-thread" libtorch GEMM would otherwise run on 2 threads). Returns OpenBLAS's setting after.
inline int set_threads(int threads) {
  Eigen::setNbThreads(threads);
#ifdef WMLOCO_HAVE_TORCH
  at::set_num_threads(threads);
#endif
  using SetFn = void (*)(int);
  using GetFn = int (*)();
  const auto set = reinterpret_cast<SetFn>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  const auto get = reinterpret_cast<GetFn>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  if (set) set(threads);
  return get ? get() : -1;
}

/// The 1-minute load average (/proc/loadavg), printed beside each figure: these benchmarks run
/// on a shared 2-core machine.
inline double load_average() {
  std::ifstream f("/proc/loadavg");
  double load = -1;
  f >> load;
  return load;
}

#ifdef WMLOCO_HAVE_TORCH

/// A [rows, cols] row-major copy of a column-major matrix (a weight [out × in] → PyTorch's).
inline torch::Tensor tensor_of(ConstMatRef<float> m) {
  return torch::from_blob(const_cast<float*>(m.data()), {m.cols(), m.rows()}, {m.outerStride(), 1})
      .t()
      .clone(at::MemoryFormat::Contiguous);
}

/// A view of batched data [features × batch] as PyTorch's [batch, features] (no copy).
inline torch::Tensor batch_view(const MatX<float>& x) {
  return torch::from_blob(const_cast<float*>(x.data()), {x.cols(), x.rows()});
}

/// A copy of an arena tensor taken as PyTorch's contiguous memory of shape `sizes` (the conv
/// weights: autodiff/conv.hpp stores them in PyTorch's layout).
inline torch::Tensor raw_of(const nn::ParamArena<float>& arena, nn::Param p,
                            std::vector<int64_t> sizes) {
  return torch::from_blob(const_cast<float*>(arena.value(p).data()), sizes).clone();
}

inline void assign(torch::Tensor& to, const torch::Tensor& from) {
  WMLOCO_REQUIRE(to.sizes() == from.sizes(), "torch anchor: tensor shape mismatch");
  torch::NoGradGuard guard;
  to.copy_(from);
}

inline torch::Tensor activate(nn::Activation a, const torch::Tensor& x) {
  switch (a) {
    case nn::Activation::none:
      return x;
    case nn::Activation::elu:
      return torch::elu(x);
    case nn::Activation::relu:
      return torch::relu(x);
    case nn::Activation::silu:
      return torch::silu(x);
    case nn::Activation::tanh:
      return torch::tanh(x);
  }
  return x;
}

inline torch::nn::Linear make_linear(const nn::ParamArena<float>& arena, const nn::Linear& l) {
  torch::nn::Linear t(torch::nn::LinearOptions(l.cfg.in, l.cfg.out).bias(l.cfg.bias));
  assign(t->weight, tensor_of(arena.value(l.w)));
  if (l.cfg.bias) assign(t->bias, tensor_of(arena.value(l.b)).view({-1}));
  return t;
}

inline torch::nn::LayerNorm make_layer_norm(const nn::ParamArena<float>& arena,
                                            const nn::LayerNorm& l) {
  torch::nn::LayerNorm t(torch::nn::LayerNormOptions({l.cfg.features})
                             .eps(l.cfg.eps)
                             .elementwise_affine(l.cfg.affine));
  if (l.cfg.affine) {
    assign(t->weight, tensor_of(arena.value(l.gamma)).view({-1}));
    assign(t->bias, tensor_of(arena.value(l.beta)).view({-1}));
  }
  return t;
}

struct TorchMlp : torch::nn::Module {
  nn::MlpConfig cfg;
  std::vector<torch::nn::Linear> linears;
  std::vector<torch::nn::LayerNorm> norms;
  TorchMlp(const nn::ParamArena<float>& arena, const nn::Mlp& m) : cfg(m.cfg) {
    for (std::size_t i = 0; i < m.linears.size(); ++i)
      linears.push_back(register_module("l" + std::to_string(i), make_linear(arena, m.linears[i])));
    for (std::size_t i = 0; i < m.norms.size(); ++i)
      norms.push_back(
          register_module("ln" + std::to_string(i), make_layer_norm(arena, m.norms[i])));
  }
  torch::Tensor forward(torch::Tensor x) {
    for (std::size_t i = 0; i + 1 < linears.size(); ++i) {
      x = linears[i](x);
      if (cfg.layer_norm) x = norms[i](x);
      x = activate(cfg.activation, x);
    }
    return activate(cfg.output_activation, linears.back()(x));
  }
};

/// Flattened [batch, C·H·W] in and out, as our columns; each conv sees the NCHW view.
struct TorchConvEncoder : torch::nn::Module {
  nn::ConvEncoderConfig cfg;
  std::vector<nn::Conv2dShape> shapes;
  std::vector<torch::nn::Conv2d> convs;
  std::vector<torch::nn::LayerNorm> norms;
  TorchConvEncoder(const nn::ParamArena<float>& arena, const nn::ConvEncoder& e) : cfg(e.cfg) {
    for (std::size_t i = 0; i < e.convs.size(); ++i) {
      const auto& c = e.convs[i];
      const auto& s = c.shape;
      torch::nn::Conv2d t(
          torch::nn::Conv2dOptions(s.in_channels, s.out_channels, {s.kernel_h, s.kernel_w})
              .stride({s.stride_h, s.stride_w})
              .padding({s.padding_h, s.padding_w})
              .bias(c.b.valid()));
      assign(t->weight,
             raw_of(arena, c.w, {s.out_channels, s.in_channels, s.kernel_h, s.kernel_w}));
      if (c.b.valid()) assign(t->bias, raw_of(arena, c.b, {s.out_channels}));
      shapes.push_back(s);
      convs.push_back(register_module("conv" + std::to_string(i), t));
    }
    for (std::size_t i = 0; i < e.norms.size(); ++i)
      norms.push_back(
          register_module("ln" + std::to_string(i), make_layer_norm(arena, e.norms[i])));
  }
  torch::Tensor forward(torch::Tensor x) {
    const int64_t batch = x.size(0);
    for (std::size_t i = 0; i < convs.size(); ++i) {
      const auto& s = shapes[i];
      x = convs[i](x.view({batch, s.in_channels, s.height, s.width})).flatten(1);
      if (cfg.layer_norm) x = norms[i](x);
      x = activate(cfg.activation, x);
    }
    return x;
  }
};

struct TorchConvDecoder : torch::nn::Module {
  nn::ConvEncoderConfig image;
  torch::nn::Linear fc{nullptr};
  torch::nn::LayerNorm fc_norm{nullptr};
  std::vector<nn::Conv2dShape> shapes;
  std::vector<torch::nn::ConvTranspose2d> deconvs;
  std::vector<torch::nn::LayerNorm> norms;
  TorchConvDecoder(const nn::ParamArena<float>& arena, const nn::ConvDecoder& d)
      : image(d.cfg.image) {
    fc = register_module("fc", make_linear(arena, d.fc));
    if (image.layer_norm) fc_norm = register_module("ln_fc", make_layer_norm(arena, d.fc_norm));
    for (std::size_t k = 0; k < d.deconvs.size(); ++k) {
      const auto& c = d.deconvs[k];
      const auto& s = c.shape;
      torch::nn::ConvTranspose2d t(
          torch::nn::ConvTranspose2dOptions(s.in_channels, s.out_channels, {s.kernel_h, s.kernel_w})
              .stride({s.stride_h, s.stride_w})
              .padding({s.padding_h, s.padding_w})
              .output_padding({s.output_padding_h, s.output_padding_w})
              .bias(c.b.valid()));
      assign(t->weight,
             raw_of(arena, c.w, {s.in_channels, s.out_channels, s.kernel_h, s.kernel_w}));
      if (c.b.valid()) assign(t->bias, raw_of(arena, c.b, {s.out_channels}));
      shapes.push_back(s);
      deconvs.push_back(register_module("deconv" + std::to_string(k), t));
    }
    for (std::size_t k = 0; k < d.norms.size(); ++k)
      norms.push_back(
          register_module("ln" + std::to_string(k), make_layer_norm(arena, d.norms[k])));
  }
  torch::Tensor forward(torch::Tensor x) {
    const int64_t batch = x.size(0);
    x = fc(x);
    if (image.layer_norm) x = fc_norm(x);
    x = activate(image.activation, x);
    for (std::size_t k = 0; k < deconvs.size(); ++k) {
      const auto& s = shapes[k];
      x = deconvs[k](x.view({batch, s.in_channels, s.height, s.width})).flatten(1);
      if (k + 1 == deconvs.size()) break;
      if (image.layer_norm) x = norms[k](x);
      x = activate(image.activation, x);
    }
    return x;
  }
};

/// The LN-GRU of nn/gru.hpp: one bias-free Linear on [x, h], LayerNorm, the gates.
struct TorchGru : torch::nn::Module {
  torch::nn::Linear linear{nullptr};
  torch::nn::LayerNorm norm{nullptr};
  TorchGru(const nn::ParamArena<float>& arena, const nn::Gru& g) {
    const Index in = g.cfg.input + g.cfg.deter, out = 3 * g.cfg.deter;
    linear = register_module("w", torch::nn::Linear(torch::nn::LinearOptions(in, out).bias(false)));
    assign(linear->weight, tensor_of(arena.value(g.w)));
    norm = register_module("ln", make_layer_norm(arena, g.norm));
  }
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& h) {
    const auto parts = norm(linear(torch::cat({x, h}, 1))).chunk(3, 1);
    const auto reset = torch::sigmoid(parts[0]);
    const auto cand = torch::tanh(reset * parts[1]);
    const auto update = torch::sigmoid(parts[2] - 1);
    return update * cand + (1 - update) * h;
  }
};

struct TorchMoe : torch::nn::Module {
  torch::nn::Linear gate{nullptr};
  std::vector<std::shared_ptr<TorchMlp>> experts;
  TorchMoe(const nn::ParamArena<float>& arena, const nn::Moe& m) {
    gate = register_module("gate", make_linear(arena, m.gate));
    for (std::size_t k = 0; k < m.experts.size(); ++k)
      experts.push_back(register_module("expert" + std::to_string(k),
                                        std::make_shared<TorchMlp>(arena, m.experts[k])));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    const auto g = torch::softmax(gate(x), 1);
    torch::Tensor y;
    for (std::size_t k = 0; k < experts.size(); ++k) {
      const auto e = experts[k]->forward(x) * g.narrow(1, int64_t(k), 1);
      y = k == 0 ? e : y + e;
    }
    return y;
  }
};

/// The whole agent (WM-LOCO, Gaussian latent): every tensor of our arena, in torch modules.
struct TorchAgent : torch::nn::Module {
  agent::Config cfg;
  std::shared_ptr<TorchMlp> proprio_encoder;
  std::shared_ptr<TorchConvEncoder> depth_encoder;
  torch::nn::Linear wm_input{nullptr};
  torch::nn::LayerNorm wm_input_norm{nullptr};
  std::shared_ptr<TorchGru> gru;
  std::shared_ptr<TorchMlp> prior, posterior, proprio_decoder, reward_decoder, feature_head;
  std::shared_ptr<TorchConvDecoder> depth_decoder;
  torch::Tensor initial;  ///< [deter], h₀ = tanh(initial)
  std::shared_ptr<TorchMoe> actor, critic;
  torch::Tensor log_std;                    ///< [action]
  torch::Tensor proprio_mean, proprio_var;  ///< the running normaliser (constants)

  explicit TorchAgent(const agent::Model<float>& m) : cfg(m.cfg) {
    WMLOCO_REQUIRE(cfg.has_world_model() && cfg.world_model.latent == rssm::Latent::gaussian,
                   "torch anchor: WM-LOCO with the Gaussian latent only");
    const auto& a = m.arena;
    const auto& w = m.world_model;
    const auto mlp = [&](const std::string& name, const nn::Mlp& n) {
      return register_module(name, std::make_shared<TorchMlp>(a, n));
    };
    proprio_encoder = mlp("proprio_encoder", m.proprio_encoder);
    depth_encoder =
        register_module("depth_encoder", std::make_shared<TorchConvEncoder>(a, m.depth_encoder));
    wm_input = register_module("wm_input", make_linear(a, w.input));
    wm_input_norm = register_module("wm_input_norm", make_layer_norm(a, w.input_norm));
    gru = register_module("wm_gru", std::make_shared<TorchGru>(a, w.gru));
    prior = mlp("wm_prior", w.prior);
    posterior = mlp("wm_posterior", w.posterior);
    initial = register_parameter("wm_initial", tensor_of(a.value(w.initial)).view({-1}));
    proprio_decoder = mlp("wm_proprio_decoder", w.proprio_decoder);
    depth_decoder =
        register_module("wm_depth_decoder", std::make_shared<TorchConvDecoder>(a, w.depth_decoder));
    reward_decoder = mlp("wm_reward_decoder", w.reward_decoder);
    feature_head = mlp("wm_feature_head", w.feature_head);
    actor = register_module("actor", std::make_shared<TorchMoe>(a, m.actor));
    critic = register_module("critic", std::make_shared<TorchMoe>(a, m.critic));
    log_std = register_parameter("log_std", tensor_of(a.value(m.action_dist.log_std)).view({-1}));
    const auto& norm = m.proprio_normalizer;
    proprio_mean = tensor_of(norm.mean).view({-1});
    proprio_var = tensor_of(norm.var).view({-1});
    Index count = 0;
    for (const auto& p : parameters()) count += p.numel();
    WMLOCO_REQUIRE(count == a.size(), "torch anchor: ", count, " parameters, our arena has ",
                   a.size());
  }

  /// h_t = LN-GRU(SiLU(LN(W_in·[z_{t−1}; a_{t−1}])), h_{t−1}).
  torch::Tensor transition(const torch::Tensor& h, const torch::Tensor& z, const torch::Tensor& a) {
    return gru->forward(torch::silu(wm_input_norm(wm_input(torch::cat({z, a}, 1)))), h);
  }
  /// σ = 2·sigmoid(s/2) + min_std.
  torch::Tensor gaussian_std(const torch::Tensor& raw) const {
    return 2 * torch::sigmoid(raw * 0.5) + cfg.world_model.min_std;
  }
  /// x_t = [e_p; c_t; e_d; g(h_t)], the actor's input.
  torch::Tensor policy_input(const torch::Tensor& e_p, const torch::Tensor& command,
                             const torch::Tensor& e_d, const torch::Tensor& deter) {
    return torch::cat({e_p, command, e_d, feature_head->forward(deter)}, 1);
  }
};

#endif  // WMLOCO_HAVE_TORCH

}  // namespace wmloco::bench
