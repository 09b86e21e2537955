#pragma once
/// \file The sensors module: the depth camera, foot volume points and their zone queries, the
/// frame history (proprioception, sensor delay), and pictures of what the sensors see.
#include <wmloco/sensors/depth_camera.hpp>
#include <wmloco/sensors/foot_points.hpp>
#include <wmloco/sensors/foot_zones.hpp>
#include <wmloco/sensors/history.hpp>
#include <wmloco/sensors/views.hpp>
