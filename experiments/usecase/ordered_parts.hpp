// Parts of an output made chunk by chunk on several threads (RecordingStream::ForEachChunk)
// and handed on in chunk order as soon as the chunks before them are done: what
// compensate and locate write, a few chunks in memory at a time.
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

namespace gradcomp {

template <class Part>
class OrderedParts {
 public:
  // emit(part) is called once per chunk, in chunk order (0, 1, ...), under a lock.
  explicit OrderedParts(std::function<void(const Part&)> emit) : emit_(std::move(emit)) {}

  // A part to fill: one emitted before (its buffers reused) or a new one. The caller
  // clears what it reuses.
  std::unique_ptr<Part> Take() {
    {
      const std::lock_guard<std::mutex> lock(mu_);
      if (!pool_.empty()) {
        std::unique_ptr<Part> p = std::move(pool_.back());
        pool_.pop_back();
        return p;
      }
    }
    return std::make_unique<Part>();
  }

  // Chunk `chunk` is done: emits it and every later chunk already done, in order.
  void Done(std::size_t chunk, std::unique_ptr<Part> part) {
    const std::lock_guard<std::mutex> lock(mu_);
    ready_.emplace(chunk, std::move(part));
    for (auto i = ready_.begin(); i != ready_.end() && i->first == next_; i = ready_.erase(i), ++next_) {
      emit_(*i->second);
      pool_.push_back(std::move(i->second));
    }
  }

 private:
  std::function<void(const Part&)> emit_;
  std::mutex mu_;
  std::map<std::size_t, std::unique_ptr<Part>> ready_;  // done, waiting for a chunk before them
  std::vector<std::unique_ptr<Part>> pool_;             // emitted, buffers to reuse
  std::size_t next_ = 0;
};

}  // namespace gradcomp
