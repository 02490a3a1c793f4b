#include <kappa/error.h>
#include <kappa/term.h>
#include <kappa/variables.h>

namespace kappa {

const char* to_string(ElementKind kind) {
  switch (kind) {
    case ElementKind::vertex: return "vertex";
    case ElementKind::face: return "face";
    case ElementKind::edge: return "edge";
    case ElementKind::halfedge: return "halfedge";
    case ElementKind::global: return "global";
  }
  return "?";
}

const char* to_string(RowClass c) {
  switch (c) {
    case RowClass::hard: return "hard";
    case RowClass::fairness: return "fairness";
    case RowClass::target: return "target";
    case RowClass::damping: return "damping";
  }
  return "?";
}

int Variables::add_block(std::string name, ElementKind kind, int dimension, int count,
                         std::string owner) {
  if (find(name) >= 0)
    throw RecipeError("variable block '" + name + "' is created twice (by '" +
                      blocks_[find(name)].owner + "' and by '" + owner + "')");
  if (dimension <= 0 || count < 0)
    throw RecipeError("variable block '" + name + "' has an invalid size");
  VariableBlock b;
  b.name = std::move(name);
  b.kind = kind;
  b.dimension = dimension;
  b.count = count;
  b.offset = size_;
  b.owner = std::move(owner);
  const long long end = static_cast<long long>(size_) + static_cast<long long>(b.size());
  if (end > 2000000000LL) throw RecipeError("too many unknowns (more than 2e9)");
  size_ = static_cast<int>(end);
  fixed_.resize(size_, 0);
  blocks_.push_back(std::move(b));
  return static_cast<int>(blocks_.size()) - 1;
}

int Variables::find(const std::string& name) const {
  for (size_t i = 0; i < blocks_.size(); ++i)
    if (blocks_[i].name == name) return static_cast<int>(i);
  return -1;
}

}  // namespace kappa
