#include "model/io/recording_stream.hpp"
#include "model/io/flight_import.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <exception>
#include <mutex>
#include <fmt/format.h>
#include <optional>
#include <thread>
#include <vector>

#include "model/io/atomic_file.hpp"
#include "model/common.hpp"
#include "model/io/flight_import.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/parallel.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace gradcomp {

namespace {

bool BlankLine(const char* p, const char* end) {
  for (; p < end; ++p)
    if (*p != ' ' && *p != '\t' && *p != '\r') return false;
  return true;
}

// Empties a chunk's row vectors, keeping their capacity for the next chunk.
void ClearRows(Recording& r) {
  r.rows = 0;
  for (const RowVector& v : RowVectors(r)) (r.*v.values).clear();
  r.lines.clear();
  r.skipped_rows = 0;
  r.skipped.clear();
}

// Bytes a read of a mapped file's rows takes at a time (RecordingStream::Impl::map):
// small enough to stay in the caches between the read and the parse.
constexpr std::size_t kReadBlock = std::size_t(1) << 20;

// Exactly n bytes of the file at offset into p; InputError when they cannot be read (a
// file that shrank while read, as a mapping would fail on).
void ReadAt(int fd, const std::string& path, std::size_t offset, char* p, std::size_t n) {
  for (std::size_t got = 0; got < n;) {
    const ssize_t r = ::pread(fd, p + got, n - got, static_cast<off_t>(offset + got));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0)
      throw InputError(fmt::format("{}: cannot read: {}", path,
                                   r < 0 ? std::strerror(errno) : "the file became shorter while it was read"));
    got += static_cast<std::size_t>(r);
  }
}

// The '\n' in text: one memchr a line (std::count's vector loop widens every byte to a
// 64-bit count, several times slower for lines of hundreds of bytes).
std::size_t LineEnds(std::string_view text) {
  std::size_t n = 0;
  for (const char *p = text.data(), *end = p + text.size();; ++p, ++n) {
    p = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    if (!p) return n;
  }
}

// One chunk of the text: whole lines [begin, end) of the data, its first row and the
// line number before its first line.
struct Piece {
  std::size_t begin = 0, end = 0, first_row = 0, line_before = 0, chunk = 0;
  std::size_t rows = 0;   // the data rows among its lines (CSV)
  std::size_t lines = 0;  // its lines, blank ones too (CSV)
};

}  // namespace

struct RecordingStream::Impl {
  std::string path;
  // A regular file is mapped for its comments and header only (their few pages): its
  // rows are read with pread() through small buffers used again and again, as a first
  // touch of each mapped page costs a page fault, several times what copying it costs.
  void* map = nullptr;
  std::size_t map_size = 0;
  int fd = -1;  // the mapped file, open for those reads
  std::string owned;  // the whole text when not mapped, or the normalised dialect
  std::optional<CsvRecordingParser> parser;
  std::optional<Hdf5RecordingFile> h5;  // an HDF5 recording: parser reads its header_text
  std::string header_text;
  bool keep_lines = false;
  bool used = false;
  ~Impl() {
    if (map) ::munmap(map, map_size);
    if (fd >= 0) ::close(fd);
  }
};

RecordingStream::RecordingStream(const std::string& path, const ReadOptions& opt) : impl_(std::make_unique<Impl>()) {
  RefuseUnreadableFormat(path);
  Impl& m = *impl_;
  m.path = path;
  m.keep_lines = opt.keep_lines;
  if (HasHdf5Signature(path)) {
    // The datasets' names become a header line, the comments attribute its comment
    // lines: the CSV reader's rules for columns, groups and the array hold alike.
    m.h5.emplace(path);
    for (const auto& c : m.h5->comments()) {
      if (c.empty() || c.front() != '#') continue;
      m.header_text += c + "\n";
    }
    for (std::size_t i = 0; i < m.h5->names().size(); ++i) {
      const std::string& n = m.h5->names()[i];
      if (n.find_first_of(",\n\r\"") != std::string::npos)
        throw InputError(fmt::format("{}: dataset name '{}' holds a comma, quote or line break, which a recording's "
                                     "column names cannot",
                                     path, n));
      m.header_text += (i ? "," : "") + n;
    }
    m.header_text += "\n";
    m.parser.emplace(m.header_text, path, opt);
    // The array attribute and the array comment are one array.
    const std::vector<Vec3>& attribute = m.h5->array_positions_m();
    const Recording& h = m.parser->header();
    if (!attribute.empty() && h.has_array) {
      bool same = attribute.size() == h.array_positions_m.size();
      for (std::size_t i = 0; same && i < attribute.size(); ++i)
        same = (attribute[i] - h.array_positions_m[i]).norm() <= 1e-9 * (1.0 + attribute[i].norm());
      if (!same)
        throw InputError(fmt::format("{}: attribute 'array_positions_m' ({} sensors) and the comment '{}' ({} "
                                     "sensors) give different arrays: expected one array",
                                     path, attribute.size(), kArrayCommentKey, h.array_positions_m.size()));
    }
    return;
  }
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    void* p = ::mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
    if (p != MAP_FAILED) {
      m.map = p;
      m.map_size = static_cast<std::size_t>(st.st_size);
      m.fd = fd;
    }
  }
  if (m.fd < 0) ::close(fd);
  std::string_view text;
  if (m.map) {
    text = std::string_view(static_cast<const char*>(m.map), m.map_size);
  } else {
    m.owned = ReadWholeFile(path);
    text = m.owned;
  }
  std::string normalized = NormalizeRecordingDialect(text, path);
  if (!normalized.empty()) {
    m.owned = std::move(normalized);
    text = m.owned;
    if (m.map) {
      ::munmap(m.map, m.map_size), m.map = nullptr;
      ::close(m.fd), m.fd = -1;
    }
  }
  m.parser.emplace(text, path, opt);
}

RecordingStream::~RecordingStream() = default;

const Recording& RecordingStream::header() const { return impl_->parser->header(); }

std::size_t RecordingStream::ForEachChunk(
    const StreamOptions& options,
    const std::function<void(std::size_t chunk, std::size_t first_row, const Recording& rows)>& consume) {
  Impl& m = *impl_;
  if (m.used) throw std::logic_error("RecordingStream::ForEachChunk called twice");
  m.used = true;
  const CsvRecordingParser& parser = *m.parser;
  const std::size_t chunk_rows = std::max<std::size_t>(1, options.chunk_rows);
  const std::size_t threads = static_cast<std::size_t>(std::max(1, options.threads > 0 ? options.threads : DefaultThreads()));
  const std::string_view data = parser.data();
  const char* const base = data.data();
  std::vector<Recording> buffers(threads, parser.header());
  const auto next_chunk_rows = [&](std::size_t row) {
    const std::size_t want = (options.align_row % chunk_rows + chunk_rows - row % chunk_rows) % chunk_rows;
    return want == 0 ? chunk_rows : want;
  };
  if (m.h5) {
    // Columns the library must read (compressed, converted) are read on one thread (one
    // serial HDF5 library), a group of chunks ahead of the conversion and consumption of
    // the group before, which run in parallel; columns read directly are read by the
    // thread that converts them.
    const Hdf5RecordingFile& f = *m.h5;
    const std::size_t ncol = f.names().size(), total = f.rows();
    // Each thread's columns for two groups in turn: one block per thread and group, the
    // needed columns one after the other, chunk_rows values each, in huge pages where the system gives them (the first
    // touch of fresh pages is most of the cost of a read into new memory).
    std::array<std::vector<std::vector<double>>, 2> columns;
    for (auto& c : columns) c.resize(threads);
    std::vector<bool> needed(ncol);
    std::vector<std::size_t> at(ncol, 0);  // a needed column's place in a block, in chunk_rows
    std::size_t width = 0;                 // the needed columns
    for (std::size_t c = 0; c < ncol; ++c) {
      needed[c] = parser.Reads(c) || m.keep_lines;
      if (needed[c]) at[c] = width++;
    }
    std::size_t row = 0, chunk = 0;
    bool direct = true;  // every column read without the library: each thread reads its own
    for (std::size_t c = 0; c < ncol; ++c) direct = direct && (!needed[c] || f.ReadsDirectly(c));
    const auto read_piece = [&](const Piece& pc, std::vector<std::vector<double>>& cols, std::size_t i) {
      std::vector<double>& block = cols[i];
      if (block.empty()) {
        ReserveLarge(block, width * chunk_rows);
        block.resize(width * chunk_rows);
      }
      for (std::size_t c = 0; c < ncol; ++c)
        if (needed[c]) f.Read(c, pc.begin, pc.end - pc.begin, block.data() + at[c] * chunk_rows);
    };
    const auto read_group = [&](std::vector<std::vector<double>>& cols) {
      std::vector<Piece> pieces;
      while (pieces.size() < threads && row < total) {
        Piece pc;
        pc.first_row = row, pc.chunk = chunk++;
        const std::size_t n = std::min(next_chunk_rows(row), total - row);
        pc.begin = row, pc.end = row + n;
        if (!direct) read_piece(pc, cols, pieces.size());
        row += n;
        pieces.push_back(pc);
      }
      return pieces;
    };
    std::size_t slot = 0;
    std::vector<Piece> group = read_group(columns[slot]);
    while (!group.empty()) {
      std::vector<Piece> next;
      const std::size_t n = group.size();
      RunOnThreads(n + 1, [&](std::size_t i) {
        if (i == n) {  // the next group, into the other columns (direct: its pieces only)
          next = read_group(columns[1 - slot]);
          return;
        }
        Recording& out = buffers[i];
        ClearRows(out);
        const Piece& pc = group[i];
        if (direct) read_piece(pc, columns[slot], i);
        std::vector<const double*> cols(ncol);
        for (std::size_t c = 0; c < ncol; ++c) cols[c] = needed[c] ? columns[slot][i].data() + at[c] * chunk_rows : nullptr;
        parser.AppendColumns(cols, pc.end - pc.begin, pc.first_row, out);
        consume(pc.chunk, pc.first_row, out);
      });
      group = std::move(next);
      if (!direct) slot = 1 - slot;
    }
    if (total == 0) throw InputError(fmt::format("{}: no rows (its datasets are empty)", m.path));
    return total;
  }
  std::size_t pos = 0, row = 0, line = parser.header_line_no(), chunk = 0;
  // A mapped file's data is read with pread() (Impl::map): by the scan through its own
  // buffer, and by each parsing thread through its own, whole lines at a time. Text in
  // memory (a pipe, a dialect rewritten) is its own buffer.
  const bool from_file = m.map != nullptr && !data.empty();
  const std::size_t data_offset = from_file ? static_cast<std::size_t>(base - static_cast<const char*>(m.map)) : 0;
  const std::size_t block = from_file ? std::min(kReadBlock, data.size()) : 0;
  std::vector<char> scan_buffer(block);
  std::vector<std::vector<char>> read_buffers(from_file ? threads : 0, std::vector<char>(block));
  const char* scan_at = from_file ? scan_buffer.data() : base;  // the data from scan_from on
  std::size_t scan_from = 0, scan_size = from_file ? 0 : data.size();
  // The next group of up to `threads` chunks: a scan for line ends, which runs beside
  // the parsing of the group before.
  const auto scan_group = [&] {
    std::vector<Piece> pieces;
    while (pieces.size() < threads && pos < data.size()) {
      const std::size_t want = next_chunk_rows(row);
      Piece pc;
      pc.begin = pos, pc.first_row = row, pc.line_before = line, pc.chunk = chunk;
      std::size_t got = 0;
      while (got < want && pos < data.size()) {
        // One line, in the pieces of it the buffer holds in turn (its blanks across them).
        bool blank = true;
        while (true) {
          if (pos == scan_from + scan_size) {  // (only from the file)
            scan_from = pos, scan_size = std::min(block, data.size() - pos);
            ReadAt(m.fd, m.path, data_offset + pos, scan_buffer.data(), scan_size);
          }
          const char* start = scan_at + (pos - scan_from);
          const std::size_t left = scan_size - (pos - scan_from);
          const void* nl = std::memchr(start, '\n', left);
          const std::size_t len = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - start) : left;
          blank = blank && BlankLine(start, start + len);
          pos += len;
          if (nl) {
            ++pos;
            break;
          }
          if (pos == data.size()) break;  // the last line, without a line end
        }
        if (!blank) ++got;
        ++line;
      }
      if (got == 0) break;  // blank lines at the end
      pc.end = pos;
      pc.rows = got;
      pc.lines = line - pc.line_before;
      row += got;
      ++chunk;
      pieces.push_back(pc);
    }
    return pieces;
  };
  // A chunk's lines from the file into out: the buffer's whole lines parsed at a time,
  // the part of a line at its end carried over to the next read (the buffer doubled for
  // a line longer than it).
  const auto parse_from_file = [&](const Piece& pc, std::vector<char>& buffer, Recording& out) {
    std::size_t at = pc.begin, carry = 0, line_before = pc.line_before;
    while (at < pc.end) {
      if (carry == buffer.size()) buffer.resize(2 * buffer.size());
      const std::size_t n = std::min(buffer.size() - carry, pc.end - at);
      ReadAt(m.fd, m.path, data_offset + at, buffer.data() + carry, n);
      at += n;
      const std::size_t have = carry + n;
      std::size_t cut = have;  // the chunk's end is a line's
      if (at < pc.end) {
        const void* nl = ::memrchr(buffer.data(), '\n', have);
        cut = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - buffer.data()) + 1 : 0;
      }
      if (cut > 0) {
        const std::string_view lines(buffer.data(), cut);
        // The chunk's rows not yet parsed: the reserve made once for the whole chunk.
        const std::size_t done = out.rows + out.skipped_rows;
        parser.ParseRows(lines, line_before, out, pc.rows - std::min(pc.rows, done));
        // Without blank lines in the chunk every line was a row, kept or skipped: the
        // lines need no count.
        line_before += pc.lines == pc.rows ? out.rows + out.skipped_rows - done : LineEnds(lines);
        std::memmove(buffer.data(), buffer.data() + cut, have - cut);
      }
      carry = have - cut;
    }
  };
  std::vector<Piece> group = scan_group();
  while (!group.empty()) {
    std::vector<Piece> next;
    const std::size_t n = group.size();
    RunOnThreads(n + 1, [&](std::size_t i) {
      if (i == n) {
        next = scan_group();
        return;
      }
      Recording& out = buffers[i];
      ClearRows(out);
      const Piece& pc = group[i];
      if (from_file)
        parse_from_file(pc, read_buffers[i], out);
      else
        parser.ParseRows(data.substr(pc.begin, pc.end - pc.begin), pc.line_before, out, pc.rows);
      consume(pc.chunk, pc.first_row, out);
    });
    group = std::move(next);
  }
  if (row == 0)
    throw InputError(fmt::format("{}: no data rows after the header (line {})", m.path, parser.header_line_no()));
  return row;
}

Recording ReadRecordingChunked(const std::string& path, const ReadOptions& opt) {
  RecordingStream stream(path, opt);
  std::vector<Recording> parts;
  std::mutex mu;
  stream.ForEachChunk({}, [&](std::size_t chunk, std::size_t, const Recording& rows) {
    const std::lock_guard<std::mutex> lock(mu);
    if (parts.size() <= chunk) parts.resize(chunk + 1);
    parts[chunk] = rows;
  });
  Recording rec = stream.header();
  std::size_t total = 0;
  for (const auto& p : parts) total += p.rows;
  const auto append = [&](std::vector<double> Recording::*member, std::size_t width) {
    std::vector<double>& v = rec.*member;
    // (A part may be empty: every row of its chunk skipped, ReadOptions::skip_bad_rows.)
    if (std::all_of(parts.begin(), parts.end(), [&](const Recording& p) { return (p.*member).empty(); })) return;
    v.reserve(total * width);
    for (const auto& p : parts) v.insert(v.end(), (p.*member).begin(), (p.*member).end());
  };
  for (const RowVector& v : RowVectors(rec)) append(v.values, v.width);
  if (opt.keep_lines)
    for (auto& p : parts)
      for (auto& l : p.lines) rec.lines.push_back(std::move(l));
  rec.rows = total;
  for (const auto& p : parts) {
    rec.skipped_rows += p.skipped_rows;
    for (const auto& m : p.skipped)
      if (rec.skipped.size() < Recording::kSkippedListed) rec.skipped.push_back(m);
  }
  return rec;
}

bool IsHdf5Recording(const std::string& path) {
  if (!HasHdf5Signature(path)) return false;
  const Hdf5RecordingFile f(path);
  return std::find(f.names().begin(), f.names().end(), "b1x") != f.names().end();
}

bool IsStreamableRecording(const std::string& path) {
  // A pipe is read whole either way (it cannot be mapped), and only once: the commands
  // that stream in two passes could not read it again.
  if (!IsRegularFile(path)) return false;
  if (HasHdf5Signature(path)) return IsHdf5Recording(path);
  try {
    return DetectFlightFormat(path) == FlightFormat::kCsv;
  } catch (const InputError&) {
    return true;
  }
}

}  // namespace gradcomp
