#pragma once
/// \file The autodiff module: the reverse-mode tape and its ops.
#include <wmloco/autodiff/conv.hpp>
#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/autodiff/finite_diff.hpp>
#include <wmloco/autodiff/linalg.hpp>
#include <wmloco/autodiff/losses.hpp>
#include <wmloco/autodiff/norm.hpp>
#include <wmloco/autodiff/reduce.hpp>
#include <wmloco/autodiff/shape.hpp>
#include <wmloco/autodiff/softmax.hpp>
#include <wmloco/autodiff/tape.hpp>
