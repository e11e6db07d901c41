// The followball Python module's native part, followball._followball (the package's
// __init__.py adds what is plainer in Python: Component's contract from class attributes,
// watch()).
#include "bindings.hpp"
#include "convert.hpp"

PYBIND11_MODULE(_followball, m) {
  m.doc() = "followball's blackboard, components and activation tree (native part)";
  fb::py::register_errors(m);
  fb::py::bind_blackboard(m);
  fb::py::bind_components(m);
  fb::py::bind_nao(m);
}
