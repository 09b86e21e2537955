#pragma once
/// \file Checks and the error type.
///
/// Two kinds of check, for two kinds of mistake:
/// - `WMLOCO_REQUIRE` validates what comes in at an API boundary (a config field, a file, a
///   user-supplied shape). It is always on and throws `wmloco::Error` with a message that names
///   the field and the value.
/// - `WMLOCO_CHECK` / `WMLOCO_CHECK_SIZE` guard internal contracts on hot paths. They are on when
///   `WMLOCO_ENABLE_CHECKS` is defined (tests, Debug builds, our examples) and compile to nothing
///   otherwise, so Release inference pays nothing for them.

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace wmloco {

/// Bad configuration or input: thrown at API boundaries, never from inside a hot loop.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A violated internal contract (a shape that does not match, an index out of range), raised by
/// `WMLOCO_CHECK` when checks are enabled.
class CheckError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

namespace core::detail {

template <class... Parts>
std::string concat(Parts&&... parts) {
  std::ostringstream out;
  (out << ... << std::forward<Parts>(parts));
  return out.str();
}

template <class E, class... Parts>
[[noreturn]] void fail(const char* where, Parts&&... parts) {
  throw E(concat(std::forward<Parts>(parts)..., " [", where, "]"));
}

}  // namespace core::detail
}  // namespace wmloco

#define WMLOCO_STRINGIFY_DETAIL(x) #x
#define WMLOCO_STRINGIFY(x) WMLOCO_STRINGIFY_DETAIL(x)
#define WMLOCO_WHERE __FILE__ ":" WMLOCO_STRINGIFY(__LINE__)

/// Always-on validation of user input: `WMLOCO_REQUIRE(cfg.envs > 0, "envs must be > 0, got ",
/// cfg.envs)` throws `wmloco::Error` with the concatenated message.
#define WMLOCO_REQUIRE(cond, ...)                                                  \
  do {                                                                             \
    if (!(cond)) ::wmloco::core::detail::fail<::wmloco::Error>(WMLOCO_WHERE, __VA_ARGS__); \
  } while (false)

#ifdef WMLOCO_ENABLE_CHECKS
/// Internal contract check (free in Release): throws `wmloco::CheckError` naming the condition.
#define WMLOCO_CHECK(cond, ...)                                                            \
  do {                                                                                     \
    if (!(cond))                                                                           \
      ::wmloco::core::detail::fail<::wmloco::CheckError>(WMLOCO_WHERE, "check failed: ",   \
                                                         #cond, ": ", __VA_ARGS__);        \
  } while (false)
/// Size check naming the argument, the expected and the actual value.
#define WMLOCO_CHECK_SIZE(actual, expected, what)                                          \
  do {                                                                                     \
    if ((actual) != (expected))                                                            \
      ::wmloco::core::detail::fail<::wmloco::CheckError>(                                  \
          WMLOCO_WHERE, "size mismatch for ", what, ": expected ", (expected), ", got ",   \
          (actual));                                                                       \
  } while (false)
#else
#define WMLOCO_CHECK(cond, ...) \
  do {                          \
  } while (false)
#define WMLOCO_CHECK_SIZE(actual, expected, what) \
  do {                                            \
  } while (false)
#endif
