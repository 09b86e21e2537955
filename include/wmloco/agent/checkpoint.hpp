#pragma once
/// \file Checkpoints: everything a resumed run needs — the model's weights, both optimisers'
/// moments and steps, the current (adapted) learning rate, the normalisers, the envs' recurrent
/// state, the trainer's RNG and the iteration.
///
/// Two files in a directory, each written atomically (temp file + rename):
/// - `tensors.bin`: every tensor, in the weight-file format of nn/serialize.hpp, with the
///   iteration as its counter; loading checks every name and shape, so a checkpoint of another
///   architecture (or method) is refused with the first tensor that differs;
/// - `state.json`: the integers and doubles (iteration, learning rate, Adam steps, normaliser
///   counts, the actor's step counter, the RNG state as decimal strings) and the method; `load`
///   checks that both files belong to the same iteration. Its last member is a CRC-32C seal of
///   the text (core/checksum.hpp), checked before it is parsed; the tensors carry their own.
///
/// With rssm.interval > 1 the actor's action history and pending episode starts are tensors
/// too, and its step counter (the world model's phase) is restored: the resumed run steps the
/// world model on the same control steps. Checkpoints of interval 1 hold neither tensor (as
/// before the option existed); a checkpoint without `actor_step` loads it as 0.
///
/// An inference-only policy (`save_policy` / `load_policy`, at the end) is the deployable part of
/// a checkpoint: the weights and the observation normaliser.

#include <filesystem>
#include <string>
#include <vector>

#include <wmloco/agent/collect.hpp>
#include <wmloco/core/checksum.hpp>
#include <wmloco/core/file.hpp>
#include <wmloco/core/json.hpp>
#include <wmloco/nn/serialize.hpp>

namespace wmloco::agent {

namespace detail {

template <Scalar S>
void add_arena(std::vector<nn::TensorView<S>>& v, const std::string& prefix,
               nn::ParamArena<S>& arena) {
  for (auto t : nn::tensor_views(arena)) {
    t.name = prefix + t.name;
    v.push_back(t);
  }
}
template <Scalar S>
void add(std::vector<nn::TensorView<S>>& v, const std::string& name, MatX<S>& m) {
  if (m.size() > 0) v.push_back({name, m.rows(), m.cols(), m.data()});
}
template <Scalar S>
void add(std::vector<nn::TensorView<S>>& v, const std::string& name, VecX<S>& m) {
  if (m.size() > 0) v.push_back({name, m.size(), 1, m.data()});
}

template <Scalar S>
std::vector<nn::TensorView<S>> checkpoint_tensors(Model<S>& m, Trainer<S>& tr) {
  std::vector<nn::TensorView<S>> v;
  add_arena(v, "model/", m.arena);
  add(v, "adam/m", tr.adam_state.m);
  add(v, "adam/v", tr.adam_state.v);
  add(v, "normalizer/proprio/mean", m.proprio_normalizer.mean);
  add(v, "normalizer/proprio/var", m.proprio_normalizer.var);
  if (m.cfg.use_amp) {
    add_arena(v, "amp/", m.amp_arena);
    add(v, "amp_adam/m", tr.amp_adam_state.m);
    add(v, "amp_adam/v", tr.amp_adam_state.v);
    add(v, "normalizer/amp/mean", m.discriminator.normalizer.mean);
    add(v, "normalizer/amp/var", m.discriminator.normalizer.var);
  }
  add(v, "actor/deter", tr.actor.world_model.deter);
  add(v, "actor/stoch", tr.actor.world_model.stoch);
  add(v, "actor/prev_action", tr.actor.prev_action);
  add(v, "actor/action_history", tr.actor.action_history);  // interval > 1 only (else empty)
  add(v, "actor/wm_pending", tr.actor.wm_pending);
  add(v, "actor/start", tr.start);
  add(v, "actor/last_reward", tr.last_reward);
  add(v, "normalizer/return/discounted", tr.discounted_return);  // agent.normalize_rewards only
  add(v, "normalizer/return/mean", tr.return_stats.mean);
  add(v, "normalizer/return/var", tr.return_stats.var);
  return v;
}

inline core::Json rng_json(const core::Rng::State& s) {
  auto j = core::Json::object();
  j.set("key", std::to_string(s.key));
  j.set("counter", std::to_string(s.counter));
  j.set("used", static_cast<unsigned>(s.used));
  auto block = core::Json::array();
  for (auto b : s.block) block.push_back(static_cast<unsigned long>(b));
  j.set("block", block);
  return j;
}

inline core::Rng::State rng_state(const core::Json& j) {
  core::Rng::State s;
  s.key = std::stoull(j.at("key").as_string("state.rng.key"));
  s.counter = std::stoull(j.at("counter").as_string("state.rng.counter"));
  s.used = static_cast<std::uint32_t>(j.at("used").as_int("state.rng.used"));
  const auto& block = j.at("block").as_array("state.rng.block");
  WMLOCO_REQUIRE(block.size() == 4, "state.rng.block must have 4 entries, got ", block.size());
  for (std::size_t i = 0; i < 4; ++i)
    s.block[i] = static_cast<std::uint32_t>(block[i].as_int("state.rng.block[i]"));
  return s;
}

// The sealed JSON of a checkpoint or a policy (`kind`), checked: its seal, its format
// ("wmloco-<kind> v1") and that it was written for a model of `method`.
inline core::Json read_state(const std::string& path, const std::string& kind,
                             const std::string& method) {
  const std::string text = core::read_file(path, kind + " state");
  core::verify_text(text, path);
  auto j = core::Json::parse(text);
  const std::string format = "wmloco-" + kind + " v1";
  WMLOCO_REQUIRE(j.at("format").as_string("format") == format, path, ": not a ", format, " file");
  const auto found = j.at("method").as_string("method");
  WMLOCO_REQUIRE(found == method, path, ": a ", kind, " of method '", found,
                 "', but the model is '", method, "'");
  return j;
}

}  // namespace detail

/// Whether `dir` holds an inference-only policy (`save_policy`) rather than a checkpoint.
inline bool holds_policy(const std::string& dir) {
  return std::filesystem::exists(dir + "/policy.json");
}

/// Whether `dir` holds a checkpoint (`save_checkpoint`).
inline bool holds_checkpoint(const std::string& dir) {
  return std::filesystem::exists(dir + "/state.json");
}

/// The iterations the weights in `dir` (a checkpoint or an inference-only policy of `method`)
/// were trained for, read from its sealed state file and checked as loading checks it.
inline std::int64_t trained_iterations(const std::string& dir, const std::string& method) {
  const auto j = holds_policy(dir) ? detail::read_state(dir + "/policy.json", "policy", method)
                                   : detail::read_state(dir + "/state.json", "checkpoint", method);
  return j.at("iteration").as_int("iteration");
}

/// Writes the checkpoint into `dir` (created if needed).
template <Scalar S>
void save_checkpoint(const std::string& dir, Model<S>& m, Trainer<S>& tr) {
  std::filesystem::create_directories(dir);
  nn::save_tensors(dir + "/tensors.bin", detail::checkpoint_tensors(m, tr),
                   static_cast<std::uint64_t>(tr.iteration));
  auto j = core::Json::object();
  j.set("format", "wmloco-checkpoint v1");
  j.set("method", name_of(m.cfg.method));
  j.set("iteration", static_cast<long long>(tr.iteration));
  j.set("learning_rate", tr.adam.lr);
  j.set("adam_step", static_cast<long long>(tr.adam_state.step));
  j.set("amp_adam_step", static_cast<long long>(tr.amp_adam_state.step));
  j.set("proprio_normalizer_count", m.proprio_normalizer.count);
  j.set("amp_normalizer_count", m.discriminator.normalizer.count);
  j.set("return_normalizer_count", tr.return_stats.count);
  j.set("actor_step", static_cast<long long>(tr.actor.step));
  j.set("rng", detail::rng_json(tr.rng.state()));
  j.set("checksum", std::string(core::seal_placeholder));
  std::string text = j.dump(2) + "\n";
  core::seal_text(text);
  core::write_file_atomic(dir + "/state.json", text);
}

/// Restores a checkpoint written by `save_checkpoint` into a model and trainer built with the
/// same configuration (same method, sizes and env count); throws `wmloco::Error` naming what
/// differs, before changing anything it cannot restore completely.
template <Scalar S>
void load_checkpoint(const std::string& dir, Model<S>& m, Trainer<S>& tr) {
  const std::string json_path = dir + "/state.json";
  WMLOCO_REQUIRE(std::filesystem::exists(json_path) || !holds_policy(dir), dir,
                 " holds an inference-only policy (policy.json), not a checkpoint: it can be "
                 "evaluated, deployed or trained from (--init-from), not resumed");
  const auto j = detail::read_state(json_path, "checkpoint", name_of(m.cfg.method));
  // read the tensors into copies first, so a mismatch leaves the model untouched
  Model<S> m2 = m;
  Trainer<S> tr2;
  tr2.adam_state = tr.adam_state;
  tr2.amp_adam_state = tr.amp_adam_state;
  tr2.actor = tr.actor;
  tr2.start = tr.start;
  tr2.last_reward = tr.last_reward;
  tr2.discounted_return = tr.discounted_return;
  tr2.return_stats = tr.return_stats;
  const auto counter = nn::load_tensors(dir + "/tensors.bin", detail::checkpoint_tensors(m2, tr2));
  const auto iteration = j.at("iteration").as_int("iteration");
  const auto* actor_step = j.find("actor_step");
  WMLOCO_REQUIRE(
      actor_step != nullptr || m.cfg.world_model.interval == 1 || !m.cfg.has_world_model(),
      json_path, ": no actor_step, which rssm.interval ", m.cfg.world_model.interval,
      " needs (the world model's phase)");
  const std::int64_t step = actor_step != nullptr ? actor_step->as_int("actor_step") : 0;
  WMLOCO_REQUIRE(static_cast<long long>(counter) == iteration, dir,
                 ": tensors.bin is of iteration ", counter, " but state.json of ", iteration,
                 " (an interrupted save?)");
  m.arena = std::move(m2.arena);
  m.amp_arena = std::move(m2.amp_arena);
  m.proprio_normalizer = m2.proprio_normalizer;
  m.discriminator.normalizer = m2.discriminator.normalizer;
  m.proprio_normalizer.count =
      j.at("proprio_normalizer_count").as_number("proprio_normalizer_count");
  m.discriminator.normalizer.count = j.at("amp_normalizer_count").as_number("amp_normalizer_count");
  tr.adam_state = std::move(tr2.adam_state);
  tr.amp_adam_state = std::move(tr2.amp_adam_state);
  tr.adam_state.step = j.at("adam_step").as_int("adam_step");
  tr.amp_adam_state.step = j.at("amp_adam_step").as_int("amp_adam_step");
  tr.actor = std::move(tr2.actor);
  tr.actor.step = step;
  tr.start = std::move(tr2.start);
  tr.last_reward = std::move(tr2.last_reward);
  tr.discounted_return = std::move(tr2.discounted_return);
  tr.return_stats = tr2.return_stats;
  if (const auto* count = j.find("return_normalizer_count"))
    tr.return_stats.count = count->as_number("return_normalizer_count");
  tr.adam.lr = j.at("learning_rate").as_number("learning_rate");
  tr.rng.set_state(detail::rng_state(j.at("rng")));
  tr.iteration = iteration;
}

// ---- inference-only policies ---------------------------------------------------------------------
//
// What acting needs and nothing else: the model's weights and the observation normaliser, without
// the optimisers' moments, the envs' recurrent state or the AMP discriminator (about a third of a
// checkpoint). It is the file a robot gets and what models/pretrained/ ships where a checkpoint
// would be too large. Two files, as a checkpoint: `policy.bin` (the weight-file format, the
// iteration as its counter) and `policy.json` (format, method, iteration, normaliser count; sealed
// like state.json). A model loaded from it acts exactly as the saved one did; a run started from it
// (`--init-from`) begins with fresh optimiser state, as it does from a checkpoint.

namespace detail {
template <Scalar S>
std::vector<nn::TensorView<S>> policy_tensors(Model<S>& m) {
  std::vector<nn::TensorView<S>> v;
  add_arena(v, "model/", m.arena);
  add(v, "normalizer/proprio/mean", m.proprio_normalizer.mean);
  add(v, "normalizer/proprio/var", m.proprio_normalizer.var);
  return v;
}
}  // namespace detail

/// Writes the inference-only policy of `m` (trained for `iteration` iterations) into `dir`.
template <Scalar S>
void save_policy(const std::string& dir, Model<S>& m, std::int64_t iteration) {
  std::filesystem::create_directories(dir);
  nn::save_tensors(dir + "/policy.bin", detail::policy_tensors(m),
                   static_cast<std::uint64_t>(iteration));
  auto j = core::Json::object();
  j.set("format", "wmloco-policy v1");
  j.set("method", name_of(m.cfg.method));
  j.set("iteration", static_cast<long long>(iteration));
  j.set("proprio_normalizer_count", m.proprio_normalizer.count);
  j.set("checksum", std::string(core::seal_placeholder));
  std::string text = j.dump(2) + "\n";
  core::seal_text(text);
  core::write_file_atomic(dir + "/policy.json", text);
}

/// Loads a policy written by `save_policy` into a model of the same configuration; throws
/// `wmloco::Error` naming what differs (method, a tensor's name or shape, a checksum) before
/// changing the model. \return the iteration it was trained for
template <Scalar S>
std::int64_t load_policy(const std::string& dir, Model<S>& m) {
  const std::string json_path = dir + "/policy.json";
  const auto j = detail::read_state(json_path, "policy", name_of(m.cfg.method));
  Model<S> m2 = m;
  const auto counter = nn::load_tensors(dir + "/policy.bin", detail::policy_tensors(m2));
  const auto iteration = j.at("iteration").as_int("iteration");
  WMLOCO_REQUIRE(static_cast<long long>(counter) == iteration, dir, ": policy.bin is of iteration ",
                 counter, " but policy.json of ", iteration, " (an interrupted save?)");
  m.arena = std::move(m2.arena);
  m.proprio_normalizer = m2.proprio_normalizer;
  m.proprio_normalizer.count =
      j.at("proprio_normalizer_count").as_number("proprio_normalizer_count");
  return iteration;
}

}  // namespace wmloco::agent
