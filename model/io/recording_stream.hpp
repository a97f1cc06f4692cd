// A recording of any length read chunk by chunk (SPEC "Recordings of any length"): the
// rows are parsed in chunks of a fixed number of rows, on several threads at once, and
// handed to a consumer, so that a command needing only sums over the rows (the
// calibration's sufficient statistics) holds a few chunks in memory, never the file.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string>

#include "model/parallel.hpp"  // DefaultThreads
#include "model/io/recording_csv.hpp"

namespace gradcomp {

// Rows per chunk by default: also the block of the fixed-order sums that make results
// independent of the thread count (estimators/problem.hpp, kStatisticsBlockRows).
inline constexpr std::size_t kDefaultChunkRows = 65536;

struct StreamOptions {
  std::size_t chunk_rows = kDefaultChunkRows;  // >= 1
  // Chunk boundaries fall on the data rows r with r = align_row (mod chunk_rows), and on
  // row 0: a command summing rows [first, ...) aligns the chunks to `first`.
  std::size_t align_row = 0;
  int threads = 0;  // 0: DefaultThreads()
};

class RecordingStream {
 public:
  // Opens the recording and reads its comments and header (InputError as
  // ReadRecordingCsv). A regular file's rows are read with pread() through a few
  // buffers of 1 MiB, used again and again (its comments and header through a mapping);
  // a spreadsheet dialect is first rewritten in memory (NormalizeRecordingDialect), as is
  // any file that cannot be mapped (a pipe): those are held whole.
  RecordingStream(const std::string& path, const ReadOptions& opt = {});
  ~RecordingStream();
  RecordingStream(const RecordingStream&) = delete;
  RecordingStream& operator=(const RecordingStream&) = delete;

  // The recording's columns, comments and array, without rows.
  const Recording& header() const;

  // Parses every data row once and calls consume(chunk, first_row, rows) for each
  // chunk: `chunk` counts from 0 in file order, `first_row` is the 0-based index of the
  // chunk's first data row, `rows` holds the chunk's rows (rows.rows of them). consume
  // runs on up to `threads` threads at once (each call on its own chunk); whatever it
  // writes must be per chunk. On a bad row the InputError of the first bad row in file
  // order is thrown (with its line number in the file), as is the first exception of
  // consume in chunk order; no chunk after the failing group of chunks is read.
  // Returns the number of data rows; InputError when there is none. Call once.
  std::size_t ForEachChunk(const StreamOptions& options,
                           const std::function<void(std::size_t chunk, std::size_t first_row, const Recording& rows)>&
                               consume);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A whole recording through the stream: an HDF5 recording (told by its signature) or a
// recording CSV, in memory as ReadRecordingCsv would give it (for the CSV, the same
// rows, lines and messages).
Recording ReadRecordingChunked(const std::string& path, const ReadOptions& opt = {});

// True for an HDF5 file whose root group has a dataset b1x: a recording under
// gradcomp's own column names (what simulate and import write), not a flight file.
bool IsHdf5Recording(const std::string& path);

// True for what RecordingStream reads as ReadRecording would without a mapping: an HDF5
// recording, or a file ReadRecording takes for a recording CSV (not a flight file).
// False for what is not a regular file (a pipe): the commands read it whole, once.
bool IsStreamableRecording(const std::string& path);

}  // namespace gradcomp
