#include "convert.hpp"

#include <array>
#include <cmath>
#include <pybind11/stl.h>

namespace fb::py {

namespace {

// Errc order; the first entry (ok) has no class.
constexpr std::array<const char *, 16> kClassOf = {
    "",         "InvalidArgument", "NotFound",        "TypeMismatch",     "Full",   "PoolExhausted",
    "TooLarge", "NoDaemon",        "VersionMismatch", "PermissionDenied", "Exists", "Cycle",
    "Removed",  "Timeout",         "Refused",         "SystemFailure"};

pyb::object &error_classes() {
  static pyb::object *classes = new pyb::object(pyb::dict()); // lives as long as the process
  return *classes;
}

} // namespace

void register_errors(pyb::module_ &m) {
  pyb::object base = pyb::reinterpret_steal<pyb::object>(PyErr_NewExceptionWithDoc(
      "followball.Error",
      "A followball call failed. .code is the error's name (as fb::errc_name), .exit_status what "
      "fbctl exits with for it (1 bad input, 2 not found, 3 refused, 4 no daemon, 5 timeout); "
      "str() is the same one-line message the C++ API gives.",
      PyExc_RuntimeError, nullptr));
  m.attr("Error") = base;
  pyb::dict classes;
  for (std::size_t i = 1; i < kClassOf.size(); ++i) {
    std::string qual = std::string("followball.") + kClassOf[i];
    // NotFound is also a LookupError, InvalidArgument and TypeMismatch also ValueError/TypeError:
    // Python code can catch them as it would a dict's or an int()'s errors.
    PyObject *extra = i == 2   ? PyExc_LookupError
                      : i == 1 ? PyExc_ValueError
                      : i == 3 ? PyExc_TypeError
                               : nullptr;
    pyb::tuple bases = extra ? pyb::make_tuple(base, pyb::handle(extra)) : pyb::make_tuple(base);
    pyb::object cls =
        pyb::reinterpret_steal<pyb::object>(PyErr_NewException(qual.c_str(), bases.ptr(), nullptr));
    m.attr(kClassOf[i]) = cls;
    classes[pyb::int_(i)] = cls;
  }
  error_classes() = classes;
}

void raise(const Error &e) {
  std::size_t i = std::size_t(e.code);
  pyb::object cls = i > 0 && i < kClassOf.size()
                        ? pyb::object(error_classes()[pyb::int_(i)])
                        : pyb::reinterpret_borrow<pyb::object>(PyExc_RuntimeError);
  pyb::object exc = cls(e.message);
  exc.attr("code") = errc_name(e.code);
  exc.attr("exit_status") = exit_status(e.code);
  PyErr_SetObject(cls.ptr(), exc.ptr());
  throw pyb::error_already_set();
}

namespace {

[[noreturn]] void bad_value(const pyb::handle &o, const std::string &expected) {
  raise({Errc::invalid_argument,
         "value " + std::string(pyb::str(pyb::repr(o))).substr(0, 80) + ": expected " + expected});
}

std::vector<double> to_vector(const pyb::handle &o) {
  std::vector<double> v;
  for (auto item : pyb::iter(o)) {
    if (!PyFloat_Check(item.ptr()) && !PyLong_Check(item.ptr()) && !pyb::hasattr(item, "__float__"))
      bad_value(o, "a list of numbers");
    v.push_back(pyb::cast<double>(item));
    if (v.size() > kMaxVectorLen)
      raise({Errc::too_large, "list of " + std::to_string(pyb::len(o)) +
                                  " numbers: a vector holds at most " +
                                  std::to_string(kMaxVectorLen)});
  }
  return v;
}

} // namespace

Value to_value(const pyb::handle &o, Type want) {
  if (PyBool_Check(o.ptr()))
    return o.ptr() == Py_True;
  if (PyLong_Check(o.ptr())) {
    if (want == Type::float64)
      return pyb::cast<double>(o);
    long long x = PyLong_AsLongLong(o.ptr());
    if (x == -1 && PyErr_Occurred()) {
      PyErr_Clear();
      bad_value(o, "an int within 64 bits");
    }
    return std::int64_t(x);
  }
  if (PyFloat_Check(o.ptr()))
    return PyFloat_AsDouble(o.ptr());
  if (PyUnicode_Check(o.ptr()))
    return pyb::cast<std::string>(o);
  if (pyb::hasattr(o, "dtype") && pyb::hasattr(o, "ndim") && pyb::cast<int>(o.attr("ndim")) == 0)
    return to_value(o.attr("item")(), want); // a numpy scalar
  if (PySequence_Check(o.ptr()) || pyb::hasattr(o, "__array__"))
    return to_vector(o);
  bad_value(o, "bool, int, float, str or a list of numbers");
}

pyb::object from_value(const Value &v) {
  return std::visit(
      [](const auto &x) -> pyb::object {
        if constexpr (std::is_same_v<std::decay_t<decltype(x)>, std::monostate>)
          return pyb::none(); // declared, never written
        else
          return pyb::cast(x); // a BlobRef as followball.BlobRef
      },
      v);
}

const char *py_type_name(Type t) {
  switch (t) {
  case Type::boolean:
    return "bool";
  case Type::int64:
    return "int";
  case Type::float64:
    return "float";
  case Type::string:
    return "str";
  case Type::vector:
    return "list";
  case Type::blob:
    return "blob";
  default:
    return "none";
  }
}

} // namespace fb::py
