// Between followball's C++ values and Python's: values, samples, and errors as exceptions.
#pragma once

#include <pybind11/pybind11.h>

#include "fb/blackboard.hpp"

namespace fb::py {

namespace pyb = pybind11;

// The exception classes (followball.Error and one subclass per Errc), made once by the module.
void register_errors(pyb::module_ &m);
// Raises the Errc's exception with the one-line message, .code and .exit_status set.
[[noreturn]] void raise(const Error &e);
inline void check(const Status &st) {
  if (!st)
    raise(st.error());
}
template <class T> T take(Result<T> &&r) {
  if (!r)
    raise(r.error());
  return std::move(r).value();
}

// bool, int, float, str, a sequence of numbers (list, tuple, 1-D numpy) -> Value. `want` (the
// variable's type when it exists) lets an int go to a float variable; anything else that does
// not fit raises followball.InvalidArgument naming the value.
Value to_value(const pyb::handle &o, Type want = Type::none);
pyb::object from_value(const Value &v);
const char *py_type_name(Type t); // "bool", "int", "float", "str", "list", "blob"

} // namespace fb::py
