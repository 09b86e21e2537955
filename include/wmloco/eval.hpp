#pragma once
/// \file The eval module: the paper's evaluation protocol (≥ 50 episodes, 45 s, success / fall /
/// stuck / illegal foothold), stair gait metrics, Wilson intervals and the report tables beside
/// the paper's numbers.
#include <wmloco/eval/episode.hpp>
#include <wmloco/eval/paper.hpp>
#include <wmloco/eval/protocol.hpp>
#include <wmloco/eval/report.hpp>
#include <wmloco/eval/runner.hpp>
#include <wmloco/eval/wilson.hpp>
