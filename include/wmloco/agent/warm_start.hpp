#pragma once
/// \file Warm start: a new model begins as a trained one, e.g. stairs-with-depth WM-LOCO (or
/// PPO) from the blind flat-ground walker.
///
/// The policy input is the concatenation of blocks x = [e_p; c; e_d; f] (agent.hpp), and the
/// critic reads [x; privileged]. A model that gains blocks (the depth embedding e_d, WM-LOCO's
/// features f) differs from its source only in the input layers of the actor's and critic's
/// experts and gates. Those are copied block by block, and the columns of the new blocks get
/// zero weights, so at the start the new policy's mean and value are exactly the source's
/// whatever the camera shows; the new pathways (depth encoder, world model) keep their fresh
/// initialisation and learn from there. Every other tensor — encoders, hidden layers, log-std —
/// and the proprio normaliser's statistics are copied as they are, so the trained action std
/// replaces `agent.init_action_std`. Optimiser moments start at zero.
///
/// What cannot be joined is refused with a `wmloco::Error` naming the tensor or block, before
/// the target changes: another hidden size or expert count, a source block the new model lacks
/// (e.g. a source that sees depth into a blind model), a source tensor without a counterpart.

#include <string>
#include <string_view>
#include <vector>

#include <wmloco/agent/agent.hpp>

namespace wmloco::agent {

/// One named block of an input layout.
struct InputBlock {
  std::string name;
  Index size = 0;
};

/// The policy input's blocks (the critic's with `critic`), in the order `forward` concatenates
/// them; blocks of size 0 are left out.
inline std::vector<InputBlock> input_blocks(const Config& c, bool critic) {
  std::vector<InputBlock> all{{"proprio", c.proprio_features()},
                              {"command", c.inputs.command},
                              {"depth", c.depth_embed()},
                              {"features", c.has_world_model() ? c.world_model.feature : 0}};
  if (critic) all.push_back({"privileged", c.inputs.privileged});
  std::vector<InputBlock> out;
  for (auto& b : all)
    if (b.size > 0) out.push_back(std::move(b));
  return out;
}

namespace detail {

/// 0: not an input layer; 1: the actor's; 2: the critic's (an expert's first linear or the gate).
inline int input_layer_of(std::string_view name) {
  const bool input = name.ends_with(".gate.w") || name.ends_with(".l0.w");
  if (!input) return 0;
  if (name.starts_with("actor.")) return 1;
  if (name.starts_with("critic.")) return 2;
  return 0;
}

/// Pathways only the new model may have: their input blocks start at zero weight.
inline bool new_pathway(std::string_view name) {
  return name.starts_with("depth_encoder.") || name.starts_with("wm.");
}

/// W_target = W_source with its columns moved block by block, the new blocks' columns zero.
template <Scalar S>
MatX<S> remap_columns(const std::string& name, ConstMatMap<S> w,
                      const std::vector<InputBlock>& from, const std::vector<InputBlock>& to,
                      Index target_cols) {
  MatX<S> out = MatX<S>::Zero(w.rows(), target_cols);
  Index src = 0;
  for (const auto& b : from) {
    Index dst = 0;
    const InputBlock* match = nullptr;
    for (const auto& t : to) {
      if (t.name == b.name) {
        match = &t;
        break;
      }
      dst += t.size;
    }
    WMLOCO_REQUIRE(match != nullptr, "warm start: the source's input block '", b.name, "' (",
                   b.size, " inputs of '", name, "') has no place in the new model");
    WMLOCO_REQUIRE(match->size == b.size, "warm start: input block '", b.name, "' of '", name,
                   "' has ", b.size, " inputs in the source, ", match->size, " in the new model");
    out.middleCols(dst, b.size) = w.middleCols(src, b.size);
    src += b.size;
  }
  WMLOCO_REQUIRE(src == w.cols(), "warm start: '", name, "' has ", w.cols(),
                 " inputs in the source, its blocks ", src);
  return out;
}

/// The target arena's new values: every tensor of `from` joined into `to` (see the file comment).
template <Scalar S>
VecX<S> joined_values(const nn::ParamArena<S>& from, const Config& from_cfg,
                      const nn::ParamArena<S>& to, const Config& to_cfg, const char* what) {
  VecX<S> values = to.values();
  for (const auto& e : from.entries())
    WMLOCO_REQUIRE(to.find(e.name).valid(), "warm start: the source's ", what, " tensor '", e.name,
                   "' has no counterpart in the new model (other layers or experts?)");
  for (std::size_t i = 0; i < to.entries().size(); ++i) {
    const auto& e = to.entries()[i];
    const nn::Param target = to.param(static_cast<Index>(i));
    const nn::Param source = from.find(e.name);
    if (!source.valid()) {
      WMLOCO_REQUIRE(new_pathway(e.name), "warm start: the new model's ", what, " tensor '", e.name,
                     "' has no counterpart in the source (other layers or experts?)");
      continue;
    }
    const ConstMatMap<S> w = from.value(source);
    MatMap<S> dst(values.data() + target.offset, target.rows, target.cols);
    const int layer = input_layer_of(e.name);
    if (layer != 0 && source.cols != target.cols) {
      WMLOCO_REQUIRE(source.rows == target.rows, "warm start: '", e.name, "' has ", source.rows,
                     " outputs in the source, ", target.rows, " in the new model");
      dst = remap_columns<S>(e.name, w, input_blocks(from_cfg, layer == 2),
                             input_blocks(to_cfg, layer == 2), target.cols);
      continue;
    }
    WMLOCO_REQUIRE(source.rows == target.rows && source.cols == target.cols, "warm start: '",
                   e.name, "' is ", source.rows, "x", source.cols, " in the source, ", target.rows,
                   "x", target.cols, " in the new model (other hidden sizes or experts?)");
    dst = w;
  }
  return values;
}

}  // namespace detail

/// Makes `target` start as `source` (see the file comment); `target` is unchanged on error.
template <Scalar S>
void warm_start(const Model<S>& source, Model<S>& target) {
  const auto& sp = source.proprio_normalizer;
  auto& tp = target.proprio_normalizer;
  WMLOCO_REQUIRE(sp.mean.size() == tp.mean.size(), "warm start: the proprio history has ",
                 sp.mean.size(), " entries in the source, ", tp.mean.size(), " in the new model");
  VecX<S> values =
      detail::joined_values(source.arena, source.cfg, target.arena, target.cfg, "model");
  VecX<S> amp_values = target.amp_arena.values();
  const bool amp = source.cfg.use_amp && target.cfg.use_amp;
  if (amp) {
    WMLOCO_REQUIRE(
        source.discriminator.normalizer.mean.size() == target.discriminator.normalizer.mean.size(),
        "warm start: the AMP state differs in size");
    amp_values =
        detail::joined_values(source.amp_arena, source.cfg, target.amp_arena, target.cfg, "AMP");
  }
  // everything checked: commit
  target.arena.values() = values;
  target.arena.grads().setZero();
  tp.mean = sp.mean;
  tp.var = sp.var;
  tp.count = sp.count;
  if (amp) {
    target.amp_arena.values() = amp_values;
    target.discriminator.normalizer.mean = source.discriminator.normalizer.mean;
    target.discriminator.normalizer.var = source.discriminator.normalizer.var;
    target.discriminator.normalizer.count = source.discriminator.normalizer.count;
  }
}

}  // namespace wmloco::agent
