// A downstream program built against the installed package (see CMakeLists.txt beside it).
#include <iostream>

#include <wmloco/wmloco.hpp>

int main() {
  wmloco::core::Rng rng(2026);
  const wmloco::core::Aabb<double> box{{1, -1, 0}, {2, 1, 1}};
  const auto hit = box.intersect({{0, 0, 0.5}, {1, 0, 0}});
  std::cout << "wmloco consumer: ray hit at t = " << hit.value_or(-1.0)
            << ", first draw = " << rng.uniform() << "\n";
  return hit ? 0 : 1;
}
