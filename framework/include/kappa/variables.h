#pragma once
// The unknown vector x as named blocks (docs/architecture.md, Parts, "Variables").
// A block has an element kind, a dimension, and one entry per element; its scalars are
// x[offset + element * dimension + component]. Blocks are created by the term that
// owns (initialises) them and shared with other terms by name. The block "vertex"
// (dimension 3, positions in normalised units) always exists and is block 0 at offset 0.
#include <kappa/export.h>
#include <span>
#include <string>
#include <vector>

namespace kappa {

enum class ElementKind { vertex, face, edge, halfedge, global };
KAPPA_API const char* to_string(ElementKind kind);

struct KAPPA_API VariableBlock {
  std::string name;
  ElementKind kind = ElementKind::vertex;
  int dimension = 0;
  int count = 0;       // number of elements
  int offset = 0;      // index of the first scalar in x
  std::string owner;   // the term that initialises it ("framework" for "vertex")

  int size() const { return dimension * count; }
  int index(int element, int component = 0) const { return offset + element * dimension + component; }
};

class KAPPA_API Variables {
 public:
  static constexpr int kVertexBlock = 0;

  // Adds a block; throws RecipeError if a block of that name exists.
  int add_block(std::string name, ElementKind kind, int dimension, int count, std::string owner);
  // -1 if absent.
  int find(const std::string& name) const;
  const VariableBlock& block(int id) const { return blocks_[id]; }
  const std::vector<VariableBlock>& blocks() const { return blocks_; }
  int size() const { return size_; }

  // Fixed scalars are eliminated from the linear solve: their step is zero.
  void fix(int index) { fixed_[index] = 1; }
  bool is_fixed(int index) const { return fixed_[index] != 0; }
  const std::vector<unsigned char>& fixed_mask() const { return fixed_; }

 private:
  std::vector<VariableBlock> blocks_;
  std::vector<unsigned char> fixed_;
  int size_ = 0;
};

}  // namespace kappa
