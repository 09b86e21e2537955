// A policy's inference path (either method) as one ONNX model (IR 8, opset 17), for runtimes
// other than ours: the proprio and depth encoders, WM-LOCO's RSSM posterior step with h, z and
// the previous action as explicit inputs and outputs (and the reset state as an output), f = g(h),
// and the MoE actor's mean, i.e. the deterministic action deploy runs. The observation
// normaliser is inside the model; the action mapping, default pose, control rate and observation
// layout are its metadata_props. Also writes <out>.steps.bin (our weight-file format): the C++
// policy's inputs, actions and recurrent state over the control steps of deploy's loop on the
// reference stepper, which tools/onnx_check.py replays through the graph.
//
//   export_onnx [--run-dir DIR | --pretrained NAME] --out FILE.onnx [--steps 100]
//   [--config FILE] [--set key=value ...] [--smoke]
#include <charconv>
#include <cstdio>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "common/onnx.hpp"
#include "common/setup.hpp"

using namespace wmloco;
namespace onnx = wmloco::examples::onnx;

namespace {

constexpr const char* usage =
    "export_onnx: the inference policy as one ONNX model, and a recording of it for parity\n"
    "  --run-dir DIR (a train run; without it: freshly initialised weights)\n"
    "  --pretrained NAME (a shipped policy, models/pretrained/<name>)\n"
    "  --out FILE.onnx (also writes FILE.onnx.steps.bin)  --steps N (recorded control steps)\n"
    "  --config FILE  --set key=value  --smoke";

using Dims = std::vector<std::int64_t>;
constexpr std::int64_t batch = -1;

/// Writes the layers of one agent into an ONNX graph. Tensors are batch-major (a row per
/// sample, where our matrices hold a column per sample): the memory of a column-major
/// [out × in] weight is the row-major [in × out] matrix that Gemm multiplies a row batch by,
/// and a Conv2d weight is already PyTorch's (and ONNX's) [Cout, Cin, kh, kw].
class Exporter {
 public:
  Exporter(const agent::Model<float>& m, onnx::Graph& g) : m_(m), g_(g) {}

  /// y = x·Wᵀ + b. With `in_scale` s the weights are W·diag(1/s): the normaliser's division by
  /// the running std folded into the first layer of the proprio encoder.
  std::string linear(const nn::Linear& l, const std::string& x,
                     const VecX<float>* in_scale = nullptr) {
    auto w = values(l.w);
    std::string w_name = name(l.w);
    const Index in = l.cfg.in, out = l.cfg.out;
    if (in_scale != nullptr) {
      for (Index j = 0; j < in; ++j)
        for (Index o = 0; o < out; ++o) {
          auto& v = w[std::size_t(j * out + o)];
          v = float(double(v) / double((*in_scale)[j]));
        }
      w_name += "_over_std";
    }
    const auto wt = g_.constant(w_name, {in, out}, w);
    if (!l.b.valid()) return g_.node("MatMul", {x, wt});
    return g_.node("Gemm", {x, wt, weight(l.b, {out})});
  }

  /// LayerNorm over the trailing dimensions from `axis` on (γ, β of those dims).
  std::string layer_norm(const nn::LayerNorm& l, const std::string& x, const Dims& dims,
                         std::int64_t axis) {
    WMLOCO_CHECK(l.cfg.affine, "export: LayerNorm without γ, β");
    return g_.node("LayerNormalization", {x, weight(l.gamma, dims), weight(l.beta, dims)},
                   {{"axis", axis}, {"epsilon", float(l.cfg.eps)}});
  }

  std::string activate(nn::Activation a, const std::string& x) {
    switch (a) {
      case nn::Activation::none:
        return x;
      case nn::Activation::elu:
        return g_.node("Elu", {x});  // alpha 1, as ours
      case nn::Activation::relu:
        return g_.node("Relu", {x});
      case nn::Activation::tanh:
        return g_.node("Tanh", {x});
      case nn::Activation::silu:
        return g_.node("Mul", {x, g_.node("Sigmoid", {x})});
    }
    return x;
  }

  std::string mlp(const nn::Mlp& m, std::string x, const VecX<float>* in_scale = nullptr) {
    for (std::size_t i = 0; i + 1 < m.linears.size(); ++i) {
      x = linear(m.linears[i], x, i == 0 ? in_scale : nullptr);
      if (m.cfg.layer_norm) x = layer_norm(m.norms[i], x, {m.cfg.hidden[i]}, -1);
      x = activate(m.cfg.activation, x);
    }
    const auto* scale = m.linears.size() == 1 ? in_scale : nullptr;
    return activate(m.cfg.output_activation, linear(m.linears.back(), x, scale));
  }

  /// Σ_k softmax(gate(x))_k · expert_k(x), summed in the order the C++ forward sums.
  std::string moe(const nn::Moe& m, const std::string& x) {
    if (m.cfg.experts == 1) return mlp(m.experts.front(), x);
    const auto gates = g_.node("Softmax", {linear(m.gate, x)}, {{"axis", std::int64_t(1)}});
    std::string y;
    for (Index k = 0; k < m.cfg.experts; ++k) {
      const auto e = g_.node("Mul", {mlp(m.experts[std::size_t(k)], x), slice(gates, k, k + 1)});
      y = y.empty() ? e : g_.node("Add", {y, e});
    }
    return y;
  }

  /// The depth encoder on [batch, C, H, W] → [batch, embed] (NCHW flattened, as ours).
  std::string conv_encoder(const nn::ConvEncoder& e, std::string x) {
    for (std::size_t i = 0; i < e.convs.size(); ++i) {
      const auto& c = e.convs[i];
      const auto& s = c.shape;
      std::vector<std::string> in{
          x, weight(c.w, {s.out_channels, s.in_channels, s.kernel_h, s.kernel_w})};
      if (c.b.valid()) in.push_back(weight(c.b, {s.out_channels}));
      x = g_.node("Conv", in,
                  {{"kernel_shape", Dims{s.kernel_h, s.kernel_w}},
                   {"strides", Dims{s.stride_h, s.stride_w}},
                   {"pads", Dims{s.padding_h, s.padding_w, s.padding_h, s.padding_w}}});
      // our LayerNorm spans the stage's whole C × H × W map: ONNX's from axis 1 on
      if (e.cfg.layer_norm)
        x = layer_norm(e.norms[i], x, {s.out_channels, s.conv_out_h(), s.conv_out_w()}, 1);
      x = activate(e.cfg.activation, x);
    }
    return g_.node("Flatten", {x}, {{"axis", std::int64_t(1)}});
  }

  /// Columns [begin, end) of a [batch, n] tensor.
  std::string slice(const std::string& x, Index begin, Index end, std::string out = "") {
    return g_.node("Slice",
                   {x, g_.constant("", {1}, std::vector<std::int64_t>{begin}),
                    g_.constant("", {1}, std::vector<std::int64_t>{end}),
                    g_.constant("", {1}, std::vector<std::int64_t>{1})},
                   {}, std::move(out));
  }

  std::string scalar(float v) { return g_.constant("", {}, std::vector<float>{v}); }

  /// One RSSM posterior step (rssm::observe): writes h_next, z_next — the posterior mean, or
  /// with `agent.sample_latent_when_acting` a draw from the input `latent_noise` (N(0, 1)).
  /// \param embed e_t = [e_p, e_d]
  void rssm_step(const std::vector<std::string>& embed) {
    const auto& c = m_.cfg.world_model;
    const auto& w = m_.world_model;
    const Index d = c.deter;
    auto x = linear(w.input, g_.node("Concat", {"z", "prev_action"}, {{"axis", std::int64_t(1)}}));
    x = activate(nn::Activation::silu, layer_norm(w.input_norm, x, {c.hidden}, -1));
    // the LN-GRU (nn/gru.hpp): one bias-free [x, h] → 3·deter layer, LayerNorm, then the gates
    const auto& gru = w.gru;
    auto gates = g_.node("MatMul", {g_.node("Concat", {x, "h"}, {{"axis", std::int64_t(1)}}),
                                    weight(gru.w, {gru.w.cols, gru.w.rows})});
    gates = layer_norm(gru.norm, gates, {3 * d}, -1);
    const auto one = scalar(1);
    const auto r = g_.node("Sigmoid", {slice(gates, 0, d)});
    const auto cand = g_.node("Tanh", {g_.node("Mul", {r, slice(gates, d, 2 * d)})});
    const auto u = g_.node("Sigmoid", {g_.node("Sub", {slice(gates, 2 * d, 3 * d), one})});
    g_.node("Add", {g_.node("Mul", {u, cand}), g_.node("Mul", {g_.node("Sub", {one, u}), "h"})}, {},
            "h_next");
    std::vector<std::string> post_in{"h_next"};
    post_in.insert(post_in.end(), embed.begin(), embed.end());
    const auto post = mlp(w.posterior, g_.node("Concat", post_in, {{"axis", std::int64_t(1)}}));
    if (!m_.cfg.acts_on_latent_draws()) {
      slice(post, 0, c.stoch, "z_next");  // the Gaussian's mean
    } else {  // a draw, as collection makes: mean + (2·σ(raw / 2) + min_std) · noise
      g_.input("latent_noise", {batch, c.stoch});
      const auto half = g_.node("Mul", {slice(post, c.stoch, 2 * c.stoch), scalar(0.5f)});
      const auto std_dev = g_.node(
          "Add", {g_.node("Mul", {g_.node("Sigmoid", {half}), scalar(2)}),
                  scalar(static_cast<float>(c.min_std))});
      g_.node("Add", {slice(post, 0, c.stoch), g_.node("Mul", {std_dev, "latent_noise"})}, {},
              "z_next");
    }
    g_.node("Tanh", {weight(w.initial, {1, d})}, {}, "initial_deter");
  }

  /// The whole policy step: inputs proprio, command, depth (and h, z, prev_action), outputs
  /// action (and h_next, z_next, initial_deter).
  void policy() {
    const auto& c = m_.cfg;
    const auto& in = c.inputs;
    g_.input("proprio", {batch, in.proprio});
    std::string p = "proprio";
    const auto& norm = m_.proprio_normalizer;
    // the normaliser's x̂ = (x − μ) / s, s = √(σ² + variance_eps) + eps, computed as ours does
    const VecX<float> s = (norm.var.array() + norm.variance_eps).sqrt() + norm.eps;
    // 1/s folds into the encoder's first layer (one node fewer, no per-step division); μ stays a
    // subtraction before it: folded into the bias too, b − (W/s)·μ (up to 13 for the shipped
    // policy, where |b| < 0.4) would be rounded to float32, a few 1e-7 off in the first layer
    // alone. A clip (or no encoder) needs x̂ itself.
    const bool fold = c.normalize_proprio && c.has_proprio_encoder() && norm.clip == 0;
    if (c.normalize_proprio) {
      p = g_.node("Sub", {p, vector_constant("proprio_normalizer.mean", norm.mean)});
      if (!fold) p = g_.node("Div", {p, vector_constant("proprio_normalizer.std", s)});
      if (norm.clip > 0) p = g_.node("Clip", {p, scalar(-norm.clip), scalar(norm.clip)});
    }
    const auto e_p = c.has_proprio_encoder() ? mlp(m_.proprio_encoder, p, fold ? &s : nullptr) : p;
    std::vector<std::string> parts{e_p};
    if (in.command > 0) {
      g_.input("command", {batch, in.command});
      parts.push_back("command");
    }
    std::string e_d;
    if (c.has_depth()) {
      g_.input("depth", {batch, in.depth.channels, in.depth.height, in.depth.width});
      e_d = conv_encoder(m_.depth_encoder, "depth");
      parts.push_back(e_d);
    }
    if (c.has_world_model()) {
      const auto& wm = c.world_model;
      g_.input("h", {batch, wm.deter});
      g_.input("z", {batch, wm.stoch_size()});
      g_.input("prev_action", {batch, in.action});
      rssm_step({e_p, e_d});
      parts.push_back(mlp(m_.world_model.feature_head, "h_next"));
    }
    const auto x =
        parts.size() == 1 ? parts[0] : g_.node("Concat", parts, {{"axis", std::int64_t(1)}});
    g_.node("Identity", {moe(m_.actor, x)}, {}, "action");
    g_.output("action", {batch, in.action});
    if (c.has_world_model()) {
      g_.output("h_next", {batch, c.world_model.deter});
      g_.output("z_next", {batch, c.world_model.stoch_size()});
      g_.output("initial_deter", {1, c.world_model.deter});
    }
  }

 private:
  const std::string& name(const nn::Param& p) const {
    return m_.arena.entries()[std::size_t(p.index)].name;
  }
  std::vector<float> values(const nn::Param& p) const {
    const auto v = m_.arena.value(p);
    return {v.data(), v.data() + v.size()};
  }
  std::string weight(const nn::Param& p, const Dims& dims) {
    return g_.constant(name(p), dims, values(p));
  }
  std::string vector_constant(const std::string& name, const VecX<float>& v) {
    return g_.constant(name, {v.size()}, std::vector<float>(v.data(), v.data() + v.size()));
  }

  const agent::Model<float>& m_;
  onnx::Graph& g_;
};

/// The shortest decimal that reads back as `v`.
std::string number(double v) {
  char b[32];
  return std::string(b, std::to_chars(b, b + sizeof(b), v).ptr);
}

template <class T, class F>
std::string joined(const T& xs, F f) {
  std::string s;
  for (const auto& x : xs) s += (s.empty() ? "" : ",") + f(x);
  return s;
}

/// What a runtime needs beside the graph: how actions become joint targets, and what each
/// input holds (the observation the env assembles, env/observation.hpp).
std::vector<std::pair<std::string, std::string>> metadata(const agent::Config& a,
                                                          const env::Config& e,
                                                          const env::ObservationSpec& spec,
                                                          std::span<const std::string> joints) {
  const auto& o = e.obs;
  const std::string j = std::to_string(spec.action);
  std::vector<std::pair<std::string, std::string>> m{
      {"method", agent::name_of(a.method)},
      {"control_dt", number(spec.control_dt)},
      {"action_scale", number(e.action.scale)},
      {"action_clip", number(e.action.clip)},
      {"action_mapping",
       "joint position target = default_joint_pos + action_scale * clip(action, -action_clip, "
       "action_clip), tracked by the joints' PD controllers"},
      {"default_joint_pos", joined(e.robot.default_pose, number)},
      {"joint_names", joined(joints, [](const std::string& s) { return s; })},
      {"proprio", std::to_string(spec.history) + " frames of " +
                      std::to_string(spec.proprio_frame) +
                      ", newest first; a frame: (joint_pos - default_joint_pos)*" +
                      number(o.dof_pos) + " [" + j + "], joint_vel*" + number(o.dof_vel) + " [" +
                      j + "], base angular velocity in the base frame*" + number(o.ang_vel) +
                      " [3], gravity direction in the base frame [3], previous action [" + j + "]" +
                      (o.gait_phase ? ", sin and cos of 2*pi*gait phase [2]" : "") +
                      "; raw: the model normalises it"},
      {"command", "vx*" + number(o.command.x()) + " [m/s], vy*" + number(o.command.y()) +
                      " [m/s], yaw rate*" + number(o.command.z()) + " [rad/s]"}};
  if (a.has_depth())
    m.emplace_back("depth", "the head camera's depth, cropped to " +
                                std::to_string(spec.depth_height) + " x " +
                                std::to_string(spec.depth_width) +
                                " (row-major), clipped and normalised to [0, 1]");
  if (a.has_world_model())
    m.emplace_back("recurrent_state",
                   "feed h_next, z_next and action back as h, z and prev_action; at an episode "
                   "start h = initial_deter, z = 0, prev_action = 0");
  return m;
}

/// The ONNX model of `m`'s policy step.
std::string export_model(const agent::Model<float>& m,
                         const std::vector<std::pair<std::string, std::string>>& meta) {
  const auto& c = m.cfg;
  WMLOCO_REQUIRE(!c.has_world_model() || c.world_model.interval == 1,
                 "rssm.interval = ", c.world_model.interval,
                 ": only 1 is exported (the graph is one world-model step per control step)");
  WMLOCO_REQUIRE(!c.has_world_model() || c.world_model.latent == rssm::Latent::gaussian,
                 "rssm latent: only the Gaussian one is exported, not the categorical");
  onnx::Graph g;
  Exporter(m, g).policy();
  return g.model(std::string("wmloco_") + agent::name_of(c.method), 17, meta);
}

/// `steps` control steps of the C++ inference policy in deploy's loop, as tensors [· × steps]:
/// the observations it acted on, its actions, its recurrent state after each step, and
/// `start` = 1 where its memory was reset before the step (step 0 and after an episode end).
void record(const std::string& path, examples::ReferenceRig& rig, const agent::Model<float>& m,
            Index steps) {
  auto& task = rig.task;
  const auto spec = task.spec();
  train::AgentPolicy<float> policy(m, 1);
  auto obs = env::Observations<float>::zeros(spec, 1);
  MatX<float> actions;
  env::StepInfo<float> info;
  const bool wm = m.cfg.has_world_model();
  MatX<float> proprio(spec.proprio, steps), command(spec.command, steps), depth(spec.depth, steps),
      action(spec.action, steps), h(wm ? m.cfg.world_model.deter : 0, steps),
      z(wm ? m.cfg.world_model.stoch_size() : 0, steps), start = MatX<float>::Zero(1, steps),
      noise(m.cfg.acts_on_latent_draws() ? m.cfg.world_model.noise_size() : 0, steps);
  task.reset_all(obs);
  policy.reset({0});
  start(0, 0) = 1;
  for (Index k = 0; k < steps; ++k) {
    proprio.col(k) = obs.proprio;
    command.col(k) = obs.command;
    depth.col(k) = obs.depth;
    policy.act(obs, actions);
    action.col(k) = actions;
    if (wm) {
      h.col(k) = policy.state().world_model.deter;
      z.col(k) = policy.state().world_model.stoch;
      if (noise.rows() > 0) noise.col(k) = policy.latent_noise();
    }
    task.step(actions, obs, info);
    if (info.terminated[0] || info.truncated[0]) {
      policy.reset({0});
      if (k + 1 < steps) start(0, k + 1) = 1;
    }
  }
  std::vector<nn::TensorView<float>> views;
  for (auto [name, x] : {std::pair{"proprio", &proprio},
                         {"command", &command},
                         {"depth", &depth},
                         {"action", &action},
                         {"h", &h},
                         {"z", &z},
                         {"latent_noise", &noise},
                         {"start", &start}})
    if (x->size() > 0) views.push_back({name, x->rows(), x->cols(), x->data()});
  nn::save_tensors(path, views);
}

int run(int argc, char** argv) {
  auto c = examples::default_config();
  auto s = examples::make_settings(c);
  std::string out, pretrained;
  long steps = 100;
  s.add("export.out", out, "the ONNX file (and <out>.steps.bin, the parity recording)");
  s.add("export.steps", steps, "control steps recorded for the parity check");
  s.add("export.pretrained", pretrained, "a shipped policy (models/pretrained/<name>)");
  // a run's resolved configuration first (the architecture must match its checkpoint)
  const auto source = examples::load_run_config(argc, argv, s);
  std::vector<std::string> switches;
  if (!examples::parse_command_line(argc, argv, s,
                                    {{"--run-dir", "train.run_dir"},
                                     {"--pretrained", "export.pretrained"},
                                     {"--out", "export.out"},
                                     {"--steps", "export.steps"}},
                                    switches, {"--smoke"}, usage))
    return 0;
  examples::check_pretrained(source, c.terrain, "reference");
  if (examples::has(switches, "--smoke")) {
    examples::apply_smoke_sizes(s);
    out = examples::fresh_smoke_dir("export_onnx") + "/policy.onnx";
    std::filesystem::create_directories(std::filesystem::path(out).parent_path());
  }
  WMLOCO_REQUIRE(!out.empty(), "export.out: give the ONNX file to write (--out FILE.onnx)");
  WMLOCO_REQUIRE(steps >= 1, "export.steps must be >= 1, got ", steps);

  Eigen::setNbThreads(1);
  const env::Config e = examples::deployment_config(c);
  examples::ReferenceRig rig(c, e);
  const std::string& dir = source.dir;
  const auto model =
      examples::run_model(c, rig.task.spec(), dir.empty() ? "" : dir + "/checkpoint");
  std::cout << "export_onnx: " << agent::name_of(c.agent.method) << ", "
            << (dir.empty() ? "freshly initialised weights (no --run-dir)"
                            : "weights of " + dir + "/checkpoint")
            << "\n";
  const auto bytes =
      export_model(model, metadata(model.cfg, e, rig.task.spec(), rig.sim.joint_names()));
  core::write_file_atomic(out, bytes);
  record(out + ".steps.bin", rig, model, steps);
  std::printf(
      "wrote %s (%zu bytes) and %s.steps.bin (%ld control steps); parity: /usr/bin/python3 "
      "%s/tools/onnx_check.py %s\n",
      out.c_str(), bytes.size(), out.c_str(), steps, WMLOCO_SOURCE_DIR, out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return examples::guarded_main("export_onnx", argc, argv, run); }
