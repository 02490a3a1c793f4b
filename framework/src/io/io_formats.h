#pragma once
// Private to libkappa: the per-format readers and writers behind mesh_io.h, and the
// small text/binary cursors they share. Every reader gets the file's bytes and its
// path (for messages) and returns an unvalidated polygon soup.
#include <kappa/error.h>
#include <kappa/fields.h>
#include <kappa/mesh.h>

#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

namespace kappa::detail {

PolygonSoup read_obj(const std::string& path, const std::string& bytes);
PolygonSoup read_off(const std::string& path, const std::string& bytes);
PolygonSoup read_ply(const std::string& path, const std::string& bytes, Fields* fields);

std::string obj_text(const Mesh& mesh, const std::vector<Vec3>& positions);
std::string off_text(const Mesh& mesh, const std::vector<Vec3>& positions);
// Binary little-endian PLY: float64 x y z and every vertex field, faces as a list of
// int (count uchar when every face has at most 255 vertices), float64 face fields.
std::string ply_bytes(const std::string& path, const Mesh& mesh,
                      const std::vector<Vec3>& positions, const Fields& fields);

// Whitespace-separated tokens of a text, with 1-based line numbers; '#' starts a
// comment to the end of the line when `comments` is set. CR counts as whitespace.
class TextCursor {
 public:
  TextCursor(std::string_view text, size_t pos, int line, bool comments)
      : s_(text), pos_(pos), line_(line), comments_(comments) {}

  // The next token, or false at the end of the text. line() is then the token's line.
  bool next(std::string_view& token) {
    skip_space();
    if (pos_ >= s_.size()) return false;
    const size_t b = pos_;
    while (pos_ < s_.size() && !is_space(s_[pos_]) && !(comments_ && s_[pos_] == '#')) ++pos_;
    token = s_.substr(b, pos_ - b);
    token_line_ = line_;
    return true;
  }
  // True if another token follows on the line of the last token.
  bool more_on_line() {
    size_t p = pos_;
    while (p < s_.size() && s_[p] != '\n' && is_space(s_[p])) ++p;
    return p < s_.size() && s_[p] != '\n' && !(comments_ && s_[p] == '#');
  }
  // Skips what remains of the line of the last token (including its newline).
  void skip_line() {
    while (pos_ < s_.size() && s_[pos_] != '\n') ++pos_;
    if (pos_ < s_.size()) {
      ++pos_;
      ++line_;
    }
  }
  int line() const { return token_line_; }
  int current_line() const { return line_; }
  size_t position() const { return pos_; }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }
  void skip_space() {
    while (pos_ < s_.size()) {
      const char c = s_[pos_];
      if (c == '\n') {
        ++line_;
        ++pos_;
      } else if (is_space(c)) {
        ++pos_;
      } else if (comments_ && c == '#') {
        while (pos_ < s_.size() && s_[pos_] != '\n') ++pos_;
      } else {
        break;
      }
    }
  }
  std::string_view s_;
  size_t pos_;
  int line_, token_line_ = 0;
  bool comments_;
};

// Parses a whole token as a number (a leading '+' allowed; "nan"/"inf" accepted).
inline bool parse_double(std::string_view t, double& out) {
  if (!t.empty() && t[0] == '+') t.remove_prefix(1);
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}
inline bool parse_int(std::string_view t, long long& out) {
  if (!t.empty() && t[0] == '+') t.remove_prefix(1);
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

// Reads fixed-size values of either byte order from a byte string.
class BinaryCursor {
 public:
  BinaryCursor(std::string_view bytes, size_t pos, bool big_endian)
      : s_(bytes), pos_(pos), big_(big_endian) {}
  size_t remaining() const { return s_.size() - pos_; }
  size_t position() const { return pos_; }
  // False (and nothing read) if fewer than `n` bytes remain.
  bool read(void* out, size_t n) {
    if (remaining() < n) return false;
    std::memcpy(out, s_.data() + pos_, n);
    const bool swap = big_ != (std::endian::native == std::endian::big);
    if (swap) {
      auto* b = static_cast<unsigned char*>(out);
      for (size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
    }
    pos_ += n;
    return true;
  }
  template <class T>
  bool get(T& v) { return read(&v, sizeof(T)); }
  bool skip(size_t n) {
    if (remaining() < n) return false;
    pos_ += n;
    return true;
  }

 private:
  std::string_view s_;
  size_t pos_;
  bool big_;
};

inline std::string quoted(std::string_view t) {
  constexpr size_t kMax = 40;
  std::string s(1, '\'');
  s.append(t.substr(0, kMax));
  s.append(t.size() > kMax ? "...'" : "'");
  return s;
}

}  // namespace kappa::detail
