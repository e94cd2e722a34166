// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <utility>
#include <variant>

#include "aonav/common/demand.hpp"

namespace aonav {

/// An expected runtime failure (no path found, timeout, unparsable answer...), returned by value.
struct Error {
  std::string code;     ///< Stable machine-readable name, e.g. "no_solution".
  std::string message;  ///< Human-readable detail.
};

/// Either a value or an Error (a small C++17 stand-in for std::expected).
template <typename T>
class Expected {
 public:
  Expected(T value) : storage_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  Expected(Error error) : storage_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool hasValue() const { return std::holds_alternative<T>(storage_); }
  explicit operator bool() const { return hasValue(); }

  const T& value() const& {
    AONAV_DEMAND(hasValue(), "Expected::value() on an error");
    return std::get<T>(storage_);
  }
  T& value() & {
    AONAV_DEMAND(hasValue(), "Expected::value() on an error");
    return std::get<T>(storage_);
  }
  T&& value() && {
    AONAV_DEMAND(hasValue(), "Expected::value() on an error");
    return std::get<T>(std::move(storage_));
  }
  const Error& error() const {
    AONAV_DEMAND(!hasValue(), "Expected::error() on a value");
    return std::get<Error>(storage_);
  }

  const T& operator*() const& { return value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Error> storage_;
};

}  // namespace aonav
