#pragma once
// Fixture for the layering check's own test: core may include nothing above it, so the check
// must reject this file.
#include <wmloco/nn/linear.hpp>
