// A rollout of a trained policy as a video: one env of the evaluation setting (the flat protocol
// for a flat-ground policy, the Easy tier of the run's terrain otherwise), the deterministic
// policy, a follow camera at a 3/4 view. Draws the G1's links from the model's collision geoms
// (leg links, soles, pelvis and torso boxes; the fixed arms are not drawn), the terrain shaded by
// height, feet in contact in green, a knee link whose mesh touches the terrain (FCL, exact) in
// red, the depth image the policy sees as an inset (unless blind), and command and measured
// speed as text. Counts the knee links' terrain contacts by their meshes beside the stepper's
// shin capsules. Writes PNG frames, an animated PNG, and an MP4 when ffmpeg is on PATH.
//
//   rollout_view --run-dir DIR | --pretrained NAME [--seconds 10] [--fps 25] [--out DIR]
//                [--backend reference|mujoco] [--config FILE] [--set key=value ...] [--smoke]
//                (view.width / view.height: the frame size, 640 × 360)
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <type_traits>
#include <vector>

#include "common/knee_meshes.hpp"
#include "common/setup.hpp"
#include <wmloco/sensors/scene_view.hpp>

using namespace wmloco;

namespace {

constexpr const char* usage =
    "rollout_view: a rollout of a trained policy as PNG frames, an animated PNG and an MP4\n"
    "  --run-dir DIR | --pretrained NAME  --seconds S  --fps F  --out DIR\n"
    "  --backend reference|mujoco  --config FILE  --set key=value  --smoke";

// the colour of body `name`'s geoms: left leg blue, right leg orange, the rest grey
core::Rgb body_colour(const std::string& name) {
  if (name.rfind("left_", 0) == 0) return {70, 120, 200};
  if (name.rfind("right_", 0) == 0) return {225, 140, 50};
  return {150, 150, 155};
}

// the robot at env 0 of `sim` as world-frame primitives: every body's link to its parent, the
// model's collision geoms, and a head on the torso
template <class Sim>
std::vector<sensors::ScenePrimitive> robot_primitives(const sim::G1& robot, const Sim& s,
                                                      const std::array<bool, 2>& knee_strikes) {
  using Kind = sensors::ScenePrimitive::Kind;
  const auto& bodies = robot.model.bodies;
  std::vector<Index> index(bodies.size());  // model body → the sim's read-back block
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    index[i] = env::body_index(s, bodies[i].name);
    WMLOCO_REQUIRE(index[i] >= 0, "rollout_view: the simulator has no body '", bodies[i].name,
                   "' of the model");
  }
  auto pose = [&](std::size_t i) { return env::body_pose(s, 0, index[i]); };
  std::vector<sensors::ScenePrimitive> out;
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const auto p = pose(i);
    const bool foot = int(i) == robot.left_foot || int(i) == robot.right_foot;
    const bool in_contact = foot && s.contact_forces().col(0).segment(3 * index[i], 3).norm() > 1.0;
    const std::size_t knee = bodies[i].name == examples::KneeMeshes::links[0]   ? 0
                             : bodies[i].name == examples::KneeMeshes::links[1] ? 1
                                                                                 : 2;
    const bool strike = knee < 2 && knee_strikes[knee];
    const core::Rgb colour = in_contact ? core::Rgb{60, 200, 90}
                             : strike   ? core::Rgb{220, 40, 40}
                                        : body_colour(bodies[i].name);
    if (bodies[i].parent >= 0) {
      sensors::ScenePrimitive link;
      link.kind = Kind::capsule;
      link.a = pose(std::size_t(bodies[i].parent)).position;
      link.b = p.position;
      link.radius = 0.025;
      link.colour = body_colour(bodies[i].name);
      out.push_back(link);
    }
    if (foot) {  // the sole: the box around the foot's contact spheres
      Vec3<double> lo = Vec3<double>::Constant(1e9), hi = -lo;
      double radius = 0;
      for (const auto& g : robot.model.geoms)
        if (g.body == int(i) && g.type == sim::GeomType::sphere) {
          lo = lo.cwiseMin(g.pos), hi = hi.cwiseMax(g.pos), radius = std::max(radius, g.radius);
        }
      if (radius > 0) {
        sensors::ScenePrimitive sole;
        sole.kind = Kind::box;
        sole.a = p.transform(0.5 * (lo + hi));
        sole.rotation = p.rotation.toRotationMatrix();
        sole.half_size = 0.5 * (hi - lo) + Vec3<double>::Constant(radius);
        sole.colour = colour;
        out.push_back(sole);
      }
    }
    for (const auto& g : robot.model.geoms) {
      if (g.body != int(i) || (foot && g.type == sim::GeomType::sphere)) continue;
      sensors::ScenePrimitive prim;
      prim.a = p.transform(g.pos);
      prim.colour = colour;
      const Mat3<double> r = (p.rotation * g.quat).toRotationMatrix();
      if (g.type == sim::GeomType::capsule) {
        prim.kind = Kind::capsule;
        prim.b = prim.a - r.col(2) * g.half_length;
        prim.a += r.col(2) * g.half_length;
        prim.radius = g.radius;
      } else if (g.type == sim::GeomType::sphere) {
        prim.kind = Kind::sphere;
        prim.radius = g.radius;
      } else if (g.type == sim::GeomType::box) {
        prim.kind = Kind::box;
        prim.rotation = r;
        prim.half_size = g.half_size;
      } else {
        continue;
      }
      out.push_back(prim);
    }
    if (int(i) == robot.pelvis) {  // the head, above the torso box
      sensors::ScenePrimitive head;
      head.kind = Kind::sphere;
      head.a = p.transform(Vec3<double>(0.0, 0.0, 0.47));
      head.radius = 0.07;
      head.colour = {90, 90, 95};
      out.push_back(head);
    }
  }
  return out;
}

std::string fixed(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%+.2f", v);
  return buf;
}

template <class Sim>
int view(const examples::RunConfig& c, const std::string& dir, const std::string& out_dir,
         double seconds, int fps, sensors::SceneViewConfig vc, bool smoke) {
  const env::Config e = examples::deployment_config(c);
  examples::Rig<Sim> rig(c, e);
  const std::string checkpoint = dir + "/checkpoint";
  if (smoke) examples::save_fresh_checkpoint(c, rig.task.spec(), checkpoint);
  auto model = examples::run_model(c, rig.task.spec(), checkpoint);
  train::AgentPolicy<float> policy(model, 1);
  const sim::G1& robot = examples::load_robot(c.model);

  if (smoke) vc.width = 160, vc.height = 90;
  const sensors::SceneView scene(vc);
  const auto& spec = rig.task.spec();
  auto obs = env::Observations<float>::zeros(spec, 1);
  MatX<float> actions = MatX<float>::Zero(spec.action, 1);
  env::StepInfo<float> info;
  rig.task.reset_all(obs);
  policy.reset({0});

  const long steps = std::max(1L, long(std::lround(seconds / spec.control_dt)));
  const int every = std::max(1, int(std::lround(1.0 / (fps * spec.control_dt))));
  std::filesystem::create_directories(out_dir + "/frames");
  std::vector<core::Image> frames;
  Vec3<double> target = rig.sim.base_position().col(0) - Vec3<double>(0, 0, 0.15);
  double render_s = 0;
  long falls = 0;
  examples::KneeMeshes knees(rig.task.world(), rig.sim);
  std::array<bool, 2> knee_strikes{};
  long mesh_strikes = 0, capsule_strikes = 0, missed_by_capsules = 0;
  for (long k = 0; k < steps; ++k) {
    policy.act(obs, actions);
    rig.task.step(actions, obs, info);
    for (std::size_t j = 0; j < 2; ++j) {
      knee_strikes[j] = knees.mesh_touches(rig.sim, 0, j);
      const bool capsule = knees.simulator_touches(rig.sim, 0, j);
      mesh_strikes += knee_strikes[j];
      capsule_strikes += capsule;
      missed_by_capsules += knee_strikes[j] && !capsule;
    }
    if (info.terminated[0] || info.truncated[0]) {
      policy.reset({0});
      falls += info.terminated[0];
    }
    // the camera follows the base, smoothed so that the gait's sway does not shake the picture
    target +=
        0.15 * (Vec3<double>(rig.sim.base_position().col(0)) - Vec3<double>(0, 0, 0.15) - target);
    if (k % every != 0) continue;
    const auto t0 = std::chrono::steady_clock::now();
    const auto camera = sensors::look_at(target + Vec3<double>(1.6, -2.2, 0.75), target);
    core::Image frame = scene.render(rig.task.world(), camera, robot_primitives(robot, rig.sim, knee_strikes));
    const auto& cmd = rig.task.commands();
    const auto& vel = rig.sim.base_lin_vel_base();
    const auto& yaw = rig.sim.base_ang_vel_base();
    const int scale = smoke ? 1 : 2;
    train::draw_text(
        frame, 8, 8,
        "CMD VX " + fixed(cmd(0, 0)) + " VY " + fixed(cmd(1, 0)) + " YAW " + fixed(cmd(2, 0)),
        {20, 20, 20}, scale);
    train::draw_text(
        frame, 8, 8 + 8 * scale,
        "VEL VX " + fixed(vel(0, 0)) + " VY " + fixed(vel(1, 0)) + " YAW " + fixed(yaw(2, 0)),
        {20, 20, 20}, scale);
    char time[32];
    std::snprintf(time, sizeof time, "T %.1f S", double(k + 1) * spec.control_dt);
    train::draw_text(frame, 8, 8 + 16 * scale, time, {20, 20, 20}, scale);
    if (spec.depth > 0) {  // what the policy sees, top right
      const auto depth = sensors::depth_image<float>(obs.depth.col(0), int(spec.depth_width),
                                                     int(spec.depth_height));
      const core::Image inset = core::upscale(depth, smoke ? 1 : 4);
      core::blit(frame, inset, frame.width - inset.width - 8, 8);
    }
    render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    char name[64];
    std::snprintf(name, sizeof name, "/frames/frame_%04zu.png", frames.size());
    core::write_png(out_dir + name, frame);
    frames.push_back(std::move(frame));
  }
  // a frame lasts `every` control steps: every / rate seconds, exactly
  const int rate = int(std::lround(1 / spec.control_dt));
  const double shown_fps = double(rate) / every;
  core::write_bytes(out_dir + "/rollout.png",
                    core::encode_apng(frames, std::uint16_t(every), std::uint16_t(rate)));
  std::printf(
      "rollout_view: %zu frames (%.1f s at %.1f fps, %ld fall%s) rendered at %.1f "
      "frames/s\n",
      frames.size(), double(steps) * spec.control_dt, shown_fps, falls, falls == 1 ? "" : "s",
      double(frames.size()) / std::max(render_s, 1e-9));
  std::printf(
      "  knee links on the terrain (red in the frames): %ld link-steps by their meshes (FCL), "
      "%ld by the stepper's shin capsules, %ld seen only by the meshes\n",
      mesh_strikes, capsule_strikes, missed_by_capsules);
  std::cout << "  " << out_dir << "/rollout.png   animated PNG (browsers play it)\n"
            << "  " << out_dir << "/frames/       the frames\n";
  if (!smoke && std::system("command -v ffmpeg > /dev/null 2>&1") == 0) {
    const std::string cmd = "ffmpeg -loglevel error -y -framerate " + std::to_string(rate) + "/" +
                            std::to_string(every) + " -i '" + out_dir +
                            "/frames/frame_%04d.png' -pix_fmt yuv420p '" + out_dir +
                            "/rollout.mp4'";
    if (std::system(cmd.c_str()) == 0)
      std::cout << "  " << out_dir << "/rollout.mp4\n";
    else
      std::cout << "  (ffmpeg failed: no rollout.mp4)\n";
  }
  return 0;
}

int run(int argc, char** argv) {
  auto c = examples::default_config();
  auto s = examples::make_settings(c);
  double seconds = 10;
  int fps = 25;
  std::string out_dir, pretrained;
  sensors::SceneViewConfig vc;
  s.add("view.width", vc.width, "frame width [px]");
  s.add("view.height", vc.height, "frame height [px]");
  s.add("view.seconds", seconds, "length of the rollout [s]");
  s.add("view.fps", fps, "frames per second (of the 50 Hz control steps)");
  s.add("view.out", out_dir, "output directory (empty: DIR/rollout; --pretrained: rollout_<name>)");
  s.add("view.pretrained", pretrained, "a shipped policy (models/pretrained/<name>)");
  const auto source = examples::load_run_config(argc, argv, s);
  std::vector<std::string> switches;
  if (!examples::parse_command_line(argc, argv, s,
                                    {{"--run-dir", "train.run_dir"},
                                     {"--pretrained", "view.pretrained"},
                                     {"--seconds", "view.seconds"},
                                     {"--fps", "view.fps"},
                                     {"--out", "view.out"},
                                     {"--backend", "backend"}},
                                    switches, {"--smoke"}, usage))
    return 0;
  const bool smoke = examples::has(switches, "--smoke");
  WMLOCO_REQUIRE(smoke || !source.dir.empty(), "--run-dir DIR or --pretrained NAME is required");
  WMLOCO_REQUIRE(seconds > 0, "view.seconds must be > 0, got ", seconds);
  WMLOCO_REQUIRE(fps >= 1 && fps <= 50, "view.fps must be in [1, 50], got ", fps);
  examples::check_pretrained(source, c.terrain, c.backend);
  std::string dir = source.dir;
  if (smoke) {
    examples::apply_smoke_sizes(s);
    dir = examples::fresh_smoke_dir("rollout_view_" + c.backend);
    out_dir = dir + "/rollout";
    seconds = 0.4;
  }
  if (out_dir.empty())
    out_dir = source.pretrained.empty() ? dir + "/rollout" : "rollout_" + source.pretrained;
  examples::resolve_terrain(c);
  Eigen::setNbThreads(1);
  const int rc = examples::with_backend(c, [&]<class Sim>(std::type_identity<Sim>) {
    return view<Sim>(c, dir, out_dir, seconds, fps, vc, smoke);
  });
  if (smoke) std::filesystem::remove_all(dir);
  return rc;
}

}  // namespace

int main(int argc, char** argv) { return examples::guarded_main("rollout_view", argc, argv, run); }
