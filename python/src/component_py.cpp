// The activation tree for Python (activate, deactivate, modulate, component, components) and
// Python components: followball.run(cls) runs one as its own process through the C++ runtime
// (fb::run_component), so it registers, steps (lockstep under fb-sim) and shows in fbctl like any.
#include <cerrno>
#include <cstdio>
#include <pybind11/stl.h>
#include <stdexcept>

#include "bindings.hpp"
#include "convert.hpp"
#include "fb/component.hpp"
#include "fb/logging.hpp"
#include "fb/nao/actuators.hpp"

namespace fb::py {

namespace {

Settings settings_of(const pyb::object &freq, const pyb::object &params) {
  Settings s;
  if (!freq.is_none())
    s.freq_hz = pyb::cast<double>(freq);
  if (!params.is_none())
    for (auto [k, v] : pyb::cast<pyb::dict>(params))
      s.params.emplace_back(pyb::cast<std::string>(k), to_value(v, Type::none));
  return s;
}

pyb::dict info_dict(const ComponentInfo &c) {
  pyb::dict d;
  d["name"] = c.name, d["state"] = state_name(c.state), d["pid"] = c.pid, d["alive"] = c.alive;
  d["hung"] = c.hung, d["freq_hz"] = c.freq_hz, d["actuators"] = c.actuators;
  pyb::list holders, params;
  for (auto &h : c.holders)
    holders.append(h.name);
  for (auto &p : c.params)
    params.append(pyb::dict(pyb::arg("name") = p.name, pyb::arg("type") = py_type_name(p.type),
                            pyb::arg("default") = p.def, pyb::arg("min") = p.min,
                            pyb::arg("max") = p.max, pyb::arg("doc") = p.doc));
  d["holders"] = holders, d["params"] = params, d["activations"] = c.activations;
  return d;
}

// A Python exception inside step() and friends becomes a C++ one the runtime already handles
// (logged with the component's name, state error, actuators safe), its text taken with the GIL.
template <class F> auto call_python(F &&f) {
  pyb::gil_scoped_acquire gil;
  try {
    return f();
  } catch (pyb::error_already_set &e) {
    std::string what = e.what();
    e.restore();
    PyErr_Clear();
    throw std::runtime_error(what);
  }
}

// The C++ component whose step() is the Python object's.
class PyComponent : public Component {
public:
  explicit PyComponent(pyb::object self) : self_(std::move(self)) {}
  // Dropping the Python object needs the GIL, whose taking can fail (an interpreter shutting
  // down): that must not leave a destructor, so it is one line on stderr.
  ~PyComponent() override {
    try {
      pyb::gil_scoped_acquire gil;
      self_ = pyb::object();
    } catch (...) {
      std::fprintf(stderr, "followball: a component's Python object failed to drop\n");
    }
  }
  Status on_activate() override {
    try {
      return call_python([&]() -> Status {
        pyb::object r = self_.attr("on_activate")();
        if (!r.is_none() && !pyb::isinstance<pyb::bool_>(r))
          return {Errc::refused, pyb::str(r)}; // a reason: refuse with it
        if (!r.is_none() && !pyb::cast<bool>(r))
          return {Errc::refused, name() + ": on_activate() returned False"};
        return {};
      });
    } catch (const std::exception &e) {
      return {Errc::refused, e.what()};
    }
  }
  void step() override {
    call_python([&] { self_.attr("step")(); });
  }
  void on_deactivate() override {
    call_python([&] { self_.attr("on_deactivate")(); });
  }

private:
  pyb::object self_;
};

Port port_of(const pyb::handle &o) {
  auto d = pyb::cast<pyb::dict>(o);
  Port p;
  p.name = pyb::cast<std::string>(d["name"]);
  p.type = pyb::cast<Type>(d["type"]);
  if (d.contains("doc"))
    p.doc = pyb::cast<std::string>(d["doc"]);
  if (d.contains("min"))
    p.min = pyb::cast<double>(d["min"]);
  if (d.contains("max"))
    p.max = pyb::cast<double>(d["max"]);
  if (d.contains("feedback"))
    p.feedback = pyb::cast<bool>(d["feedback"]);
  return p;
}

// The contract as __init__.py normalised it: a dict of plain values.
Contract contract_of(const pyb::dict &d) {
  Contract c;
  c.name = pyb::cast<std::string>(d["name"]);
  c.doc = pyb::cast<std::string>(d["doc"]);
  c.freq_hz = pyb::cast<double>(d["freq_hz"]);
  c.order = pyb::cast<int>(d["order"]);
  for (auto p : d["inputs"])
    c.inputs.push_back(port_of(p));
  for (auto p : d["outputs"])
    c.outputs.push_back(port_of(p));
  for (auto p : d["params"]) {
    auto q = pyb::cast<pyb::dict>(p);
    c.params.push_back({pyb::cast<std::string>(q["name"]), pyb::cast<Type>(q["type"]),
                        pyb::cast<double>(q["default"]), pyb::cast<double>(q["min"]),
                        pyb::cast<double>(q["max"]), pyb::cast<std::string>(q["doc"])});
  }
  for (auto a : d["actuators"]) { // the Nao's by name come with their commands and safe values
    std::string n = pyb::cast<std::string>(a);
    ActuatorSpec spec(n);
    for (auto &known : nao::actuators())
      if (known.name == n)
        spec = known;
    c.actuators.push_back(spec);
  }
  for (auto ch : d["children"])
    c.children.push_back(pyb::cast<std::string>(ch));
  return c;
}

// What a Python component calls on itself (followball.Component's methods delegate here).
struct Core {
  PyComponent *c = nullptr;
  PyComponent &comp() {
    if (!c)
      raise({Errc::invalid_argument, "this component is not running: start it with "
                                     "followball.run(Class)"});
    return *c;
  }
  Handle port(const std::string &p) {
    auto h = comp().port(p);
    if (!h)
      raise(h.error());
    return *h;
  }
};

} // namespace

namespace {

void bind_core(pyb::module_ &m) {
  pyb::class_<Core, std::shared_ptr<Core>>(m, "_Core")
      .def("read",
           [](Core &k, const std::string &p, pyb::object dflt, double max_age) -> pyb::object {
             Component &c = k.comp();
             auto r = c.bb().read(k.port(p));
             if (!r)
               raise(r.error());
             double age = double(c.bb().now_ns() - std::min(c.bb().now_ns(), r->stamp_ns)) / 1e9;
             if (r->seq == 0 || age > max_age)
               return dflt;
             return from_value(r->value);
           })
      .def("write",
           [](Core &k, const std::string &p, const pyb::object &v) {
             Component &c = k.comp();
             Handle h = k.port(p);
             check(c.bb().write(h, to_value(v, c.bb().type(h).value_or(Type::none))));
           })
      .def("param",
           [](Core &k, const std::string &p) {
             auto v = k.comp().param(p);
             if (!v)
               raise(v.error());
             return *v;
           })
      .def("port_name", [](Core &k, const std::string &p) { return k.comp().bb().name(k.port(p)); })
      .def("name", [](Core &k) { return k.comp().name(); })
      .def("now_s", [](Core &k) { return k.comp().now_s(); })
      .def("steps", [](Core &k) { return k.comp().steps(); })
      .def("bb", [](Core &k) { return std::make_shared<Board>(&k.comp().bb()); })
      .def("activate",
           [](Core &k, const std::string &child, const pyb::object &freq,
              const pyb::object &params) {
             Settings s = settings_of(freq, params);
             Status st;
             {
               pyb::gil_scoped_release nogil;
               st = k.comp().activate(child, s);
             }
             check(st);
           })
      .def("deactivate",
           [](Core &k, const std::string &child) { check(k.comp().deactivate(child)); })
      .def("modulate",
           [](Core &k, const std::string &child, const pyb::object &freq,
              const pyb::object &params) {
             check(k.comp().modulate(child, settings_of(freq, params)));
           })
      .def("connect", [](Core &k, const std::string &src, const std::string &dst, double gain,
                         double off) { check(k.comp().connect(src, dst, gain, off)); });
}

} // namespace

void bind_components(pyb::module_ &m) {
  pyb::enum_<Type>(m, "_Type")
      .value("bool", Type::boolean)
      .value("int", Type::int64)
      .value("float", Type::float64)
      .value("str", Type::string)
      .value("list", Type::vector)
      .value("blob", Type::blob);
  m.def(
      "_log",
      [](const std::string &level, const std::string &text) {
        auto l = parse_level(level);
        if (!l)
          throw pyb::value_error(log::level_error(level));
        return log::write(*l, text);
      },
      pyb::arg("level"), pyb::arg("text"),
      "A line at that level (fb/logging.hpp): stderr and, in a component, the blackboard's log.");
  m.def(
      "activate",
      [](Board &b, const std::string &child, const pyb::object &freq, const pyb::object &params,
         const pyb::object &requester) {
        Settings s = settings_of(freq, params);
        std::string who =
            requester.is_none() ? b.bb().process_name() : pyb::cast<std::string>(requester);
        Status st;
        {
          pyb::gil_scoped_release nogil; // waits until the component steps (up to ~1 s)
          st = activate(b.bb(), child, who, true, s);
        }
        check(st);
      },
      pyb::arg("bb"), pyb::arg("child"), pyb::arg("freq_hz") = pyb::none(),
      pyb::arg("params") = pyb::none(), pyb::arg("requester") = pyb::none(),
      "Activates a component as an operator (as fbctl activate): its hold lasts until deactivate.");
  m.def(
      "deactivate",
      [](Board &b, const std::string &child, const pyb::object &requester) {
        std::string who =
            requester.is_none() ? b.bb().process_name() : pyb::cast<std::string>(requester);
        check(deactivate(b.bb(), child, who, true));
      },
      pyb::arg("bb"), pyb::arg("child"), pyb::arg("requester") = pyb::none());
  m.def(
      "modulate",
      [](Board &b, const std::string &child, const pyb::object &freq, const pyb::object &params) {
        check(modulate(b.bb(), child, settings_of(freq, params)));
      },
      pyb::arg("bb"), pyb::arg("child"), pyb::arg("freq_hz") = pyb::none(),
      pyb::arg("params") = pyb::none(), "Range-checked; nothing changes if anything is bad.");
  m.def(
      "component",
      [](Board &b, const std::string &n) { return info_dict(take(component(b.bb(), n))); },
      pyb::arg("bb"), pyb::arg("name"));
  m.def("components", [](Board &b) {
    pyb::list l;
    for (auto &c : components(b.bb()))
      l.append(info_dict(c));
    return l;
  });

  bind_core(m);
  m.def(
      "_run",
      [](const pyb::object &self, const pyb::dict &contract, std::vector<std::string> argv) {
        auto core = std::make_shared<Core>();
        auto comp = std::make_unique<PyComponent>(self);
        core->c = comp.get();
        self.attr("_core") = core;
        std::vector<char *> args;
        args.reserve(argv.size() + 1);
        for (auto &a : argv)
          args.push_back(a.data());
        args.push_back(nullptr);
        Contract c = contract_of(contract);
        // The runtime's lines name the program: the script, not "python3".
        static std::string prog;
        prog = argv.empty() ? c.name : argv[0].substr(argv[0].rfind('/') + 1);
        program_invocation_short_name = prog.data();
        int rc;
        {
          pyb::gil_scoped_release nogil;
          rc = run_component(int(argv.size()), args.data(), std::move(c), std::move(comp));
        }
        core->c = nullptr;
        return rc;
      },
      pyb::arg("self"), pyb::arg("contract"), pyb::arg("argv"));
}

} // namespace fb::py
