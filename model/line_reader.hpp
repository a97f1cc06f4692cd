// The lines of a text one at a time, from a string or from a file, which is never held
// whole: what the flight-data text readers (CSV tables, SGL XYZ) parse a chunk at a time.
#pragma once

#include <cstddef>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <string>
#include <string_view>

#include "model/common.hpp"

namespace gradcomp {

class LineReader {
 public:
  // strip_bom: a UTF-8 byte-order mark before the first line is not part of it.
  LineReader(std::string_view text, bool strip_bom) : text_(text), bom_(strip_bom) {}
  // InputError "{path}: cannot open" when the file cannot be read.
  LineReader(const std::string& path, bool strip_bom) : in_(path, std::ios::binary), file_(true), bom_(strip_bom) {
    if (!in_) throw InputError(fmt::format("{}: cannot open", path));
  }

  // The next line without its '\n' (and one trailing '\r'); false at the end. The view
  // lasts until the next call.
  bool Next(std::string_view& line) {
    if (file_) {
      if (!std::getline(in_, buf_)) return false;
      line = buf_;
    } else {
      if (pos_ >= text_.size()) return false;
      std::size_t nl = text_.find('\n', pos_);
      if (nl == std::string_view::npos) nl = text_.size();
      line = text_.substr(pos_, nl - pos_);
      pos_ = nl + 1;
    }
    if (no_++ == 0 && bom_ && line.size() >= 3 && std::memcmp(line.data(), "\xEF\xBB\xBF", 3) == 0)
      line.remove_prefix(3);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return true;
  }
  // The 1-based number of the line Next gave last (0 before the first).
  std::size_t line_no() const { return no_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::ifstream in_;
  bool file_ = false, bom_ = false;
  std::string buf_;
  std::size_t no_ = 0;
};

}  // namespace gradcomp
