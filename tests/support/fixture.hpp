#pragma once
// Reader of the reference fixtures that tools/torch_reference/*.py write with PyTorch:
//   tensor <name> <rows> <cols>
//   <rows·cols values, column-major, whitespace-separated>
// Lines starting with '#' are comments. Vectors are written as <n> × 1.
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>

#include <wmloco/core/eigen.hpp>

namespace wmloco::test {

using Fixture = std::map<std::string, MatX<double>>;

inline Fixture load_fixture(const std::string& relative_path) {
  const std::string path = std::string(WMLOCO_SOURCE_DIR) + "/" + relative_path;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open fixture " + path);
  Fixture out;
  std::string word;
  while (in >> word) {
    if (word[0] == '#') {
      std::getline(in, word);
      continue;
    }
    if (word != "tensor") throw std::runtime_error(path + ": expected 'tensor', got " + word);
    std::string name;
    Index rows = 0, cols = 0;
    in >> name >> rows >> cols;
    MatX<double> m(rows, cols);
    for (Index i = 0; i < m.size(); ++i)
      if (!(in >> m.data()[i])) throw std::runtime_error(path + ": truncated tensor " + name);
    out[name] = m;
  }
  return out;
}

inline const MatX<double>& get(const Fixture& f, const std::string& name) {
  const auto it = f.find(name);
  if (it == f.end()) throw std::runtime_error("fixture has no tensor " + name);
  return it->second;
}

}  // namespace wmloco::test
