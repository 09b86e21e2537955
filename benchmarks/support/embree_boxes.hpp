#pragma once
// Embree 3 on a set of axis-aligned boxes (12 triangles each), one thread: the ray-casting
// anchor of the terrain and depth-camera benchmarks. Casts return the hit parameter within
// [0, t_max], or +inf.
#include <limits>
#include <vector>

#include <embree3/rtcore.h>

#include <wmloco/core/geometry.hpp>

namespace wmloco::bench {

struct EmbreeBoxes {
  using S = float;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;

  S t_max;

  EmbreeBoxes(const std::vector<core::Aabb<S>>& boxes, S t_max_) : t_max(t_max_) {
    device = rtcNewDevice("threads=1");
    scene = rtcNewScene(device);
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 8 * boxes.size()));
    auto* f = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), 12 * boxes.size()));
    constexpr unsigned faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6},
                                       {0, 1, 5}, {0, 5, 4}, {2, 6, 7}, {2, 7, 3},
                                       {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      const auto& b = boxes[i];
      for (int k = 0; k < 8; ++k) {
        v[24 * i + 3 * k + 0] = k & 1 ? b.hi.x() : b.lo.x();
        v[24 * i + 3 * k + 1] = k & 2 ? b.hi.y() : b.lo.y();
        v[24 * i + 3 * k + 2] = k & 4 ? b.hi.z() : b.lo.z();
      }
      for (int t = 0; t < 12; ++t)
        for (int c = 0; c < 3; ++c) f[36 * i + 3 * t + c] = unsigned(8 * i) + faces[t][c];
    }
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene);
  }
  ~EmbreeBoxes() {
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
  }

  S cast1(const core::Ray<S>& r) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh{};
    rh.ray.org_x = r.origin.x();
    rh.ray.org_y = r.origin.y();
    rh.ray.org_z = r.origin.z();
    rh.ray.dir_x = r.direction.x();
    rh.ray.dir_y = r.direction.y();
    rh.ray.dir_z = r.direction.z();
    rh.ray.tnear = 0;
    rh.ray.tfar = t_max;
    rh.ray.mask = ~0u;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene, &ctx, &rh);
    return rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? std::numeric_limits<S>::infinity()
                                                    : rh.ray.tfar;
  }

  template <int N, class Packet>
  void cast_n(const core::Ray<S>* r, S* t,
              void (*fn)(const int*, RTCScene, RTCIntersectContext*, Packet*)) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    alignas(64) Packet p{};
    alignas(64) int valid[N];
    for (int i = 0; i < N; ++i) {
      valid[i] = -1;
      p.ray.org_x[i] = r[i].origin.x();
      p.ray.org_y[i] = r[i].origin.y();
      p.ray.org_z[i] = r[i].origin.z();
      p.ray.dir_x[i] = r[i].direction.x();
      p.ray.dir_y[i] = r[i].direction.y();
      p.ray.dir_z[i] = r[i].direction.z();
      p.ray.tnear[i] = 0;
      p.ray.tfar[i] = t_max;
      p.ray.mask[i] = ~0u;
      p.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    }
    fn(valid, scene, &ctx, &p);
    for (int i = 0; i < N; ++i)
      t[i] = p.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID ? std::numeric_limits<S>::infinity()
                                                        : p.ray.tfar[i];
  }
};

}  // namespace wmloco::bench
