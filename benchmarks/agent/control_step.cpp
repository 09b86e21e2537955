// anchors: torch
// One WM-LOCO control step at batch 1 on 1 thread (issue #3's inference bar, goal ratio ≥ 4):
// agent::policy_step as deployment runs it (train::AgentPolicy: normalise the proprio history,
// proprio MLP + depth conv encoder, one RSSM posterior step taking the posterior mean,
// f = g(h), MoE actor; no critic), against the same network in libtorch 1.13 (torch::nn modules,
// our weights copied in) under InferenceMode and under NoGradGuard, in the same run.
// At batch 1 every weight is read once per step, so the floor is streaming those bytes: the
// step's achieved GB/s is set against a plain sum over the same weights. Each figure is the best
// of three alternating medians (bench::seconds_per_call) per side.
#include <algorithm>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <wmloco/agent/agent.hpp>

#include "agent/common.hpp"
#include "support/bench.hpp"

using namespace wmloco;

namespace {

/// The arena ranges policy_step reads without a critic: not the prior, the decoders, h₀, the
/// critic or log σ.
std::vector<nn::Param> inference_tensors(const agent::Model<float>& m) {
  const std::vector<std::string> used{"proprio_encoder.", "depth_encoder.", "wm.input.",
                                      "wm.input_norm.",   "wm.gru.",        "wm.posterior.",
                                      "wm.feature_head.", "actor."};
  std::vector<nn::Param> out;
  const auto& entries = m.arena.entries();
  for (std::size_t i = 0; i < entries.size(); ++i)
    for (const auto& prefix : used)
      if (entries[i].name.rfind(prefix, 0) == 0) out.push_back(m.arena.param(Index(i)));
  return out;
}

}  // namespace

int main() {
  const int blas_threads = bench::set_threads(1);
  const auto model = agent::make_model<float>(bench::g1_agent_config());
  const auto& in = model.cfg.inputs;
  core::Rng rng(7);
  MatX<float> proprio(in.proprio, 1), depth(in.depth.height * in.depth.width, 1),
      command(in.command, 1), privileged(in.privileged, 1);
  rng.fill_normal(proprio);
  rng.fill_uniform(depth, 0.0f, 1.0f);
  rng.fill_normal(command);
  rng.fill_normal(privileged);
  const auto view = [](const MatX<float>& x) {
    return ConstMatMap<float>(x.data(), x.rows(), x.cols());
  };
  const agent::ObservationView<float> obs{view(proprio), view(depth), view(command),
                                          view(privileged)};
  auto state = agent::make_actor_state(model, 1);
  auto ws = agent::make_act_workspace(model, 1);
  MatX<float> mean(in.action, 1), noise, value;  // deterministic, no critic: both unused
  const auto ours_step = [&] {
    agent::policy_step(model, state, obs, noise, true, mean, value, ws);
    state.prev_action = mean;
  };

  const auto tensors = inference_tensors(model);
  Index scalars = 0;
  for (const auto& p : tensors) scalars += p.size();
  const double bytes = double(scalars) * sizeof(float);
  std::printf(
      "agent.control_step: %lld parameters in the model, %lld read per step (%.2f MB "
      "float32); OpenBLAS threads %d\n",
      static_cast<long long>(model.arena.size()), static_cast<long long>(scalars), bytes / 1e6,
      blas_threads);

#ifdef WMLOCO_HAVE_TORCH
  bench::TorchAgent anchor(model);
  struct TorchState {
    torch::Tensor deter, stoch, prev_action;
  };
  const auto fresh = [&] {
    torch::NoGradGuard guard;
    return TorchState{torch::tanh(anchor.initial).unsqueeze(0),
                      torch::zeros({1, model.cfg.world_model.stoch_size()}),
                      torch::zeros({1, in.action})};
  };
  const auto tp = bench::batch_view(proprio), td = bench::batch_view(depth),
             tc = bench::batch_view(command);
  const Index stoch = model.cfg.world_model.stoch;
  const float norm_eps = model.proprio_normalizer.eps;
  const auto torch_step = [&](TorchState& s) {
    const auto p = (tp - anchor.proprio_mean) / (anchor.proprio_var.sqrt() + norm_eps);
    const auto e_p = anchor.proprio_encoder->forward(p);
    const auto e_d = anchor.depth_encoder->forward(td);
    s.deter = anchor.transition(s.deter, s.stoch, s.prev_action);
    s.stoch = anchor.posterior->forward(torch::cat({s.deter, e_p, e_d}, 1)).narrow(1, 0, stoch);
    s.prev_action = anchor.actor->forward(anchor.policy_input(e_p, tc, e_d, s.deter));
  };

  // the same network: the first steps from a fresh state give the same actions
  {
    c10::InferenceMode guard;
    auto s = fresh();
    float worst = 0;
    for (int k = 0; k < 5; ++k) {
      ours_step();
      torch_step(s);
      const auto diff = (bench::batch_view(mean) - s.prev_action).abs().max().item<float>();
      worst = std::max(worst, diff);
    }
    std::printf(
        "agent.control_step: 5 steps from a fresh state, max |mean action ours - "
        "libtorch| = %.3g (|mean action| max %.3g)\n",
        worst, mean.cwiseAbs().maxCoeff());
  }
#endif

  // three alternating rounds, the best median of each side: the machine's load drifts
  state = agent::make_actor_state(model, 1);
  const double load_before = bench::load_average();
  constexpr double inf = std::numeric_limits<double>::infinity();
  double t_ours = inf, t_stream = inf;
#ifdef WMLOCO_HAVE_TORCH
  double t_inference = inf, t_no_grad = inf;
  auto s_inference = [&] {
    c10::InferenceMode guard;
    return fresh();
  }();
  auto s_no_grad = fresh();
#endif
  const auto stream = [&] {
    float sum = 0;
    for (const auto& p : tensors) sum += model.arena.value(p).sum();
    bench::keep(sum);
  };
  for (int round = 0; round < 3; ++round) {
    t_ours = std::min(t_ours, bench::seconds_per_call(ours_step));
    t_stream = std::min(t_stream, bench::seconds_per_call(stream));
#ifdef WMLOCO_HAVE_TORCH
    {
      c10::InferenceMode guard;
      t_inference =
          std::min(t_inference, bench::seconds_per_call([&] { torch_step(s_inference); }));
    }
    {
      torch::NoGradGuard guard;
      t_no_grad = std::min(t_no_grad, bench::seconds_per_call([&] { torch_step(s_no_grad); }));
    }
#endif
  }
  std::printf("agent.control_step: load average %.2f -> %.2f\n", load_before,
              bench::load_average());
  const std::string name = "policy_step_b1_t1";
#ifdef WMLOCO_HAVE_TORCH
  bench::report("agent.control_step", name, t_ours, t_inference, "libtorch_inference", "s");
  bench::report("agent.control_step", name + "_vs_no_grad", t_ours, t_no_grad, "libtorch_no_grad",
                "s");
#else
  std::printf("%s: ours %.4g s (libtorch not found: anchor skipped)\n", name.c_str(), t_ours);
#endif
  bench::report("agent.control_step", "weights_GBps_b1_t1", bytes / t_ours / 1e9,
                bytes / t_stream / 1e9, "weights_stream", "GB/s");
  return 0;
}
