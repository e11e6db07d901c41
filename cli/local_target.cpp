// fbctl on shared memory: the local Target, over the verbs of local_variables.cpp and
// local_components.cpp.
#include <cstdio>
#include <memory>

#include "fbctl_common.hpp"
#include "local.hpp"
#include "target.hpp"

namespace fb::cli {

namespace {

class LocalTarget : public Target {
public:
  void ls(const std::string &glob, bool lng) override { cmd_ls(glob, lng); }
  void get(const std::vector<std::string> &names, bool lng, const std::string &png) override {
    cmd_get(names, lng, png);
  }
  void set(const std::string &name, const std::string &value, const std::string &type, bool force,
           bool declare) override {
    cmd_set(name, value, type, force, declare);
  }
  void remove(const std::string &name, bool force) override {
    check_name(force ? bb().remove_forced(name) : bb().remove(name), name);
    if (force) // the override is the operator's, and says so where the operator's log goes
      std::fprintf(stderr, "fbctl: removed '%s' (--force: past its owner, if it had one)\n",
                   printable(name).c_str());
  }
  void watch(const std::vector<std::string> &names, double hz, int count) override {
    cmd_watch(names, hz, count);
  }
  void hz(const std::string &name, int window, double duration) override {
    cmd_hz(name, window, duration);
  }
  void wait(const std::string &name, const std::string &until, double timeout) override {
    cmd_wait(name, until, timeout);
  }
  void ps() override { cmd_ps(); }
  void tree(bool watch) override { cmd_tree(watch); }
  void order() override { cmd_order(); }
  void info(const std::string &comp) override { cmd_info(comp); }
  void activate(const std::string &comp, const std::vector<std::string> &kvs,
                double freq_hz) override {
    check(fb::activate(bb(), comp, "fbctl", true, parse_settings(comp, kvs, freq_hz)));
  }
  void deactivate(const std::string &comp, bool force) override {
    check(fb::operator_deactivate(bb(), comp, "fbctl", force));
    if (force) // the override is the operator's, and says so where the operator's log goes
      std::fprintf(stderr, "fbctl: deactivated '%s' (--force: every hold dropped)\n",
                   printable(comp).c_str());
  }
  void modulate(const std::string &comp, const std::vector<std::string> &kvs) override {
    check(fb::modulate(bb(), comp, parse_settings(comp, kvs, 0)));
  }
  void connect(const std::string &src, const std::string &dst, double gain,
               double offset) override {
    check_name(bb().connect(src, dst, gain, offset), bb().find(src) ? dst : src);
  }
  void disconnect(const std::string &dst, bool force) override {
    check_name(fb::operator_disconnect(bb(), dst, force), dst);
  }
  void links() override { cmd_links(); }
  void dump(const std::string &glob) override { cmd_dump(glob); }
  void load(const std::string &file) override { cmd_load(file); }
  void daemon() override { cmd_daemon(); }
  void log(const std::string &name, const std::string &level, bool follow, int count) override {
    cmd_log(name, level, follow, count);
  }
};

} // namespace

std::unique_ptr<Target> local_target() {
  return std::make_unique<LocalTarget>();
}

} // namespace fb::cli
