// followball.nao (the package's nao.py over this _nao submodule): the Nao's camera geometry a
// perception component needs, the C++ one's own (fb/nao/ball_gate.hpp, fb/nao/camera.hpp), so a
// Python BallPerception refuses the blobs the C++ one refuses and reports the same ground bearing.
#include <cmath>
#include <pybind11/stl.h>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "convert.hpp"
#include "fb/nao/ball_gate.hpp"

namespace fb::py {

namespace {

pyb::object reason(nao::BallReject r) {
  switch (r) {
  case nao::BallReject::none:
    return pyb::none();
  case nao::BallReject::above_horizon:
    return pyb::str("above_horizon");
  case nao::BallReject::too_small:
    return pyb::str("too_small");
  case nao::BallReject::too_large:
    return pyb::str("too_large");
  }
  return pyb::none();
}

nao::BallGate make_gate(const std::string &model, int width, int height, double yaw, double pitch,
                        const std::string &camera, const std::vector<double> &imu, double margin) {
  if (camera != "top" && camera != "bottom")
    raise({Errc::invalid_argument, "camera '" + camera + "': expected top or bottom"});
  if (model != "v3" && model != "v4" && model != "v6")
    raise({Errc::invalid_argument, "model '" + model + "': expected v3, v4 or v6"});
  if (width <= 0 || height <= 0)
    raise({Errc::invalid_argument, "image " + std::to_string(width) + "x" + std::to_string(height) +
                                       ": expected positive sizes"});
  if (!std::isfinite(yaw) || !std::isfinite(pitch) || !std::isfinite(margin) || margin < 0)
    raise({Errc::invalid_argument, "yaw, pitch, margin: expected finite angles, margin >= 0"});
  nao::BallGate g;
  g.cam = nao::CameraModel::named(model, width, height);
  g.yaw = yaw, g.pitch = pitch, g.bottom = camera == "bottom", g.margin = margin;
  g.geo = nao::tilted_by(imu); // an implausible or missing IMU/angles: level, as in C++
  return g;
}

} // namespace

void bind_nao(pyb::module_ &m) {
  using namespace pybind11::literals;
  auto n = m.def_submodule("_nao", "the Nao's camera geometry (followball.nao)");
  pyb::class_<nao::BallGate>(n, "BallGate")
      .def(pyb::init(&make_gate), "model"_a = "v3", "width"_a = 640, "height"_a = 480,
           "yaw"_a = 0.0, "pitch"_a = 0.0, "camera"_a = "top", "imu"_a = std::vector<double>{},
           "margin"_a = 0.08)
      .def(
          "check",
          [](const nao::BallGate &g, double x, double y, int n, bool at_border) {
            return reason(g.check(x, y, n, at_border));
          },
          "x"_a, "y"_a, "n"_a, "at_border"_a = false)
      .def(
          "check_faint",
          [](const nao::BallGate &g, double x, double y) { return reason(g.check_faint(x, y)); },
          "x"_a, "y"_a)
      .def(
          "ground",
          [](const nao::BallGate &g, double x, double y) -> pyb::object {
            auto p = g.ground(x, y);
            return p ? pyb::object(pyb::make_tuple(p->x(), p->y())) : pyb::none();
          },
          "x"_a, "y"_a)
      .def_readwrite("yaw", &nao::BallGate::yaw)
      .def_readwrite("pitch", &nao::BallGate::pitch)
      .def_readwrite("margin", &nao::BallGate::margin)
      .def_readwrite("min_fill", &nao::BallGate::min_fill)
      .def_readwrite("min_fill_border", &nao::BallGate::min_fill_border)
      .def_readwrite("max_fill", &nao::BallGate::max_fill)
      .def_readwrite("max_extra", &nao::BallGate::max_extra)
      .def_readwrite("faint_max_disc", &nao::BallGate::faint_max_disc);
  n.attr("BALL_RADIUS") = nao::kBallRadius;
}

} // namespace fb::py
