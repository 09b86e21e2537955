#pragma once
/// \file The two methods of the paper's matched comparison, one enum for everything that names
/// them: the agent builds its architecture from it, and eval keys its records, tables and the
/// paper's numbers by it. It lives in agent, the lowest module that needs it; this header
/// includes nothing, so eval takes it alone (the layering table allows eval `agent/method` and
/// no other agent header) without depending on the learning stack.

namespace wmloco::agent {

enum class Method { wmloco, ppo };

/// The method as settings and logs spell it ("wmloco", "ppo"); eval's `label_of` is the
/// paper's spelling ("WM-LOCO", "PPO").
inline const char* name_of(Method m) { return m == Method::wmloco ? "wmloco" : "ppo"; }

}  // namespace wmloco::agent
