// followball.Blackboard, its samples, zero-copy views and loans of blobs, and subscriptions.
#include <chrono>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "convert.hpp"

namespace fb::py {

namespace {

using namespace std::chrono;

Type type_from(const pyb::handle &t) {
  auto is = [&](PyTypeObject &pt) { return t.ptr() == reinterpret_cast<PyObject *>(&pt); };
  if (is(PyBool_Type))
    return Type::boolean;
  if (is(PyLong_Type))
    return Type::int64;
  if (is(PyFloat_Type))
    return Type::float64;
  if (is(PyUnicode_Type))
    return Type::string;
  if (is(PyList_Type))
    return Type::vector;
  if (!PyUnicode_Check(t.ptr()))
    raise({Errc::invalid_argument, "type " + std::string(pyb::str(pyb::repr(t))) +
                                       ": expected bool, int, float, str, list or 'blob'"});
  std::string s = pyb::cast<std::string>(t);
  if (s == "float")
    return Type::float64;
  if (s == "str")
    return Type::string;
  if (s == "list")
    return Type::vector;
  auto r = parse_type(s);
  if (!r)
    raise(
        {Errc::invalid_argument, "type '" + s + "': expected bool, int, float, str, list or blob"});
  return *r;
}

PixelFormat format_named(const std::string &s) {
  for (auto f : {PixelFormat::bgr8, PixelFormat::rgb8, PixelFormat::hsv8, PixelFormat::yuv422,
                 PixelFormat::gray8})
    if (s == pixel_format_name(f))
      return f;
  raise({Errc::invalid_argument, "format '" + s + "': expected bgr8, rgb8, hsv8, yuv422 or gray8"});
}

// A blob's bytes as numpy sees them: images by their header (rows, columns, channels; the row
// stride as the header gives it), anything else as one row of bytes.
pyb::array image_array(const BlobHeader &h, const std::byte *data, std::size_t bytes,
                       pyb::handle base, bool raw) {
  std::uint32_t bpp = bytes_per_pixel(h.format);
  if (raw || bpp == 0)
    return pyb::array(pyb::dtype("uint8"), {ssize_t(bytes)}, {ssize_t(1)}, data, base);
  if (auto st = validate_image(h, bytes); !st)
    raise({Errc::invalid_argument, st.message() + " (view(name, raw=True) gives the bytes)"});
  ssize_t hh = h.height, w = h.width, st = h.stride;
  if (h.format == PixelFormat::gray8)
    return pyb::array(pyb::dtype("uint8"), {hh, w}, {st, ssize_t(1)}, data, base);
  if (h.format == PixelFormat::yuv422) // YUYV: two bytes a pixel
    return pyb::array(pyb::dtype("uint8"), {hh, w, ssize_t(2)}, {st, ssize_t(2), ssize_t(1)}, data,
                      base);
  return pyb::array(pyb::dtype("uint8"), {hh, w, ssize_t(3)}, {st, ssize_t(3), ssize_t(1)}, data,
                    base);
}

pyb::dict header_dict(const BlobHeader &h) {
  pyb::dict d;
  d["size"] = h.size, d["width"] = h.width, d["height"] = h.height, d["stride"] = h.stride;
  d["format"] = pixel_format_name(h.format), d["capture_ns"] = h.capture_ns, d["frame"] = h.frame;
  return d;
}

// Deadline from seconds (None: forever).
Deadline deadline_of(const pyb::object &timeout) {
  if (timeout.is_none())
    return kForever;
  double s = pyb::cast<double>(timeout);
  if (!(s >= 0))
    raise({Errc::invalid_argument, "timeout " + std::to_string(s) + ": expected seconds >= 0"});
  return steady_clock::now() + duration_cast<steady_clock::duration>(duration<double>(s));
}

} // namespace

// --- View ------------------------------------------------------------------------------------
struct View {
  std::shared_ptr<BlobView> v;
  bool raw = false;
  pyb::array array() {
    if (!v)
      raise({Errc::invalid_argument, "view: already released"});
    // The array keeps the chunk pinned (its base holds the view), so its bytes never change
    // under it, even after release() or the with-block: the chunk goes back when both are gone.
    auto *keep = new std::shared_ptr<BlobView>(v);
    pyb::capsule base(keep, [](void *p) { delete static_cast<std::shared_ptr<BlobView> *>(p); });
    auto a = image_array(v->header(), v->data().data(), v->data().size(), base, raw);
    a.attr("setflags")(pyb::arg("write") = false);
    return a;
  }
};

// --- Loan ------------------------------------------------------------------------------------
struct Loan {
  std::shared_ptr<Board> board;
  std::shared_ptr<BlobLoan> l;
  std::vector<ssize_t> shape;
  std::string dtype;
  pyb::object arr;
  void publish() {
    if (!l || !l->valid())
      raise({Errc::invalid_argument, "loan: already published or dropped"});
    check(board->bb().publish(std::move(*l)));
    l.reset();
    // Published is immutable: readers map this very chunk, so the array a user still holds must
    // no longer write to it (numpy raises "assignment destination is read-only").
    arr.attr("setflags")(pyb::arg("write") = false);
  }
};

namespace {

void bind_values(pyb::module_ &m) {
  pyb::class_<BlobRef>(m, "BlobRef", "A blob variable's value: which chunk and how many bytes.")
      .def_readonly("size", &BlobRef::size)
      .def_readonly("chunk", &BlobRef::chunk)
      .def("__repr__", [](const BlobRef &b) {
        return "BlobRef(size=" + std::to_string(b.size) + ", chunk=" + std::to_string(b.chunk) +
               ")";
      });
  pyb::class_<Sample>(m, "Sample", "One consistent read: value and metadata of the same write.")
      .def_readonly("name", &Sample::name)
      .def_property_readonly("type", [](const Sample &s) { return py_type_name(s.type); })
      .def_property_readonly("value", [](const Sample &s) { return from_value(s.value); })
      .def_readonly("seq", &Sample::seq, "+1 per write; 0: declared, never written")
      .def_readonly("stamp_ns", &Sample::stamp_ns, "blackboard clock at the write")
      .def_readonly("writer_pid", &Sample::writer_pid)
      .def_readonly("writer", &Sample::writer)
      .def("__repr__", [](const Sample &s) {
        return "Sample(" + s.name + "=" + to_string(s.value) + ", seq=" + std::to_string(s.seq) +
               ", writer='" + s.writer + "')";
      });
  pyb::class_<VarInfo>(m, "VarInfo", "A variable as bb.list() sees it.")
      .def_readonly("name", &VarInfo::name)
      .def_property_readonly("type", [](const VarInfo &v) { return py_type_name(v.type); })
      .def_readonly("seq", &VarInfo::seq)
      .def_readonly("stamp_ns", &VarInfo::stamp_ns)
      .def_readonly("writer_pid", &VarInfo::writer_pid)
      .def_readonly("writer", &VarInfo::writer)
      .def_readonly("link_src", &VarInfo::link_src, "the source when connect()ed, else ''")
      .def("__repr__", [](const VarInfo &v) { return "VarInfo(" + v.name + ")"; });
  pyb::class_<LinkInfo>(m, "Link", "dst reads gain * src + offset.")
      .def_readonly("src", &LinkInfo::src)
      .def_readonly("dst", &LinkInfo::dst)
      .def_readonly("gain", &LinkInfo::gain)
      .def_readonly("offset", &LinkInfo::offset)
      .def("__repr__", [](const LinkInfo &l) { return "Link(" + l.src + " -> " + l.dst + ")"; });
}

void bind_blobs(pyb::module_ &m) {
  pyb::class_<View, std::shared_ptr<View>>(
      m, "View",
      "A read-only, zero-copy view of a published blob. .array is a numpy array over the chunk "
      "itself (images: rows x columns x channels from the header). The chunk stays pinned, its "
      "bytes unchanged, while the view or any of its arrays lives; `with bb.view(n) as img:` "
      "gives the array and releases the view at the end (arrays still alive keep it pinned).")
      .def_property_readonly("array", &View::array)
      .def_property_readonly("header", [](View &v) { return header_dict(v.v->header()); })
      .def_property_readonly("seq", [](View &v) { return v.v->seq(); })
      .def_property_readonly("stamp_ns", [](View &v) { return v.v->stamp_ns(); })
      .def("release", [](View &v) { v.v.reset(); })
      .def("__enter__", &View::array)
      .def("__exit__", [](View &v, const pyb::args &) { v.v.reset(); });

  pyb::class_<Loan, std::shared_ptr<Loan>>(
      m, "Loan",
      "A blob chunk loaned for writing: fill .array (writable, zero-copy) and publish() it, or "
      "use `with bb.loan(...) as a:`, which publishes at the end unless the block raised. At "
      "publish() the array becomes read-only: readers see the chunk itself. (Views you sliced "
      "from it before publishing are not covered: slice after, or not at all.)")
      .def_property_readonly("array", [](Loan &l) { return l.arr; })
      .def_property_readonly("header", [](Loan &l) { return header_dict(l.l->header()); })
      .def_property(
          "frame", [](Loan &l) { return l.l->header().frame; },
          [](Loan &l, std::uint64_t f) { l.l->header().frame = f; })
      .def_property(
          "capture_ns", [](Loan &l) { return l.l->header().capture_ns; },
          [](Loan &l, std::uint64_t t) { l.l->header().capture_ns = t; })
      .def("publish", &Loan::publish)
      .def("__enter__", [](Loan &l) { return l.arr; })
      .def("__exit__",
           [](Loan &l, const pyb::object &type, const pyb::object &, const pyb::object &) {
             if (type.is_none())
               l.publish();
             else
               l.l.reset(); // the chunk goes back unpublished
           });
}

void bind_subscription(pyb::module_ &m) {
  pyb::class_<Subscription, std::shared_ptr<Subscription>>(
      m, "Subscription",
      "Wakes on a variable's writes (bb.subscribe) or on a period of the blackboard clock "
      "(bb.subscribe_periodic; lockstep under fb-sim).")
      .def(
          "wait",
          [](Subscription &s, const pyb::object &timeout) {
            Deadline end = deadline_of(timeout);
            for (;;) { // in slices, so that Ctrl-C (KeyboardInterrupt) is heard while waiting
              Deadline slice = std::min(end, Deadline(steady_clock::now() + milliseconds(100)));
              Result<bool> r = false;
              {
                pyb::gil_scoped_release nogil;
                r = s.wait(slice);
              }
              if (!r)
                raise(r.error());
              if (*r)
                return true;
              if (steady_clock::now() >= end)
                return false;
              if (PyErr_CheckSignals() != 0)
                throw pyb::error_already_set();
            }
          },
          pyb::arg("timeout") = pyb::none(),
          "Blocks (without the GIL) until the next wake: True, or False once timeout seconds "
          "passed. Raises followball.Removed / NoDaemon when the variable or fbd is gone.")
      .def("ack", &Subscription::ack, "periodic: this tick's step is done (lockstep moves on)")
      .def("set_hz", &Subscription::set_hz)
      .def_property_readonly("tick_ns", &Subscription::tick_ns)
      .def_property_readonly("missed", &Subscription::missed)
      .def_property_readonly("interrupted", &Subscription::interrupted);
}

// The blob and subscription methods of followball.Blackboard.
void bind_board_blobs(pyb::class_<Board, std::shared_ptr<Board>> &cls) {
  cls.def(
         "view",
         [](Board &b, const std::string &n, bool raw) {
           auto h = take(b.bb().find(n));
           auto v = std::make_shared<View>();
           v->v = std::make_shared<BlobView>(take(b.bb().view(h)));
           v->raw = raw;
           return v;
         },
         pyb::arg("name"), pyb::arg("raw") = false,
         "A zero-copy, read-only view of the blob's latest chunk (followball.View).")
      .def(
          "loan",
          [](const std::shared_ptr<Board> &b, const std::string &n, std::vector<ssize_t> shape,
             const pyb::object &dtype, const pyb::object &format) {
            // A new name is declared a blob, as set() declares a value's type.
            auto found = b->bb().find(n);
            auto h = found ? *found : take(b->bb().declare(n, Type::blob));
            // "uint8", np.uint8, np.dtype("float32"): whatever numpy takes as a dtype.
            pyb::dtype dt = pyb::dtype::from_args(dtype);
            std::size_t bytes = std::size_t(dt.itemsize());
            for (ssize_t s : shape) {
              if (s <= 0)
                raise({Errc::invalid_argument, "shape: expected sizes > 0"});
              bytes *= std::size_t(s);
            }
            auto l = std::make_shared<Loan>();
            l->board = b;
            l->l = std::make_shared<BlobLoan>(take(b->bb().loan(h, bytes)));
            BlobHeader &hd = l->l->header();
            hd.size = std::uint32_t(bytes);
            if (!format.is_none()) {
              hd.format = format_named(pyb::cast<std::string>(format));
              if (shape.size() < 2)
                raise({Errc::invalid_argument, "an image's shape: expected (rows, columns, ...)"});
              hd.height = std::uint32_t(shape[0]), hd.width = std::uint32_t(shape[1]);
              hd.stride = std::uint32_t(bytes / std::size_t(shape[0]));
              hd.capture_ns = b->bb().now_ns();
              // A shape that does not fit the format would publish a header every reader refuses.
              if (auto st = validate_image(hd, bytes); !st)
                raise({Errc::invalid_argument,
                       "shape for " + pyb::cast<std::string>(format) + ": " + st.message()});
            }
            auto *keep = new std::shared_ptr<BlobLoan>(l->l);
            pyb::capsule base(keep,
                              [](void *p) { delete static_cast<std::shared_ptr<BlobLoan> *>(p); });
            l->arr = pyb::array(dt, shape, l->l->data().data(), base);
            return l;
          },
          pyb::arg("name"), pyb::arg("shape"), pyb::arg("dtype") = pyb::str("uint8"),
          pyb::arg("format") = pyb::none(),
          "A writable numpy array over a free chunk of the blob's pool (followball.Loan); "
          "format ('bgr8', 'gray8', ...) fills the image header from the shape.")
      .def(
          "publish", [](Board &, Loan &l) { l.publish(); }, pyb::arg("loan"))
      .def(
          "subscribe",
          [](Board &b, const std::string &n, const std::string &on, double max_hz) {
            if (on != "write" && on != "change")
              raise({Errc::invalid_argument, "on='" + on + "': expected 'write' or 'change'"});
            auto h = take(b.bb().find(n));
            OnChange p{.trigger = on == "write" ? Trigger::on_write : Trigger::on_change,
                       .max_hz = max_hz};
            return std::make_shared<Subscription>(take(b.bb().subscribe(h, p)));
          },
          pyb::arg("name"), pyb::arg("on") = "write", pyb::arg("max_hz") = 0.0,
          "Wakes on every write (on='write') or on a changed value (on='change'), at most max_hz "
          "a second (0: no limit).")
      .def(
          "subscribe_periodic",
          [](Board &b, double hz, bool lockstep, int order) {
            return std::make_shared<Subscription>(take(b.bb().subscribe_periodic(
                Periodic{.hz = hz, .lockstep = lockstep, .order = order})));
          },
          pyb::arg("hz"), pyb::arg("lockstep") = true, pyb::arg("order") = 0,
          "Wakes hz times a second of the blackboard clock: wait() for a tick, do the step, ack() "
          "(the next tick is due a period after this one; until the ack, wait() returns at "
          "once). In lockstep (fb-sim's external clock) the clock waits for each tick's ack().");
}

} // namespace

void bind_blackboard(pyb::module_ &m) {
  bind_values(m);
  bind_blobs(m);
  bind_subscription(m);
  pyb::class_<Board, std::shared_ptr<Board>> cls(m, "Blackboard", R"doc(
One process's attachment to a blackboard owned by fbd (followball.attach()).

Values are bool, int, float, str, a list of up to 64 floats, or a blob (images: view/loan).
Every failure raises a followball.Error subclass carrying the C++ API's code and one-line
message; nothing is changed by a call that raised.)doc");
  cls.def_static(
         "attach",
         [](const pyb::object &name, const std::string &process) {
           std::string n = name.is_none() ? "" : pyb::cast<std::string>(name);
           return std::make_shared<Board>(take(Blackboard::attach(n, process)));
         },
         pyb::arg("name") = pyb::none(), pyb::arg("process") = "python")
      .def_property_readonly("name", [](Board &b) { return b.bb().blackboard_name(); })
      .def_property_readonly("process", [](Board &b) { return b.bb().process_name(); })
      .def(
          "get",
          [](Board &b, const std::string &n) { return from_value(take(b.bb().get(n)).value); },
          pyb::arg("name"), "The value (None: declared, never written). NotFound if undeclared.")
      .def(
          "sample", [](Board &b, const std::string &n) { return take(b.bb().get(n)); },
          pyb::arg("name"), "The value with its seq, stamp and writer (followball.Sample).")
      .def(
          "set",
          [](Board &b, const std::string &n, const pyb::object &v) {
            auto h = b.bb().find(n);
            Type t = h ? b.bb().type(*h).value_or(Type::none) : Type::none;
            check(b.bb().set(n, to_value(v, t)));
          },
          pyb::arg("name"), pyb::arg("value"),
          "Writes (declaring it on first write with the value's type; an int fits a float).")
      .def(
          "declare",
          [](Board &b, const std::string &n, const pyb::object &t) {
            (void)take(b.bb().declare(n, type_from(t))); // take() raises on an error
          },
          pyb::arg("name"), pyb::arg("type"),
          "type: bool, int, float, str, list (the Python types or their names) or 'blob'.")
      .def(
          "remove", [](Board &b, const std::string &n) { check(b.bb().remove(n)); },
          pyb::arg("name"), "Removes the variable (its subscribers get Removed).")
      .def(
          "list", [](Board &b, const std::string &g) { return b.bb().list(g); },
          pyb::arg("glob") = "*", "Variables whose name matches the glob, sorted.")
      .def(
          "connect",
          [](Board &b, const std::string &src, const std::string &dst, double gain, double off) {
            check(b.bb().connect(src, dst, gain, off));
          },
          pyb::arg("src"), pyb::arg("dst"), pyb::arg("gain") = 1.0, pyb::arg("offset") = 0.0,
          "Reads of numeric dst return gain * src + offset; dst's subscribers wake when src "
          "changes (the paper's BallPerception/x -> Head/pan). Cycle if it would close a loop.")
      .def(
          "disconnect", [](Board &b, const std::string &dst) { check(b.bb().disconnect(dst)); },
          pyb::arg("dst"), "Removes dst's link (NotFound if it has none).")
      .def(
          "links", [](Board &b) { return b.bb().links(); }, "Every link (followball.Link).")
      .def(
          "daemon_info",
          [](Board &b) {
            DaemonInfo d = b.bb().daemon_info();
            pyb::dict o;
            o["name"] = d.name, o["pid"] = d.pid, o["layout_version"] = d.layout_version;
            o["segment_bytes"] = d.segment_bytes, o["capacity"] = d.capacity;
            o["used"] = d.used, o["clock"] = d.clock == ClockMode::wall ? "wall" : "external";
            o["now_ns"] = d.now_ns, o["deaths"] = d.deaths, o["processes"] = d.processes;
            o["subscriptions"] = d.subscriptions, o["links"] = d.links;
            pyb::list pools;
            for (auto &p : d.pools)
              pools.append(pyb::dict(pyb::arg("chunk_size") = p.chunk_size,
                                     pyb::arg("count") = p.count, pyb::arg("used") = p.used));
            o["pools"] = pools;
            return o;
          },
          "fbd's view: name, pid, segment_bytes, capacity, used, pools, clock, now_ns, "
          "deaths, processes, subscriptions, links (a dict, as fbctl daemon --json)")
      .def(
          "now_ns", [](Board &b) { return b.bb().now_ns(); }, "the blackboard clock, ns")
      .def(
          "alive", [](Board &b) { check(b.bb().alive()); }, "raises NoDaemon once fbd is gone");
  bind_board_blobs(cls);
}

} // namespace fb::py
