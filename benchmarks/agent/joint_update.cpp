// anchors: torch
// One joint update step of WM-LOCO (issue #3's training bar, goal ratio ≥ 1.2) on 1 and 2
// threads: agent::update over a rollout of T = 24 steps × N = 171 envs with one epoch of one
// minibatch, i.e. exactly one minibatch step of 4104 samples — gather, the tape forward
// (encoders, the RSSM unrolled over 24 steps at batch 171, decoders, L_WM, MoE actor and critic,
// L_PPO), backward, the global-norm clip, the KL-adaptive learning rate and Adam over every
// weight. The anchor does the same in libtorch 1.13 (torch::nn modules with our weights, the
// same losses, torch::optim::Adam). Not in either: the AMP discriminator (its own optimiser and
// arena; use_amp is off). GFLOP/s count the GEMM flops of the forward (2·m·n·k per matmul, the
// convolutions as their im2col GEMMs) times 3 for forward + backward, against a plain Eigen
// sgemm of a layer-sized shape on as many threads. Times are medians of 3 calls, ours and the
// anchor alternating, after one untimed call each. Arguments: the thread counts (default 1 2).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <wmloco/agent/update.hpp>
#include <wmloco/core/products.hpp>

#include "agent/common.hpp"
#include "support/bench.hpp"

using namespace wmloco;

namespace {

constexpr Index steps = 24, envs = 171;
constexpr int samples = 3;  // timed calls per figure: each takes seconds

/// One epoch of one minibatch over the whole rollout: one call of update is one joint step.
agent::Config update_config() {
  auto c = bench::g1_agent_config();
  c.use_amp = false;  // the discriminator has its own arena and Adam: not part of the joint step
  c.ppo.steps_per_env = steps;
  c.ppo.learning_epochs = 1;
  c.ppo.mini_batches = 1;
  return c;
}

/// A rollout of random observations through the real act / record / compute_returns, with
/// episode ends at a rate of 1 in 24 steps so the unroll's resets are exercised.
void collect(agent::Model<float>& m, agent::Trainer<float>& tr, agent::Rollout<float>& r) {
  const auto& in = m.cfg.inputs;
  core::Rng rng(11);
  MatX<float> proprio(in.proprio, envs), depth(in.depth.height * in.depth.width, envs),
      command(in.command, envs), privileged(in.privileged, envs), frame(in.proprio_frame, envs),
      reward(1, envs), actions(in.action, envs), amp;
  std::vector<std::uint8_t> terminated(envs), truncated(envs, 0);
  const auto view = [](const MatX<float>& x) {
    return ConstMatMap<float>(x.data(), x.rows(), x.cols());
  };
  const agent::ObservationView<float> obs{view(proprio), view(depth), view(command),
                                          view(privileged)};
  for (Index t = 0; t <= steps; ++t) {
    rng.fill_normal(proprio);
    rng.fill_uniform(depth, 0.0f, 1.0f);
    rng.fill_normal(command);
    rng.fill_normal(privileged);
    if (t == steps) break;
    agent::act(m, tr, r, t, obs, actions);
    rng.fill_normal(frame);
    rng.fill_normal(reward);
    for (auto& e : terminated) e = rng.uniform() < 1.0 / 24;
    agent::record(m, tr, r, t, frame, amp, reward, terminated, truncated);
  }
  agent::compute_returns(m, tr, r, obs);
}

// ---- GEMM flops of one forward, per sample ---------------------------------------------------

double flops(const nn::Linear& l) { return 2.0 * double(l.cfg.in * l.cfg.out); }

double flops(const nn::Mlp& m) {
  double f = 0;
  for (const auto& l : m.linears) f += flops(l);
  return f;
}

double flops(const nn::Conv2d& c) {
  const auto& s = c.shape;
  const double taps = double(s.kernel_h * s.kernel_w);
  return c.transposed
             ? 2.0 * double(s.height * s.width * s.in_channels * s.out_channels) * taps
             : 2.0 * double(s.conv_out_h() * s.conv_out_w() * s.in_channels * s.out_channels) *
                   taps;
}

double flops(const nn::Moe& m) {
  double f = flops(m.gate);
  for (const auto& e : m.experts) f += flops(e);
  return f;
}

double forward_flops(const agent::Model<float>& m) {
  const auto& w = m.world_model;
  const auto& g = w.gru.cfg;
  double f = flops(m.proprio_encoder) + flops(w.input) + flops(w.prior) + flops(w.posterior) +
             flops(w.feature_head) + flops(w.proprio_decoder) + flops(w.reward_decoder) +
             flops(w.depth_decoder.fc) + flops(m.actor) + flops(m.critic);
  for (const auto& c : m.depth_encoder.convs) f += flops(c);
  for (const auto& c : w.depth_decoder.deconvs) f += flops(c);
  f += 2.0 * double(3 * g.deter * (g.input + g.deter));  // the GRU's one Linear
  f += 2.0 * double(g.deter);                            // h₀ · start, the reset's outer product
  return f;
}

/// Median seconds of `samples` calls of a and of b, alternating (a, b, a, b, …) after one
/// untimed call of each, so both sides see the same drift of the machine's load.
template <class A, class B>
std::pair<double, double> interleaved_seconds(A&& a, B&& b) {
  using clock = std::chrono::steady_clock;
  const auto seconds = [](auto&& fn) {
    const auto t0 = clock::now();
    fn();
    return std::chrono::duration<double>(clock::now() - t0).count();
  };
  a();
  b();
  std::vector<double> ta, tb;
  for (int i = 0; i < samples; ++i) {
    ta.push_back(seconds(a));
    tb.push_back(seconds(b));
  }
  const auto median = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  return {median(ta), median(tb)};
}

/// GFLOP/s of a plain Eigen C = A·B, A [m × k], B [k × n].
double sgemm_gflops(Index m, Index k, Index n) {
  const MatX<float> a = MatX<float>::Random(m, k), b = MatX<float>::Random(k, n);
  MatX<float> c(m, n);
  const double t = bench::seconds_per_call([&] {
    c.noalias() = a * b;
    bench::keep(c(0, 0));
  });
  return 2.0 * double(m * n * k) / t / 1e9;
}

#ifdef WMLOCO_HAVE_TORCH

/// The terms of one step, to check both sides compute the same objective.
struct Terms {
  double surrogate, value, entropy, wm_proprio, wm_depth, wm_reward, wm_kl, kl, grad_norm;
};

/// What agent::update does for one minibatch, in libtorch: gather the chosen envs' sequences,
/// forward, the same losses, KL-adaptive learning rate, backward, clip, Adam.
class TorchUpdate {
 public:
  TorchUpdate(bench::TorchAgent& a, const agent::Rollout<float>& r, double lr)
      : a_(a),
        c_(a.cfg),
        params_(a.parameters()),
        opt_(params_, torch::optim::AdamOptions(lr).eps(a.cfg.adam_eps)),
        lr_(lr) {
    const auto& st = r.storage;
    using agent::Group;
    const auto obs = [&](Group g) { return sequences(st.observations[g]); };
    proprio_ = obs(agent::g_proprio);
    frame_ = obs(agent::g_proprio_frame);
    depth_ = obs(agent::g_depth);
    command_ = obs(agent::g_command);
    privileged_ = obs(agent::g_privileged);
    prev_action_ = obs(agent::g_prev_action);
    noise_ = obs(agent::g_wm_noise);
    wm_reward_ = obs(agent::g_wm_reward);
    actions_ = sequences(st.actions);
    old_mean_ = sequences(st.action_mean);
    old_std_ = sequences(st.action_std);
    starts_ = scalars(st.episode_starts);
    old_log_prob_ = scalars(st.log_probs);
    advantages_ = scalars(st.advantages);
    returns_ = scalars(st.returns);
    old_values_ = scalars(st.values);
    initial_deter_ = bench::batch_view(r.initial_deter);
    initial_stoch_ = bench::batch_view(r.initial_stoch);
  }

  /// One minibatch step over the envs `pick` (int64 [B]).
  Terms step(const torch::Tensor& pick) {
    const auto& wc = c_.world_model;
    const int64_t b = pick.size(0), cols = steps * b, z_dims = wc.stoch;
    const auto g = [&](const torch::Tensor& x) {
      return x.index_select(1, pick).reshape({cols, x.size(2)});
    };
    const auto proprio = g(proprio_), depth = g(depth_), command = g(command_),
               prev_action = g(prev_action_), noise = g(noise_), starts = g(starts_);
    const auto e_p = a_.proprio_encoder->forward(proprio);
    const auto e_d = a_.depth_encoder->forward(depth);
    const auto embed = torch::cat({e_p, e_d}, 1);
    const auto h0 = torch::tanh(a_.initial);
    auto h = initial_deter_.index_select(0, pick), z = initial_stoch_.index_select(0, pick);
    std::vector<torch::Tensor> hs, zs, priors, posts;
    for (int64_t k = 0; k < steps; ++k) {
      const auto at = [&](const torch::Tensor& x) { return x.narrow(0, k * b, b); };
      const auto start = at(starts), keep = 1 - start;
      h = a_.transition(h * keep + start * h0, z * keep, at(prev_action) * keep);
      const auto post = a_.posterior->forward(torch::cat({h, at(embed)}, 1));
      z = post.narrow(1, 0, z_dims) + a_.gaussian_std(post.narrow(1, z_dims, z_dims)) * at(noise);
      hs.push_back(h);
      zs.push_back(z);
      priors.push_back(a_.prior->forward(h));
      posts.push_back(post);
    }
    const auto deter = torch::cat(hs), feat = torch::cat({deter, torch::cat(zs)}, 1);
    const auto prior = torch::cat(priors), post = torch::cat(posts);
    const auto wm_proprio = torch::mse_loss(a_.proprio_decoder->forward(feat), g(frame_));
    const auto wm_depth = torch::mse_loss(a_.depth_decoder->forward(feat), depth);
    const auto wm_reward = torch::mse_loss(a_.reward_decoder->forward(feat), g(wm_reward_));
    const auto mq = post.narrow(1, 0, z_dims), sq = a_.gaussian_std(post.narrow(1, z_dims, z_dims));
    const auto mp = prior.narrow(1, 0, z_dims),
               sp = a_.gaussian_std(prior.narrow(1, z_dims, z_dims));
    const auto wm_kl =
        (torch::log(sp / sq) + (sq.square() + (mq - mp).square()) / (2 * sp.square()) - 0.5)
            .sum(1)
            .mean();
    const auto wm = wm_proprio * wc.proprio_scale + wm_depth * wc.depth_scale +
                    wm_reward * wc.reward_scale + wm_kl * wc.beta;

    const auto x = a_.policy_input(e_p, command, e_d, deter);
    const auto mean = a_.actor->forward(x);
    const auto value =
        a_.critic->forward(c_.inputs.privileged > 0 ? torch::cat({x, g(privileged_)}, 1) : x);
    const double dims = double(c_.inputs.action), log_2pi = std::log(2 * std::numbers::pi);
    const auto std_dev = torch::exp(a_.log_std);
    const auto log_prob = -0.5 * ((g(actions_) - mean) / std_dev).square().sum(1, true) -
                          a_.log_std.sum() - 0.5 * dims * log_2pi;
    const auto entropy = a_.log_std.sum() + 0.5 * dims * (1 + log_2pi);
    const auto& p = c_.ppo;
    const auto adv = g(advantages_), ret = g(returns_), old_v = g(old_values_);
    const auto ratio = torch::exp(log_prob - g(old_log_prob_));
    const auto surrogate =
        torch::max(-adv * ratio, -adv * torch::clamp(ratio, 1 - p.clip_param, 1 + p.clip_param))
            .mean();
    const auto error = (value - ret).square();
    const auto value_loss =
        p.use_clipped_value_loss
            ? torch::max(
                  error,
                  (old_v + torch::clamp(value - old_v, -p.clip_param, p.clip_param) - ret).square())
                  .mean()
            : error.mean();
    const auto total = surrogate + p.value_loss_coef * value_loss - p.entropy_coef * entropy +
                       c_.world_model_coef * wm;

    double kl = 0;
    {
      torch::NoGradGuard guard;
      const auto old_std = g(old_std_), new_std = std_dev.expand_as(old_std);
      kl = (torch::log(new_std / old_std + 1e-5) +
            (old_std.square() + (g(old_mean_) - mean).square()) / (2 * new_std.square()) - 0.5)
               .sum(1)
               .mean()
               .item<double>();
    }
    lr_ = ppo::adapt_learning_rate(p, lr_, kl);
    for (auto& group : opt_.param_groups())
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr_);
    opt_.zero_grad();
    total.backward();
    const double norm = torch::nn::utils::clip_grad_norm_(params_, p.max_grad_norm);
    opt_.step();
    return {surrogate.item<double>(),
            value_loss.item<double>(),
            entropy.item<double>(),
            wm_proprio.item<double>(),
            wm_depth.item<double>(),
            wm_reward.item<double>(),
            wm_kl.item<double>(),
            kl,
            norm};
  }

 private:
  /// [dim × T·N] time-major storage as [T, N, dim] (a view).
  static torch::Tensor sequences(const MatX<float>& x) {
    return torch::from_blob(const_cast<float*>(x.data()), {steps, envs, x.rows()});
  }
  /// [T × N] per-step scalars as [T, N, 1] (a view).
  static torch::Tensor scalars(const MatX<float>& x) {
    return torch::from_blob(const_cast<float*>(x.data()), {envs, steps}).t().unsqueeze(2);
  }

  bench::TorchAgent& a_;
  agent::Config c_;
  std::vector<torch::Tensor> params_;
  torch::optim::Adam opt_;
  double lr_;
  torch::Tensor proprio_, frame_, depth_, command_, privileged_, prev_action_, noise_, wm_reward_,
      actions_, old_mean_, old_std_, starts_, old_log_prob_, advantages_, returns_, old_values_,
      initial_deter_, initial_stoch_;
};

void print_parity(const agent::UpdateStats& s, const Terms& q) {
  // the surrogate is a mean of normalised advantages at ratio 1: zero up to rounding, so the
  // absolute difference is the one to read there
  const auto row = [](const char* name, double ours, double anchor) {
    const double diff = std::abs(ours - anchor);
    std::printf("  %-12s ours %12.6g  libtorch %12.6g  |diff| %.2e  rel. %.2e\n", name, ours,
                anchor, diff, diff / std::max(std::abs(anchor), 1e-30));
  };
  std::printf("agent.joint_update: first step from the same weights and rollout\n");
  row("surrogate", s.surrogate, q.surrogate);
  row("value", s.value, q.value);
  row("entropy", s.entropy, q.entropy);
  row("wm_proprio", s.wm_proprio, q.wm_proprio);
  row("wm_depth", s.wm_depth, q.wm_depth);
  row("wm_reward", s.wm_reward, q.wm_reward);
  row("wm_kl", s.wm_kl, q.wm_kl);
  row("policy_kl", s.kl, q.kl);
  row("grad_norm", s.grad_norm, q.grad_norm);
}

#endif  // WMLOCO_HAVE_TORCH

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> thread_counts;
  for (int i = 1; i < argc; ++i) thread_counts.push_back(std::atoi(argv[i]));
  if (thread_counts.empty()) thread_counts = {1, 2};
  bench::set_threads(1);
  auto model = agent::make_model<float>(update_config());
  auto trainer = agent::make_trainer(model, envs);
  auto rollout = agent::make_rollout(model, envs);
  collect(model, trainer, rollout);
  const double fwd = forward_flops(model) * double(steps * envs);
  std::printf(
      "agent.joint_update: T %lld x N %lld = %lld samples, %lld parameters, forward "
      "GEMMs %.1f GFLOP (step counted as 3x: %.1f GFLOP)\n",
      static_cast<long long>(steps), static_cast<long long>(envs),
      static_cast<long long>(steps * envs), static_cast<long long>(model.arena.size()), fwd / 1e9,
      3 * fwd / 1e9);
  const auto ours_step = [&] { agent::update(model, trainer, rollout, nullptr, 0.02); };

#ifdef WMLOCO_HAVE_TORCH
  bench::TorchAgent agent_t(model);  // before our first step changes the weights
  TorchUpdate anchor(agent_t, rollout, trainer.adam.lr);
  const auto ours_first = agent::update(model, trainer, rollout, nullptr, 0.02);
  print_parity(ours_first, anchor.step(torch::arange(envs)));
  const auto anchor_step = [&] { anchor.step(torch::randperm(envs, torch::kLong)); };
#endif

  for (const int threads : thread_counts) {
    WMLOCO_REQUIRE(threads >= 1, "joint_update: thread counts must be >= 1, got ", threads);
    const int blas_threads = bench::set_threads(threads);
    const std::string t = "_t" + std::to_string(threads);
    const double load_before = bench::load_average();
#ifdef WMLOCO_HAVE_TORCH
    const auto [t_ours, t_torch] = interleaved_seconds(ours_step, anchor_step);
#else
    const double t_ours = bench::seconds_per_call(ours_step, samples);
#endif
    const double peak = sgemm_gflops(512, 512, 4096);
    const double rssm_gemm = sgemm_gflops(3 * 512, 2 * 512, envs);
    std::printf(
        "agent.joint_update %d thread(s) (OpenBLAS %d), load average %.2f -> %.2f; Eigen "
        "sgemm 512x512x4096 %.1f GFLOP/s, GRU-shaped 1536x1024x171 %.1f GFLOP/s\n",
        threads, blas_threads, load_before, bench::load_average(), peak, rssm_gemm);
#ifdef WMLOCO_HAVE_TORCH
    bench::report("agent.joint_update", "update_T24xN171" + t, t_ours, t_torch, "libtorch", "s");
    std::printf("  libtorch achieves %.1f GFLOP/s\n", 3 * fwd / t_torch / 1e9);
#else
    std::printf("update_T24xN171%s: ours %.4g s (libtorch not found: anchor skipped)\n", t.c_str(),
                t_ours);
#endif
    bench::report("agent.joint_update", "gemm_GFLOPs" + t, 3 * fwd / t_ours / 1e9, peak,
                  "eigen_sgemm_512x512x4096", "GFLOP/s");
    // the deterministic mode (train.deterministic) against Eigen's threaded GEMM: its cost
    const double t_fixed = bench::seconds_per_call(
        [&] {
          const core::DeterministicProducts fixed(true);
          ours_step();
        },
        samples);
    bench::report("agent.joint_update", "deterministic_update_T24xN171" + t, t_fixed, t_ours,
                  "ours_eigen_threaded_gemm", "s");
  }
  return 0;
}
