// Structural check of a Level 5 MAT file, written from MathWorks' "MAT-File Format"
// (Level 5 MAT-files: header, data elements, miMATRIX and miCOMPRESSED). The parser reads
// through a ByteSource: tags and small headers are read, data payloads skipped, so a
// variable is never held in memory, whether it comes from the file or from a zlib stream.
#include "model/io/mat_v5_check.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "model/common.hpp"

namespace gradcomp {

namespace {

// Data types of a data element's tag (MAT-File Format, Table "MAT-File Data Types").
constexpr std::uint32_t kMiInt8 = 1, kMiUint8 = 2, kMiInt16 = 3, kMiUint16 = 4, kMiInt32 = 5, kMiUint32 = 6,
                        kMiSingle = 7, kMiDouble = 9, kMiInt64 = 12, kMiUint64 = 13, kMiMatrix = 14, kMiCompressed = 15,
                        kMiUtf8 = 16, kMiUtf16 = 17, kMiUtf32 = 18;
// Array classes in the low byte of the array flags (Table "MATLAB Array Types and Classes").
constexpr std::uint32_t kMxCell = 1, kMxStruct = 2, kMxChar = 4, kMxDouble = 6, kMxUint64 = 15;
constexpr std::uint32_t kComplexFlag = 0x0800;  // bit of the first array-flags word

constexpr std::uint64_t kHeaderBytes = 128;  // 116 text, 8 subsystem offset, 2 version, 2 "IM"
constexpr std::uint64_t kTagBytes = 8;
constexpr std::size_t kZlibBufferBytes = 64 * 1024;      // each of the inflater's in and out buffers
constexpr int kMaxDepth = 64;                            // struct fields and cells nested deeper: error
constexpr std::uint64_t kMaxFieldNameBytes = 64 * 1024;  // field names kept for messages up to this

// A structural fault, described without the file and variable (added where it is caught).
struct Fault : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::uint64_t Pad8(std::uint64_t n) { return (n + 7) / 8 * 8; }  // elements end on 64-bit boundaries

// a * b, or a Fault naming `what` when it does not fit in 64 bits.
std::uint64_t MulChecked(std::uint64_t a, std::uint64_t b, const std::string& what) {
  if (b != 0 && a > UINT64_MAX / b) throw Fault(what + " overflow 64 bits");
  return a * b;
}

// Bytes per value of a data type used for array data; 0 for a type that is not.
std::uint64_t StoredTypeBytes(std::uint32_t type) {
  switch (type) {
    case kMiInt8:
    case kMiUint8:
    case kMiUtf8: return 1;
    case kMiInt16:
    case kMiUint16:
    case kMiUtf16: return 2;
    case kMiInt32:
    case kMiUint32:
    case kMiSingle:
    case kMiUtf32: return 4;
    case kMiDouble:
    case kMiInt64:
    case kMiUint64: return 8;
    default: return 0;
  }
}

// Bytes in order: read, or skipped over. Both return fewer than asked only where the data end;
// Ended() then throws the Fault saying why.
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  virtual std::size_t Read(unsigned char* out, std::size_t n) = 0;
  virtual std::uint64_t Skip(std::uint64_t n) = 0;
  // `at`: bytes delivered so far; `needed_end`: how many the element being read needs.
  [[noreturn]] virtual void Ended(std::uint64_t at, std::uint64_t needed_end) const = 0;
  // True when no byte follows and the data ended as they should (a zlib stream's end).
  virtual bool EndsCleanlyHere() { return false; }
};

// A file's bytes from `offset` up to its size, through pread.
class FileSource final : public ByteSource {
 public:
  FileSource(int fd, std::uint64_t offset, std::uint64_t file_bytes) : fd_(fd), pos_(offset), end_(file_bytes) {}
  std::size_t Read(unsigned char* out, std::size_t n) override {
    n = static_cast<std::size_t>(std::min<std::uint64_t>(n, end_ - pos_));
    for (std::size_t done = 0; done < n;) {
      const ssize_t got = ::pread(fd_, out + done, n - done, static_cast<off_t>(pos_));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0)
        throw Fault(fmt::format("cannot read at byte {}: {}", pos_, got < 0 ? std::strerror(errno) : "file shrank"));
      done += static_cast<std::size_t>(got);
      pos_ += static_cast<std::uint64_t>(got);
    }
    return n;
  }
  std::uint64_t Skip(std::uint64_t n) override {
    n = std::min(n, end_ - pos_);
    pos_ += n;
    return n;
  }
  void Ended(std::uint64_t at, std::uint64_t needed_end) const override {
    throw Fault(fmt::format("the file ends at byte {}, inside an element that runs to byte {}", at, needed_end));
  }

 private:
  int fd_;
  std::uint64_t pos_, end_;
};

// The inflated bytes of the zlib stream in `length` bytes of a file from `offset` (an
// miCOMPRESSED element's data), through fixed-size buffers; Skip inflates and discards.
class InflateSource final : public ByteSource {
 public:
  InflateSource(int fd, std::uint64_t offset, std::uint64_t length)
      : file_(fd, offset, offset + length), in_left_(length) {
    if (inflateInit(&z_) != Z_OK) throw Fault("cannot start zlib");
  }
  ~InflateSource() override { inflateEnd(&z_); }
  InflateSource(const InflateSource&) = delete;
  InflateSource& operator=(const InflateSource&) = delete;

  std::size_t Read(unsigned char* out, std::size_t n) override { return static_cast<std::size_t>(Take(out, n)); }
  std::uint64_t Skip(std::uint64_t n) override { return Take(nullptr, n); }
  void Ended(std::uint64_t at, std::uint64_t needed_end) const override {
    if (stream_end_) throw Fault(fmt::format("compressed data ends after {} of {} bytes", at, needed_end));
    throw Fault(
        fmt::format("compressed data runs past its element: the zlib stream is unfinished after {} "
                    "inflated bytes, at the element's end",
                    at));
  }
  bool stream_end() const { return stream_end_; }  // the stream ended and its adler32 matched
  bool EndsCleanlyHere() override {
    if (out_begin_ == out_end_) Refill();
    return out_begin_ == out_end_ && stream_end_;
  }

 private:
  // Copies (out != nullptr) or discards up to n inflated bytes.
  std::uint64_t Take(unsigned char* out, std::uint64_t n) {
    std::uint64_t done = 0;
    while (done < n) {
      if (out_begin_ == out_end_ && !Refill()) break;
      const std::size_t k = static_cast<std::size_t>(std::min<std::uint64_t>(n - done, out_end_ - out_begin_));
      if (out) std::memcpy(out + done, out_.data() + out_begin_, k);
      out_begin_ += k;
      done += k;
    }
    return done;
  }
  // Inflates the next output into out_; false when no more can come.
  bool Refill() {
    out_begin_ = out_end_ = 0;
    while (!stream_end_) {
      if (z_.avail_in == 0 && in_left_ > 0) {
        const std::size_t want = static_cast<std::size_t>(std::min<std::uint64_t>(in_left_, in_.size()));
        if (file_.Read(in_.data(), want) != want) throw Fault("the file ended inside compressed data");
        in_left_ -= want;
        z_.next_in = in_.data();
        z_.avail_in = static_cast<uInt>(want);
      }
      z_.next_out = out_.data();
      z_.avail_out = static_cast<uInt>(out_.size());
      const int rc = inflate(&z_, Z_NO_FLUSH);
      out_end_ = out_.size() - z_.avail_out;
      if (rc == Z_STREAM_END)
        stream_end_ = true;
      else if (rc == Z_DATA_ERROR || rc == Z_NEED_DICT || rc == Z_STREAM_ERROR)
        throw Fault(fmt::format("compressed data is damaged (zlib: {})", z_.msg ? z_.msg : "invalid stream"));
      else if (rc == Z_MEM_ERROR)
        throw Fault("out of memory inflating compressed data");
      else if (rc == Z_BUF_ERROR && z_.avail_in == 0 && in_left_ == 0)
        return false;  // input used up
      if (out_end_ > 0) return true;
    }
    return false;
  }

  FileSource file_;
  std::uint64_t in_left_;  // compressed bytes not yet read from the file
  z_stream z_{};
  std::vector<unsigned char> in_ = std::vector<unsigned char>(kZlibBufferBytes);
  std::vector<unsigned char> out_ = std::vector<unsigned char>(kZlibBufferBytes);
  std::size_t out_begin_ = 0, out_end_ = 0;
  bool stream_end_ = false;
};

// A data element's tag: 8 bytes (uint32 type, uint32 byte count), or the small data element
// format, where the upper 16 bits of the first word are the count (<= 4), the lower 16 the
// type, and the data are the tag's other 4 bytes.
struct Tag {
  std::uint32_t type = 0;
  std::uint32_t nbytes = 0;
  bool small = false;
  std::array<unsigned char, 4> small_data{};
  std::uint64_t Body() const { return small ? 0 : Pad8(nbytes); }  // bytes after the tag, padding included
};

// What the first three sub-elements of an miMATRIX say: array flags, dimensions, name.
struct ArrayHeader {
  std::uint32_t array_class = 0;
  bool complex = false;
  std::uint64_t elements = 1;      // product of the dimensions
  bool elements_overflow = false;  // ... beyond 64 bits (reported once the name is known)
  std::string dims_text;           // "50x1"
  std::string name;
};

class Parser {
 public:
  // `big_endian`: the file's byte order ("MI" indicator); `start`: position of the source's
  // first byte, for messages; `inflated`: positions count inflated bytes, not file bytes.
  Parser(ByteSource& src, bool big_endian, std::uint64_t start, bool inflated)
      : src_(src), big_endian_(big_endian), pos_(start), inflated_(inflated) {}

  std::uint64_t pos() const { return pos_; }
  std::string At(std::uint64_t p) const { return fmt::format("{}byte {}", inflated_ ? "inflated " : "", p); }

  std::uint32_t U32(const unsigned char* b) const {
    return big_endian_ ? (std::uint32_t{b[0]} << 24 | std::uint32_t{b[1]} << 16 | std::uint32_t{b[2]} << 8 | b[3])
                       : (std::uint32_t{b[3]} << 24 | std::uint32_t{b[2]} << 16 | std::uint32_t{b[1]} << 8 | b[0]);
  }

  // Exactly n bytes, the source's Fault otherwise (`needed_end`: where the element ends).
  void Get(unsigned char* out, std::size_t n, std::uint64_t needed_end) {
    const std::size_t got = src_.Read(out, n);
    pos_ += got;
    if (got < n) src_.Ended(pos_, needed_end);
  }
  void Pass(std::uint64_t n, std::uint64_t needed_end) {
    const std::uint64_t got = src_.Skip(n);
    pos_ += got;
    if (got < n) src_.Ended(pos_, needed_end);
  }

  Tag ReadTag(std::uint64_t needed_end) {
    unsigned char b[kTagBytes];
    Get(b, sizeof b, needed_end);
    Tag t;
    const std::uint32_t w0 = U32(b);
    if (w0 >> 16 != 0) {
      t.small = true;
      t.type = w0 & 0xFFFF;
      t.nbytes = w0 >> 16;
      if (t.nbytes > 4)
        Fail(fmt::format("small data element at {} declares {} bytes (at most 4 fit)", At(pos_ - 8), t.nbytes));
      std::memcpy(t.small_data.data(), b + 4, 4);
    } else {
      t.type = w0;
      t.nbytes = U32(b + 4);
    }
    return t;
  }

  // Contents of an miMATRIX element of `nbytes` (its tag already read), checked recursively.
  void Matrix(std::uint64_t nbytes, int depth, std::string* top_name) {
    if (depth > kMaxDepth) Fail(fmt::format("arrays nested more than {} deep", kMaxDepth));
    if (nbytes == 0) return;  // an empty array, e.g. a struct field never set
    const std::uint64_t end = pos_ + nbytes;
    std::uint64_t left = nbytes;
    const ArrayHeader h = Header(left, end);
    if (top_name) *top_name = h.name;
    if (h.elements_overflow) Fail(fmt::format("dimensions {} overflow 64 bits", h.dims_text));
    if (h.array_class == kMxChar || (h.array_class >= kMxDouble && h.array_class <= kMxUint64)) {
      // Numeric and char data: at least one byte per element, then exact part sizes.
      if (h.elements > left)
        Fail(fmt::format("dimensions {} need at least {} bytes of data, the element holds {}", h.dims_text, h.elements,
                         left));
      NumericPart("real part", h, left, end);
      if (h.complex) NumericPart("imaginary part", h, left, end);
    } else if (h.array_class == kMxStruct) {
      Struct(h, left, end, depth);
    } else if (h.array_class == kMxCell) {
      const std::uint64_t cells = h.elements;
      if (cells > left / kTagBytes)
        Fail(fmt::format("{} cell array needs at least {} bytes for its {} cells, the element holds {}", h.dims_text,
                         MulChecked(cells, kTagBytes, "cell bytes"), cells, left));
      for (std::uint64_t i = 0; i < cells; ++i) {
        trail_.push_back(fmt::format("cell {}", i + 1));
        Child(left, end, depth);
        trail_.pop_back();
      }
    }
    // Sparse, object and other classes, and anything after the parts above: every
    // sub-element has to fit in the array element. One exception: matio (1.5.23 here)
    // writes a compressed char array with a byte count 8 or more larger than its contents
    // (a 1x5 string stored as miUINT8 declares 72 bytes, holds 64), and any struct or cell
    // holding it larger by as much; it reads them back by their sub-elements. So where a
    // zlib stream ends cleanly (adler32 checked) after every part an array's class needs,
    // the array and those around it end there.
    while (left > 0) {
      if (src_.EndsCleanlyHere()) return;
      Pass(SubTag(left, end, "sub-element").Body(), end);
    }
  }

  ArrayHeader Header(std::uint64_t& left, std::uint64_t end) {
    ArrayHeader h;
    // Array flags: miUINT32, 8 bytes; class in the low byte of the first word.
    const Tag flags = SubTag(left, end, "array flags");
    if (flags.type != kMiUint32 || flags.nbytes != 8 || flags.small)
      Fail(fmt::format("array flags are type {} of {} bytes, not miUINT32 of 8", flags.type, flags.nbytes));
    unsigned char fb[8];
    Get(fb, 8, end);
    h.array_class = U32(fb) & 0xFF;
    h.complex = (U32(fb) & kComplexFlag) != 0;
    // Dimensions: miINT32, at least two, each >= 0. Read in chunks, never held whole.
    const Tag dims = SubTag(left, end, "dimensions");
    if (dims.type != kMiInt32 || dims.nbytes % 4 != 0 || dims.nbytes < 8)
      Fail(fmt::format("dimensions are type {} of {} bytes, not at least two miINT32", dims.type, dims.nbytes));
    for (std::uint32_t k = 0; k < dims.nbytes / 4; ++k) {
      unsigned char db[4];
      Get(db, 4, end);
      const auto d = static_cast<std::int32_t>(U32(db));
      if (d < 0) Fail(fmt::format("dimension {} is negative ({})", k + 1, d));
      if (k < 8) h.dims_text += fmt::format("{}{}", k ? "x" : "", d);
      if (k == 8) h.dims_text += "x...";
      const auto dim = static_cast<std::uint64_t>(d);
      if (dim != 0 && h.elements > UINT64_MAX / dim)
        h.elements_overflow = true;
      else
        h.elements *= dim;
    }
    Pass(dims.Body() - dims.nbytes, end);
    // Name: miINT8, often in the small format. Names longer than 63 characters are cut.
    const Tag name = SubTag(left, end, "array name");
    if (name.type != kMiInt8) Fail(fmt::format("array name is type {}, not miINT8", name.type));
    h.name = ReadText(name, 63, end);
    return h;
  }

 private:
  // Throws a Fault prefixed by where in the nesting of structs and cells it happened.
  [[noreturn]] void Fail(const std::string& what) const {
    std::string where;
    for (const std::string& s : trail_) where += s + ": ";
    throw Fault(where + what);
  }

  // The next sub-element's tag inside a parent with `left` bytes; checks that it fits (with
  // its padding) and takes its bytes off `left`.
  Tag SubTag(std::uint64_t& left, std::uint64_t end, const char* what) {
    if (left < kTagBytes)
      Fail(fmt::format("{} at {}: only {} bytes left in the array element for an 8-byte tag", what, At(pos_), left));
    const std::uint64_t at = pos_;
    const Tag t = ReadTag(end);
    if (t.Body() > left - kTagBytes)
      Fail(fmt::format("{} at {} declares {} bytes, the array element has {} left", what, At(at), t.nbytes,
                       left - kTagBytes));
    left -= kTagBytes + t.Body();
    return t;
  }

  // The first `max_bytes` of an element's data; the rest and the padding are passed over.
  std::string ReadRaw(const Tag& t, std::size_t max_bytes, std::uint64_t end) {
    std::string s(std::min<std::size_t>(t.nbytes, max_bytes), '\0');
    if (t.small) {
      std::memcpy(s.data(), t.small_data.data(), s.size());
    } else {
      Get(reinterpret_cast<unsigned char*>(s.data()), s.size(), end);
      Pass(t.Body() - s.size(), end);
    }
    return s;
  }
  std::string ReadText(const Tag& t, std::size_t max_chars, std::uint64_t end) {
    const std::string s = ReadRaw(t, max_chars, end);
    return s.substr(0, s.find('\0'));
  }

  // A real or imaginary part: exactly elements x (bytes per stored value). The stored type may
  // be narrower than the class (doubles stored as miUINT8). UTF-8 characters take 1 to 4 bytes.
  void NumericPart(const char* what, const ArrayHeader& h, std::uint64_t& left, std::uint64_t end) {
    const std::uint64_t at = pos_;
    const Tag t = SubTag(left, end, what);
    const std::uint64_t value_bytes = StoredTypeBytes(t.type);
    if (value_bytes == 0) Fail(fmt::format("{} at {} is stored as type {}, not a numeric type", what, At(at), t.type));
    if (h.array_class == kMxChar && t.type == kMiUtf8) {
      if (t.nbytes < h.elements || t.nbytes > MulChecked(h.elements, 4, "character bytes"))
        Fail(fmt::format("{} at {} holds {} bytes of UTF-8, dimensions {} need {} to {}", what, At(at), t.nbytes,
                         h.dims_text, h.elements, 4 * h.elements));
    } else {
      const std::uint64_t need = MulChecked(h.elements, value_bytes, "data bytes of dimensions " + h.dims_text);
      if (t.nbytes != need)
        Fail(fmt::format("{} at {} holds {} bytes, dimensions {} of {}-byte values need {}", what, At(at), t.nbytes,
                         h.dims_text, value_bytes, need));
    }
    Pass(t.Body(), end);
  }

  // mxSTRUCT: field-name length (miINT32), field names (miINT8, nfields x length bytes), then
  // for each element of the array, one miMATRIX per field.
  void Struct(const ArrayHeader& h, std::uint64_t& left, std::uint64_t end, int depth) {
    const Tag len_tag = SubTag(left, end, "field-name length");
    if (len_tag.type != kMiInt32 || len_tag.nbytes != 4)
      Fail(fmt::format("field-name length is type {} of {} bytes, not one miINT32", len_tag.type, len_tag.nbytes));
    const std::string lb = ReadRaw(len_tag, 4, end);
    const auto name_len = static_cast<std::int32_t>(U32(reinterpret_cast<const unsigned char*>(lb.data())));
    const Tag names = SubTag(left, end, "field names");
    if (names.type != kMiInt8 || name_len < 0 || (name_len == 0 ? names.nbytes != 0 : names.nbytes % name_len != 0))
      Fail(fmt::format("field names are type {} of {} bytes, not miINT8 in {}-byte names", names.type, names.nbytes,
                       name_len));
    const std::uint64_t nfields = name_len == 0 ? 0 : names.nbytes / static_cast<std::uint32_t>(name_len);
    // Names kept for messages only (fields are numbered beyond kMaxFieldNameBytes).
    std::vector<std::string> field_names;
    if (names.nbytes <= kMaxFieldNameBytes) {
      const std::string raw = ReadRaw(names, names.nbytes, end);
      for (std::uint64_t f = 0; f < nfields; ++f) {
        const std::string one =
            raw.substr(f * static_cast<std::uint32_t>(name_len), static_cast<std::uint32_t>(name_len));
        field_names.push_back(one.substr(0, one.find('\0')));
      }
    } else {
      Pass(names.Body(), end);
    }
    const std::uint64_t children = MulChecked(h.elements, nfields, "struct fields of dimensions " + h.dims_text);
    if (children > left / kTagBytes)
      Fail(fmt::format("{} struct with {} fields needs at least {} bytes for its fields, the element holds {}",
                       h.dims_text, nfields, MulChecked(children, kTagBytes, "field bytes"), left));
    for (std::uint64_t i = 0; i < children; ++i) {
      const std::uint64_t f = i % nfields;
      const std::string field = f < field_names.size() ? "'" + field_names[f] + "'" : std::to_string(f + 1);
      trail_.push_back(h.elements > 1 ? fmt::format("element {} field {}", i / nfields + 1, field) : "field " + field);
      Child(left, end, depth);
      trail_.pop_back();
    }
  }

  // A struct field or cell: an miMATRIX sub-element, checked recursively.
  void Child(std::uint64_t& left, std::uint64_t end, int depth) {
    const std::uint64_t at = pos_;
    const Tag t = SubTag(left, end, "element");
    if (t.type != kMiMatrix || t.small) Fail(fmt::format("element at {} is type {}, not miMATRIX", At(at), t.type));
    Matrix(t.nbytes, depth + 1, nullptr);
    Pass(t.Body() - t.nbytes, end);
  }

  ByteSource& src_;
  bool big_endian_;
  std::uint64_t pos_;
  bool inflated_;
  std::vector<std::string> trail_;  // "field 'y'", "cell 3": where in the nesting we are
};

// Closes the checked file on every way out.
struct FdCloser {
  int fd;
  ~FdCloser() { ::close(fd); }
};

// The variable's name for a message about an element that does not fit: read from the
// bytes that are there, left empty where even those do not hold it.
std::string PeekName(int fd, bool big_endian, std::uint64_t data_offset, std::uint64_t available, const Tag& t) {
  try {
    if (t.type == kMiMatrix) {
      FileSource src(fd, data_offset, data_offset + available);
      Parser p(src, big_endian, data_offset, false);
      std::uint64_t left = std::min<std::uint64_t>(t.nbytes, available);
      return p.Header(left, data_offset + left).name;
    }
    if (t.type == kMiCompressed) {
      InflateSource src(fd, data_offset, available);
      Parser p(src, big_endian, 0, true);
      const Tag inner = p.ReadTag(kTagBytes);
      std::uint64_t left = inner.nbytes;
      if (inner.type == kMiMatrix && !inner.small) return p.Header(left, kTagBytes + left).name;
    }
  } catch (const Fault&) {}
  return {};
}

// An miCOMPRESSED element's data: one zlib stream whose inflated bytes are one element
// (normally an miMATRIX), checked while inflating, and nothing after it but its padding.
void CheckCompressed(int fd, bool big_endian, std::uint64_t data_offset, std::uint64_t nbytes, std::string* name) {
  InflateSource src(fd, data_offset, nbytes);
  Parser p(src, big_endian, 0, true);
  const Tag inner = p.ReadTag(kTagBytes);
  const std::uint64_t inner_end = kTagBytes + (inner.small ? 0 : inner.nbytes);
  if (inner.type == kMiMatrix && !inner.small)
    p.Matrix(inner.nbytes, 0, name);
  else
    p.Pass(inner_end - kTagBytes, inner_end);
  // Draining the stream to its end makes zlib check its adler32.
  const std::uint64_t padding = inner.Body() - (inner.small ? 0 : inner.nbytes);
  if (src.Skip(padding + 1) > padding)
    throw Fault(fmt::format("compressed data holds more than the {}-byte element it declares", inner_end));
  if (!src.stream_end()) src.Ended(p.pos(), inner_end);
}

// The element whose tag is at `offset`; returns where the next one starts.
std::uint64_t CheckElement(int fd, bool big_endian, std::uint64_t offset, std::uint64_t file_bytes, std::string* name) {
  if (file_bytes - offset < kTagBytes)
    throw Fault(fmt::format("the file ends {} bytes into the element's 8-byte tag (truncated or damaged)",
                            file_bytes - offset));
  FileSource src(fd, offset, file_bytes);
  Parser p(src, big_endian, offset, false);
  const Tag t = p.ReadTag(offset + kTagBytes);
  if (t.small) return offset + kTagBytes;
  const std::uint64_t data_offset = offset + kTagBytes;
  const std::uint64_t data_end = data_offset + t.nbytes;
  if (data_end > file_bytes) {
    *name = PeekName(fd, big_endian, data_offset, file_bytes - data_offset, t);
    throw Fault(
        fmt::format("declares {} bytes but the file ends at byte {} (truncated or damaged)", t.nbytes, file_bytes));
  }
  // miCOMPRESSED data are not padded; every other element is, to 8 bytes, except that the
  // last element of a file may lack its padding.
  if (t.type == kMiCompressed) {
    CheckCompressed(fd, big_endian, data_offset, t.nbytes, name);
    return data_end;
  }
  if (t.type == kMiMatrix) p.Matrix(t.nbytes, 0, name);
  const std::uint64_t padded_end = data_offset + t.Body();
  if (padded_end <= file_bytes) return padded_end;
  if (data_end == file_bytes) return file_bytes;
  throw Fault(fmt::format("the file ends at byte {}, inside the element's padding to byte {}", file_bytes, padded_end));
}

}  // namespace

void CheckMatV5Structure(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  const FdCloser closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw InputError(fmt::format("{}: cannot stat: {}", path, std::strerror(errno)));
  if (!S_ISREG(st.st_mode)) throw InputError(fmt::format("{}: not a regular file", path));
  const auto file_bytes = static_cast<std::uint64_t>(st.st_size);
  if (file_bytes < kHeaderBytes)
    throw InputError(fmt::format("{}: not a MATLAB .mat file, or one truncated inside its {}-byte header ({} bytes)",
                                 path, kHeaderBytes, file_bytes));

  // Header: the endian indicator "IM" as written by the file's machine reads "IM" in a
  // little-endian file and "MI" in a big-endian one; the version is 0x0100 (Level 5) or
  // 0x0200 (v7.3, whose data follow as HDF5).
  std::array<unsigned char, kHeaderBytes> header{};
  try {
    FileSource(fd, 0, file_bytes).Read(header.data(), header.size());
  } catch (const Fault& f) {
    throw InputError(fmt::format("{}: {}", path, f.what()));
  }
  const bool little = header[126] == 'I' && header[127] == 'M';
  const bool big = header[126] == 'M' && header[127] == 'I';
  if (!little && !big)
    throw InputError(fmt::format("{}: not a MATLAB v5 .mat file (no endian indicator 'IM' at bytes 126-127)", path));
  const unsigned version = big ? (header[124] << 8 | header[125]) : (header[125] << 8 | header[124]);
  if (version == 0x0200) return;
  if (version != 0x0100)
    throw InputError(
        fmt::format("{}: header version 0x{:04x} is neither 0x0100 (Level 5) nor 0x0200 (v7.3)", path, version));

  std::uint64_t offset = kHeaderBytes;
  for (int index = 1; offset < file_bytes; ++index) {
    std::string name;
    try {
      offset = CheckElement(fd, big, offset, file_bytes, &name);
    } catch (const Fault& f) {
      throw InputError(fmt::format("{}: variable {}{} at byte {}: {}", path, index,
                                   name.empty() ? "" : " ('" + name + "')", offset, f.what()));
    }
  }
}

}  // namespace gradcomp
