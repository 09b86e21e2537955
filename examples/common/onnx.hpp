#pragma once
// A minimal ONNX writer: the protocol-buffer wire format (varints, length-delimited fields,
// fixed 32-bit floats) and just enough of onnx.proto's ModelProto / GraphProto / NodeProto /
// TensorProto / ValueInfoProto to write a float32 inference graph. Written by hand so that
// exporting a policy needs no protobuf or ONNX library; the field numbers are onnx.proto's
// (onnx 1.12, IR version 8). Checked by tools/onnx_check.py with onnx's own checker.
#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include <wmloco/core/check.hpp>

namespace wmloco::examples::onnx {

static_assert(std::endian::native == std::endian::little,
              "ONNX raw_data and protobuf fixed32 are little-endian");

/// One protocol-buffer message under construction: fields are appended in any order (a parser
/// merges repeated fields wherever they occur).
class Proto {
 public:
  Proto& varint(int field, std::uint64_t v) {
    key(field, 0);
    put(v);
    return *this;
  }
  /// An int64 field (negative values take ten bytes, as protobuf's int64 does).
  Proto& int64(int field, std::int64_t v) { return varint(field, static_cast<std::uint64_t>(v)); }
  Proto& bytes(int field, std::string_view s) {
    key(field, 2);
    put(s.size());
    out_.append(s);
    return *this;
  }
  Proto& message(int field, const Proto& m) { return bytes(field, m.out_); }
  Proto& f32(int field, float v) {
    key(field, 5);
    char b[4];
    std::memcpy(b, &v, 4);
    out_.append(b, 4);
    return *this;
  }
  const std::string& str() const { return out_; }

 private:
  void key(int field, int wire) { put(std::uint64_t(field) << 3 | std::uint64_t(wire)); }
  void put(std::uint64_t v) {
    for (; v >= 0x80; v >>= 7) out_ += static_cast<char>(v | 0x80);
    out_ += static_cast<char>(v);
  }
  std::string out_;
};

/// A node attribute: an int, a float or a list of ints.
struct Attribute {
  std::string name;
  std::variant<std::int64_t, float, std::vector<std::int64_t>> value;
};

/// Tensor element types (TensorProto.DataType).
enum class Type : std::int64_t { float32 = 1, int64 = 7 };

/// A graph under construction: nodes in topological order (the order they are added),
/// initialisers, and the typed inputs and outputs. A dimension of -1 is the symbolic "batch".
class Graph {
 public:
  /// An initialiser of `dims` (row-major, as ONNX stores tensors) holding `data`, named `name`
  /// (or a fresh name when it is empty); returns the name.
  template <class T>
  std::string constant(std::string name, const std::vector<std::int64_t>& dims,
                       const std::vector<T>& data) {
    static_assert(std::is_same_v<T, float> || std::is_same_v<T, std::int64_t>);
    if (name.empty()) name = "constant_" + std::to_string(count_++);
    std::int64_t n = 1;
    for (auto d : dims) n *= d;
    WMLOCO_CHECK_SIZE(static_cast<std::int64_t>(data.size()), n, "onnx constant " + name);
    Proto t;
    for (auto d : dims) t.int64(1, d);
    t.varint(2, std::uint64_t(std::is_same_v<T, float> ? Type::float32 : Type::int64));
    t.bytes(8, name);
    t.bytes(9,
            std::string_view(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(T)));
    body_.message(5, t);
    return name;
  }

  /// A node of `op` on `inputs`; returns its output's name (`out`, or a fresh one).
  std::string node(const std::string& op, const std::vector<std::string>& inputs,
                   const std::vector<Attribute>& attributes = {}, std::string out = "") {
    if (out.empty()) out = op + "_" + std::to_string(count_++);
    Proto n;
    for (const auto& i : inputs) n.bytes(1, i);
    n.bytes(2, out).bytes(3, out).bytes(4, op);
    for (const auto& a : attributes) n.message(5, attribute(a));
    body_.message(1, n);
    return out;
  }

  void input(const std::string& name, const std::vector<std::int64_t>& dims) {
    body_.message(11, value_info(name, dims));
  }
  void output(const std::string& name, const std::vector<std::int64_t>& dims) {
    body_.message(12, value_info(name, dims));
  }

  /// The ModelProto (IR 8, the default domain at `opset`) with `metadata` as metadata_props.
  std::string model(const std::string& name, std::int64_t opset,
                    const std::vector<std::pair<std::string, std::string>>& metadata) const {
    Proto graph = body_;
    graph.bytes(2, name);
    Proto m;
    m.int64(1, 8);
    m.message(8, Proto().bytes(1, "").int64(2, opset));
    m.bytes(2, "wmloco");
    m.message(7, graph);
    for (const auto& [k, v] : metadata) m.message(14, Proto().bytes(1, k).bytes(2, v));
    return m.str();
  }

 private:
  static Proto attribute(const Attribute& a) {
    Proto p;
    p.bytes(1, a.name);
    if (const auto* i = std::get_if<std::int64_t>(&a.value)) {
      p.varint(20, 2).int64(3, *i);  // AttributeType INT
    } else if (const auto* f = std::get_if<float>(&a.value)) {
      p.varint(20, 1).f32(2, *f);  // FLOAT
    } else {
      p.varint(20, 7);  // INTS
      for (auto v : std::get<std::vector<std::int64_t>>(a.value)) p.int64(8, v);
    }
    return p;
  }
  static Proto value_info(const std::string& name, const std::vector<std::int64_t>& dims) {
    Proto shape;
    for (auto d : dims) shape.message(1, d < 0 ? Proto().bytes(2, "batch") : Proto().int64(1, d));
    Proto tensor;
    tensor.varint(1, std::uint64_t(Type::float32)).message(2, shape);
    return Proto().bytes(1, name).message(2, Proto().message(1, tensor));
  }

  Proto body_;     // the GraphProto's repeated fields, in the order they were added
  int count_ = 0;  // for fresh names
};

}  // namespace wmloco::examples::onnx
