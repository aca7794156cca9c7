// Decoded<T>: the outcome of decoding a received frame — the value, or a message naming what
// was wrong and what was expected (STYLE §10: reject at the edge, never throw in the control
// path). The message is built only on failure, so a successful decode does not allocate.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>

namespace torquelab::canopen {

template <class T>
class Decoded {
 public:
  Decoded(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design (return value;)
  static Decoded failure(std::string why) {
    Decoded d;
    d.error_ = std::move(why);
    return d;
  }

  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  /// Pre: ok().
  const T& value() const {
    assert(ok());
    return *value_;
  }
  const T& operator*() const { return value(); }
  const T* operator->() const { return &value(); }
  /// Empty when ok().
  const std::string& error() const { return error_; }

 private:
  Decoded() = default;
  std::optional<T> value_;
  std::string error_;
};

}  // namespace torquelab::canopen
