// The lines of a text one at a time, from a string or from a file, which is never held
// whole: what every text reader parses (recording CSVs, CSV tables, SGL XYZ), a chunk at
// a time.
#pragma once

#include <cstddef>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <string>
#include <string_view>

#include "model/common.hpp"

namespace gradcomp {

// The text without its leading and trailing blanks (spaces and tabs).
inline std::string_view TrimBlanks(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

class LineReader {
 public:
  // strip_bom: a UTF-8 byte-order mark before the first line is not part of it.
  LineReader(std::string_view text, bool strip_bom) : text_(text), bom_(strip_bom) {}
  // A range of whole lines inside a file, whose first line is line_no_before + 1.
  LineReader(std::string_view lines, std::size_t line_no_before) : text_(lines), no_(line_no_before) {}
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
      const char* start = text_.data() + pos_;
      const void* nl = std::memchr(start, '\n', text_.size() - pos_);
      const std::size_t len =
          nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - start) : text_.size() - pos_;
      line = std::string_view(start, len);
      pos_ += len + 1;
    }
    if (no_++ == 0 && bom_ && line.size() >= 3 && std::memcmp(line.data(), "\xEF\xBB\xBF", 3) == 0)
      line.remove_prefix(3);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return true;
  }
  // The 1-based number of the line Next gave last (0 before the first).
  std::size_t line_no() const { return no_; }
  // Text only: what follows the line Next gave last.
  std::string_view rest() const { return pos_ >= text_.size() ? std::string_view() : text_.substr(pos_); }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::ifstream in_;
  bool file_ = false, bom_ = false;
  std::string buf_;
  std::size_t no_ = 0;
};

}  // namespace gradcomp
