// A flight-data file read a chunk of rows at a time, behind one interface: each format's
// reader file gives one (csv_table, xyz_file, hdf5_file, mat_file), the format table
// (flight_import.hpp, FlightFormats) names them, and the import (import_stream.hpp) reads
// any of them the same way. Text formats parse every column of a line (its checks are on
// all of it); binary formats read only the columns asked for.
#pragma once

#include <algorithm>
#include <cstddef>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "model/io/column_table.hpp"

namespace gradcomp {

struct CsvDialect;  // csv_table.hpp: what a CSV table's open takes

class FlightSource {
 public:
  virtual ~FlightSource() = default;
  // Names, scalars, others, row_word, source; no rows.
  virtual const ColumnTable& header() const = 0;
  // Rows of each column (binary formats, whose columns may differ in length); empty for
  // text, whose columns are of one length.
  virtual const std::vector<std::size_t>& lengths() const = 0;
  // Binary formats: read only these columns (the others stay empty in a chunk), rows
  // [0, rows). Text formats: nothing (every column is parsed).
  virtual void Select(const std::vector<std::size_t>& columns, std::size_t rows) = 0;
  // The next chunk: columns as header().names (selected ones filled), line_of_row for
  // text; first_row its first row's index in the file's rows. False at the end.
  virtual bool Next(ColumnTable& chunk, std::size_t& first_row) = 0;
  // Reads the rest of the file, so that an error in it comes before one of the mapping.
  virtual void Drain() = 0;
};

// A text format's chunk reader (R: Next(ColumnTable&, max_rows)) as a source: the first
// chunk is read at once, since a text header is only known at the first data line.
template <class R>
class TextFlightSource final : public FlightSource {
 public:
  TextFlightSource(std::unique_ptr<R> reader, std::size_t chunk_rows)
      : reader_(std::move(reader)), chunk_rows_(chunk_rows) {
    reader_->Next(first_, chunk_rows_);  // throws when there is no data row
    header_ = first_.Header();
  }
  const ColumnTable& header() const override { return header_; }
  const std::vector<std::size_t>& lengths() const override { return lengths_; }
  void Select(const std::vector<std::size_t>&, std::size_t) override {}
  bool Next(ColumnTable& chunk, std::size_t& first_row) override {
    if (has_first_) {
      has_first_ = false;
      chunk = std::move(first_);
      first_ = ColumnTable();
    } else if (!reader_->Next(chunk, chunk_rows_)) {
      return false;
    }
    first_row = rows_;
    rows_ += chunk.line_of_row.size();
    return true;
  }
  void Drain() override {
    ColumnTable chunk;
    std::size_t first = 0;
    while (Next(chunk, first)) {
    }
  }

 private:
  std::unique_ptr<R> reader_;
  std::size_t chunk_rows_;
  ColumnTable header_, first_;
  bool has_first_ = true;
  std::size_t rows_ = 0;
  std::vector<std::size_t> lengths_;
};

// A binary format as a source: its header and column lengths, and a function that
// reads rows [first, first + count) of column c.
class ColumnFlightSource final : public FlightSource {
 public:
  using ReadColumn = std::function<void(std::size_t c, std::size_t first, std::size_t count, double* out)>;
  ColumnFlightSource(ColumnTable header, std::vector<std::size_t> lengths, ReadColumn read, std::size_t chunk_rows)
      : header_(std::move(header)), lengths_(std::move(lengths)), read_(std::move(read)), chunk_rows_(chunk_rows) {}
  const ColumnTable& header() const override { return header_; }
  const std::vector<std::size_t>& lengths() const override { return lengths_; }
  void Select(const std::vector<std::size_t>& columns, std::size_t rows) override {
    selected_ = columns, rows_ = rows, next_ = 0;
  }
  bool Next(ColumnTable& chunk, std::size_t& first_row) override {
    if (next_ >= rows_) return false;
    const std::size_t count = std::min(chunk_rows_, rows_ - next_);
    if (chunk.names.size() != header_.names.size()) {
      chunk.source = header_.source;
      chunk.row_word = header_.row_word;
      chunk.names = header_.names;
    }
    chunk.columns.resize(header_.names.size());
    chunk.line_of_row.clear();
    for (std::size_t c : selected_) {
      std::vector<double>& v = chunk.columns[c];
      v.resize(count);
      read_(c, next_, count, v.data());
    }
    first_row = next_;
    next_ += count;
    return true;
  }
  // Every column, as reading the file whole reads them all.
  void Drain() override {
    std::vector<double> buf;
    for (std::size_t c = 0; c < lengths_.size(); ++c)
      for (std::size_t r = 0; r < lengths_[c]; r += chunk_rows_) {
        buf.resize(std::min(chunk_rows_, lengths_[c] - r));
        read_(c, r, buf.size(), buf.data());
      }
  }

 private:
  ColumnTable header_;
  std::vector<std::size_t> lengths_;
  ReadColumn read_;
  std::size_t chunk_rows_;
  std::vector<std::size_t> selected_;
  std::size_t rows_ = 0, next_ = 0;
};

}  // namespace gradcomp
