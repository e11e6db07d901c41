// Errors as values: every blackboard call that can fail returns Status or Result<T>, and the
// message names the input and what was expected, so tools can print it as is. Nothing here
// throws: value() of an error, or error() of a value, is a contract violation (as iceoryx's
// expected: one line naming it, then abort), so check ok() first or use value_or().
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <variant>

namespace fb {

enum class Errc : std::uint8_t {
  ok = 0,
  invalid_argument, // malformed name, value out of range, bad option
  not_found,        // variable, blackboard, subscription
  type_mismatch,    // write or link of another type
  full,             // variable table, subscription table, process registry
  pool_exhausted,   // no free blob chunk of the size asked for
  too_large,        // string / vector / blob over its limit
  no_daemon,        // no segment, or its fbd is dead
  version_mismatch, // segment made by another layout version
  permission,       // shm mode forbids access
  exists,           // second fbd on a name
  cycle,            // connect() would close a loop
  removed,          // handle refers to a variable that was removed
  timeout,          // deadline passed
  refused,          // a valid request the current state forbids (an actuator is held)
  system,           // an OS call failed unexpectedly (errno in the message)
};

const char *errc_name(Errc e);

// A broken precondition of the API (value() of an error): prints `followball: contract
// violation: WHAT` to stderr and aborts. Never returns.
[[noreturn]] void contract_violation(const std::string &what);

// The exit status followball's tools give for an error (fbctl's contract; fb-bridge answers
// remote commands with the same codes): 0 ok, 1 bad input, 2 not found, 3 refused, 4 no
// daemon, 5 timeout.
inline int exit_status(Errc e) {
  switch (e) {
  case Errc::ok:
    return 0;
  case Errc::not_found:
  case Errc::removed:
    return 2;
  case Errc::refused:
  case Errc::exists:
  case Errc::full:
  case Errc::pool_exhausted:
    return 3;
  case Errc::no_daemon:
  case Errc::version_mismatch:
  case Errc::permission:
    return 4;
  case Errc::timeout:
    return 5;
  default:
    return 1;
  }
}

struct Error {
  Errc code = Errc::ok;
  std::string message;
};

class [[nodiscard]] Status {
public:
  Status() = default;
  Status(Error e) : err_(std::move(e)) {}
  Status(Errc c, std::string msg) : err_{c, std::move(msg)} {}
  bool ok() const { return err_.code == Errc::ok; }
  explicit operator bool() const { return ok(); }
  Errc code() const { return err_.code; }
  const std::string &message() const { return err_.message; }
  const Error &error() const { return err_; }

private:
  Error err_;
};

template <class T> class [[nodiscard]] Result {
public:
  Result(T v) : v_(std::move(v)) {}
  Result(Error e) : v_(std::move(e)) {}
  Result(Errc c, std::string msg) : v_(Error{c, std::move(msg)}) {}
  Result(Status s) : v_(s.error()) {}
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T &value() & {
    check();
    return std::get<0>(v_);
  }
  const T &value() const & {
    check();
    return std::get<0>(v_);
  }
  T &&value() && {
    check();
    return std::get<0>(std::move(v_));
  }
  // The value, or fallback when this is an error.
  T value_or(T fallback) const & { return ok() ? std::get<0>(v_) : std::move(fallback); }
  T &operator*() & { return value(); }
  const T &operator*() const & { return value(); }
  T *operator->() { return &value(); }
  const T *operator->() const { return &value(); }
  Errc code() const { return ok() ? Errc::ok : std::get<1>(v_).code; }
  const std::string &message() const {
    static const std::string empty;
    return ok() ? empty : std::get<1>(v_).message;
  }
  // The error; error() of a value is a contract violation as value() of an error is.
  const Error &error() const {
    if (ok())
      contract_violation("Result::error() of a value");
    return std::get<1>(v_);
  }
  Status status() const { return ok() ? Status{} : Status{std::get<1>(v_)}; }

private:
  void check() const {
    if (!ok())
      contract_violation("Result::value() of an error: " + std::get<1>(v_).message);
  }
  std::variant<T, Error> v_;
};

} // namespace fb
