// fbctl built without the bridge (FB_BUILD_BRIDGE=OFF): --remote says so, exit 1.
#include "fbctl_common.hpp"
#include "target.hpp"

namespace fb::cli {

std::unique_ptr<Target> remote_target() {
  fail(1, "--remote is not available: this fbctl was built without the bridge "
          "(FB_BUILD_BRIDGE=OFF)");
}

} // namespace fb::cli
