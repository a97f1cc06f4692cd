// HDF5 recordings (SPEC "HDF5 recordings"): a recording's columns as one 1-D double
// dataset each in the root group, named as the CSV's columns, chunked and optionally
// deflate-compressed (the layout flight files already use), with the comment lines
// and the array as attributes of the root group. Written chunk by chunk and read
// chunk by chunk (hyperslabs), so that neither holds the whole recording.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "model/io/recording_csv.hpp"

namespace gradcomp {

// True when the file starts with the HDF5 signature (at offset 0: what gradcomp writes).
bool HasHdf5Signature(const std::string& path);

enum class RecordingFormat { kCsv, kHdf5 };
// The format of a recording to write: `format` "csv" or "hdf5" (InputError naming
// --format otherwise); empty: from the output's name (.h5 or .hdf5: HDF5, else CSV).
RecordingFormat OutputRecordingFormat(const std::string& format, const std::string& out_path);

struct Hdf5WriteOptions {
  std::size_t chunk_rows = 65536;  // rows per HDF5 chunk (>= 1)
  int deflate_level = 0;           // 0: no compression; 1..9: gzip (deflate) level
  // The rows to be written, when the writer knows them (> 0): chunks are then no larger
  // than that, so that a short recording is not padded out to a whole chunk per column.
  std::size_t expected_rows = 0;
};

// Writes a recording's columns (those its has_* flags and sensors say), its comment
// lines (attribute "comments", the lines as written, '\n'-separated) and its array
// (attribute "array_positions_m", 4 x 3 doubles, when has_array) to a temporary file
// beside `path`, renamed into place by Commit(): the file appears whole or not at all.
class Hdf5RecordingWriter {
 public:
  Hdf5RecordingWriter(const std::string& path, const Recording& header, const Hdf5WriteOptions& options = {});
  ~Hdf5RecordingWriter();  // removes the temporary file unless committed
  Hdf5RecordingWriter(const Hdf5RecordingWriter&) = delete;
  Hdf5RecordingWriter& operator=(const Hdf5RecordingWriter&) = delete;
  // Appends rows (a recording with the header's columns).
  void Append(const Recording& rows);
  // Whole named columns besides the header's (each name once, before Commit).
  void AppendNamed(const std::vector<std::string>& names, const std::vector<std::vector<double>>& columns);
  // Named columns besides the header's, a group of rows at a time: the first call
  // creates them (the datasets AppendNamed would), each later call (the same names)
  // appends its rows (columns of one length).
  void AppendNamedRows(const std::vector<std::string>& names, const std::vector<std::vector<double>>& columns);
  void Commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A whole recording in one call.
void WriteRecordingHdf5(const std::string& path, const Recording& rec, const Hdf5WriteOptions& options = {});

// Simulated samples as simulate writes them (the columns, comment and array of
// WriteRecordingCsv), as an HDF5 recording.
void WriteRecordingHdf5(const std::string& path, const std::vector<SimulatedSample>& samples,
                        const std::string& comment, const std::array<Vec3, 4>* positions_m,
                        const Hdf5WriteOptions& options = {});

// The columns (with f_nT, fref_nT when scalar), comments and array of simulated
// samples' recording, without rows: the header a Hdf5RecordingWriter of them takes.
Recording SimulatedRecordingHeader(const std::string& path, bool scalar, const std::string& comment,
                                   const std::array<Vec3, 4>* positions_m);

// Named columns of equal length (import's mapped table) as an HDF5 recording, with
// the comment lines as the "comments" attribute; atomically.
void WriteHdf5Columns(const std::string& path, const std::vector<std::string>& names,
                      const std::vector<std::vector<double>>& columns, const std::vector<std::string>& comments,
                      const Hdf5WriteOptions& options = {});

// The columns of an HDF5 recording, read in row ranges.
class Hdf5RecordingFile {
 public:
  // Opens the file: every 1-D numeric dataset of the root group is a column (other
  // objects are ignored); InputError when it cannot be opened, has no such dataset
  // or its columns differ in length.
  explicit Hdf5RecordingFile(const std::string& path);
  ~Hdf5RecordingFile();
  Hdf5RecordingFile(const Hdf5RecordingFile&) = delete;
  Hdf5RecordingFile& operator=(const Hdf5RecordingFile&) = delete;

  const std::vector<std::string>& names() const;
  std::size_t rows() const;
  // The "comments" attribute as lines (empty when absent): a fixed- or variable-length
  // string or a 1-D array of strings (InputError for any other attribute). With an
  // "array_positions_m" attribute and no array comment, the array's comment line is
  // added (ArrayComment).
  const std::vector<std::string>& comments() const;
  // The "array_positions_m" attribute (N x 3 finite doubles, 2 <= N <=
  // kMaxRecordingSensors: InputError otherwise); empty when absent.
  const std::vector<Vec3>& array_positions_m() const;
  // Rows [first, first + count) of column c into out (count doubles). Thread-safe for
  // a column that ReadsDirectly, not otherwise (the HDF5 library is serial).
  void Read(std::size_t c, std::size_t first, std::size_t count, double* out) const;
  // Whether column c is read without the library: little-endian doubles, stored
  // contiguously or in chunks without filters, all written, in a file without a user
  // block (what simulate and import write uncompressed). Such a column's values are
  // read from the file as they lie there (pread), on any thread.
  bool ReadsDirectly(std::size_t c) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gradcomp
