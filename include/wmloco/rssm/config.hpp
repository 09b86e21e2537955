#pragma once
/// \file RSSM configuration. Defaults follow the paper (z of dimension 128, the world model
/// stepping every control step) and WMP / DreamerV3 where the paper is silent (deter 512, hidden
/// 512, SiLU, LayerNorm eps 1e-3, Gaussian std = 2·sigmoid(x/2) + 0.1).

#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/nn/conv.hpp>

namespace wmloco::rssm {

/// The stochastic latent's family.
enum class Latent {
  gaussian,     ///< diagonal Gaussian of `stoch` dims, reparameterised sample (the paper's z)
  categorical,  ///< `groups` one-hot categoricals of `classes` each, straight-through, unimix
};

struct Config {
  // sizes
  Index deter = 512;   ///< h_t (WMP: 512)
  Index stoch = 128;   ///< z_t dims for the Gaussian latent (the paper: 128)
  Index groups = 32;   ///< categorical latent: number of one-hot groups (WMP / DreamerV3)
  Index classes = 32;  ///< categorical latent: classes per group
  Latent latent = Latent::gaussian;
  Index hidden = 512;  ///< width of the input, prior and posterior layers (WMP: 512)
  Index embed = 0;     ///< e_t: features of the observation embedding (set by the agent)
  Index action = 12;   ///< a_t dims (G1 12-DoF legs)
  Index proprio = 0;   ///< p̂_t: features of the decoded proprioception (set by the agent)
  /// d̂_t: the depth image's geometry and the stage rule its decoder mirrors (the agent's
  /// depth encoder uses the same one)
  nn::ConvEncoderConfig depth{};
  std::vector<Index> decoder_hidden{512, 512};  ///< proprio and reward decoder MLPs
  std::vector<Index> feature_hidden{64, 64};    ///< f_t = g(h_t) MLP (WMP: [64, 64] → 32)
  Index feature = 32;                           ///< f_t dims
  double ln_eps = 1e-3;
  double min_std = 0.1;  ///< Gaussian: std = 2·sigmoid(x/2) + min_std (WMP)
  double unimix = 0.01;  ///< categorical: mixture with the uniform distribution (DreamerV3)

  /// World-model steps per policy step interval: 1 = every control step (the paper's reading);
  /// WMP uses 5, feeding the last 5 actions as the action input.
  Index interval = 1;

  // the loss  L_WM = w_p·MSE(p̂,p) + w_d·MSE(d̂,d) + w_r·MSE(r̂,r) + β·KL(q‖p)
  double proprio_scale = 1.0;
  double depth_scale = 1.0;
  double reward_scale = 1.0;  ///< the paper's reward MSE (WMP sets its reward head's scale to 0)
  double beta = 1.0;          ///< the paper's β (not given in the paper; 1 by default)
  /// KL balancing (DreamerV3 / WMP): β·KL is replaced by dyn·KL(sg(q)‖p) + rep·KL(q‖sg(p)).
  bool kl_balancing = false;
  double dyn_scale = 0.5;  ///< WMP's value
  double rep_scale = 0.1;  ///< WMP's value
  double free_nats = 0.0;  ///< per-sample floor of each KL term (WMP / DreamerV3: 1.0); 0 = off

  /// Stochastic features: Gaussian dims, or groups · classes for the categorical latent.
  Index stoch_size() const { return latent == Latent::gaussian ? stoch : groups * classes; }
  /// Statistics per sample: (mean, raw std) for the Gaussian, logits for the categorical.
  Index stats_size() const { return latent == Latent::gaussian ? 2 * stoch : groups * classes; }
  /// Random draws per sample of one posterior step: normals (Gaussian) or uniforms per group.
  Index noise_size() const { return latent == Latent::gaussian ? stoch : groups; }
  Index feat_size() const { return deter + stoch_size(); }
  Index action_input() const { return action * interval; }
  Index depth_size() const { return depth.channels * depth.height * depth.width; }
};

/// Throws `wmloco::Error` naming the first field out of range.
inline void validate(const Config& c) {
  WMLOCO_REQUIRE(c.deter > 0, "rssm.deter must be > 0, got ", c.deter);
  WMLOCO_REQUIRE(c.stoch > 0, "rssm.stoch must be > 0, got ", c.stoch);
  WMLOCO_REQUIRE(c.groups > 0 && c.classes > 1,
                 "rssm.groups must be > 0 and rssm.classes > 1, got ", c.groups, " and ",
                 c.classes);
  WMLOCO_REQUIRE(c.hidden > 0, "rssm.hidden must be > 0, got ", c.hidden);
  WMLOCO_REQUIRE(c.embed > 0, "rssm.embed must be > 0, got ", c.embed);
  WMLOCO_REQUIRE(c.action > 0, "rssm.action must be > 0, got ", c.action);
  WMLOCO_REQUIRE(c.proprio > 0, "rssm.proprio must be > 0, got ", c.proprio);
  WMLOCO_REQUIRE(c.depth.height > 0 && c.depth.width > 0 && c.depth.channels > 0,
                 "rssm.depth image size must be > 0, got ", c.depth.channels, " x ", c.depth.height,
                 " x ", c.depth.width);
  WMLOCO_REQUIRE(c.feature > 0, "rssm.feature must be > 0, got ", c.feature);
  WMLOCO_REQUIRE(c.min_std > 0, "rssm.min_std must be > 0, got ", c.min_std);
  WMLOCO_REQUIRE(c.unimix >= 0 && c.unimix < 1, "rssm.unimix must be in [0, 1), got ", c.unimix);
  WMLOCO_REQUIRE(c.interval >= 1, "rssm.interval must be >= 1, got ", c.interval);
  WMLOCO_REQUIRE(c.beta >= 0, "rssm.beta must be >= 0, got ", c.beta);
  WMLOCO_REQUIRE(c.dyn_scale >= 0 && c.rep_scale >= 0, "rssm.dyn_scale / rep_scale must be >= 0");
  WMLOCO_REQUIRE(c.free_nats >= 0, "rssm.free_nats must be >= 0, got ", c.free_nats);
  WMLOCO_REQUIRE(c.proprio_scale >= 0 && c.depth_scale >= 0 && c.reward_scale >= 0,
                 "rssm loss scales must be >= 0");
}

}  // namespace wmloco::rssm
